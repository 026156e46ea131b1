"""Load a matched UI-PRMD Kinect/Vicon repetition (same mMM_sSS_eEE) as model-frame joint centres.

`root` is a UI-PRMD root as the data set ships it; where its files are is
kinescore.sensors.readers.uiprmd_layout's business.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from kinescore.reference.joint_centres import vicon_joint_centres_model
from kinescore.sensors import read_recording, recording_measurement
from kinescore.sensors.readers.uiprmd_layout import parse_repetition


def trial_paths(root: str | Path, trial: str, correct: bool = True) -> tuple[Path, Path]:
    """(Kinect positions, Vicon positions) paths of e.g. trial="m01_s01_e01"; .txt.gz or .txt."""
    repetition = parse_repetition(trial)
    if not correct:
        repetition = replace(repetition, correct=False)
    return repetition.path(root, "Kinect", "positions"), repetition.path(root, "Vicon", "positions")


def kinect_joint_centres_model(path: str | Path) -> tuple[np.ndarray, float]:
    """A UI-PRMD Kinect positions file -> ((n, 15, 3) model-frame joint centres, rate in Hz)."""
    recording = read_recording(path, format="uiprmd")
    _, centres, _ = recording_measurement(recording.frames)
    return centres, float(recording.rate_hz or 30.0)


def load_pair(root: str | Path, trial: str, correct: bool = True) -> tuple[np.ndarray, float, np.ndarray, float]:
    """(Kinect centres, Kinect rate, Vicon centres, Vicon rate), both (n, 15, 3) in the model frame."""
    kinect_path, vicon_path = trial_paths(root, trial, correct)
    kinect, kinect_rate = kinect_joint_centres_model(kinect_path)
    vicon, centres = vicon_joint_centres_model(vicon_path)
    return kinect, kinect_rate, vicon, centres.rate_hz
