"""The measured, pose-dependent Kinect joint-centre error of the synth `kinect` preset.

Calibrated on real Kinect/Vicon pairs (UI-PRMD subject 1, `kinescore.reference.kinect_error`; the
tables are in kinect_uiprmd_s01.json beside this file, written by
`python -m kinescore.reference.kinect_preset UI-PRMD --subject 1 --out ...`). Per model joint centre,
in the model frame (X forward, Y up, Z right):

    error(t) = offset [per session] + bias(pose(t)) + AR(1) jitter(t)

The per-session offset of all 15 centres is one real repetition's, drawn whole from the calibration's
`session_offsets_m` (the offsets of a knee and its ankle go together in real recordings; drawn apart,
they bent scripted standing knees far more than real ones are); kinescore.reference.kinect_preset
always writes that table.

pose(t) comes from the noiseless joints: the knee flexion of a planted leg for hip, knee and ankle
(a lifted leg counts as straight: its errors are not modelled), the arm's elevation for shoulder,
elbow and wrist, the mean knee flexion for SpineBase, the trunk's inclination for SpineShoulder and
Head. The jitter's SD is the still-frame one, plus (in quadrature) its measured growth with the pose.
The pelvis (SpineBase, hips) shares one random draw (offsets and jitter), as in the other presets.
The 10 Kinect joints the model does not measure follow the centre they hang from.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import numpy as np

from kinescore.reference.kinect_error import POSE_VARIABLES, pose_bias, pose_variables
from kinescore.sensors.kinect import KINECT_INDEX, N_KINECT_JOINTS
from kinescore.sensors.mapping import KINECT_OF_CENTRE, MODEL_JOINT_CENTRES, camera_to_model, model_to_camera
from kinescore.synth.noise import ar1

CALIBRATIONS = {"uiprmd_s01": Path(__file__).with_name("kinect_uiprmd_s01.json")}
# Kinect joints outside the 15 centres -> the centres whose error they take (averaged).
FOLLOWERS = {
    "SpineMid": ("SpineBase", "SpineShoulder"),
    "Neck": ("SpineShoulder",),
    **{f"{part}{side}": (f"Wrist{side}",) for side in ("Left", "Right") for part in ("Hand", "HandTip", "Thumb")},
    **{f"Foot{side}": (f"Ankle{side}",) for side in ("Left", "Right")},
}
PELVIS = ("SpineBase", "HipRight", "HipLeft")


@lru_cache(maxsize=2)
def _calibration_file(name: str) -> dict:
    if name not in CALIBRATIONS:
        raise ValueError(f"unknown Kinect error calibration {name!r}; known: {', '.join(CALIBRATIONS)}")
    return json.loads(CALIBRATIONS[name].read_text())


def calibration(name: str) -> dict:
    """Per model joint centre, its error tables."""
    return _calibration_file(name)["joints"]


def session_offset(name: str, rng: np.random.Generator) -> np.ndarray:
    """(15, 3) model-frame offsets of one scripted session: one real repetition's, all centres together."""
    offsets = _calibration_file(name).get("session_offsets_m")
    if not offsets:
        raise ValueError(
            f"Kinect error calibration {name!r} has no session_offsets_m table: rewrite it with "
            "python -m kinescore.reference.kinect_preset"
        )
    drawn = offsets[int(rng.integers(len(offsets)))]
    return np.array([drawn[joint] for joint in MODEL_JOINT_CENTRES])


def centre_errors(name: str, observed_camera: np.ndarray, dt: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 15, 3) model-frame errors of the 15 centres of (n, 25, 3) noiseless camera-space joints."""
    table = calibration(name)
    centres = camera_to_model(observed_camera[:, KINECT_OF_CENTRE])
    pose = np.nan_to_num(pose_variables(centres), nan=0.0)
    n = centres.shape[0]
    offsets = session_offset(name, rng)
    unit_noise = [ar1(rng, n, (3,), np.ones(3), dt, table[j]["jitter_tau_s"]) for j in MODEL_JOINT_CENTRES]
    source = {
        j: (MODEL_JOINT_CENTRES.index("SpineBase") if j in PELVIS else i) for i, j in enumerate(MODEL_JOINT_CENTRES)
    }
    errors = np.empty((n, len(MODEL_JOINT_CENTRES), 3))
    for i, joint in enumerate(MODEL_JOINT_CENTRES):
        t = table[joint]
        knots = np.asarray(t["knots_deg"])
        value = pose[:, POSE_VARIABLES.index(t["pose_variable"])]
        bias = pose_bias(value, knots, np.asarray(t["bias_m"]))
        extra = pose_bias(value, knots, np.asarray(t["extra_sd_m"]))
        sd = np.sqrt(np.asarray(t["jitter_sd_m"]) ** 2 + extra**2)
        errors[:, i] = offsets[i] + bias + sd * unit_noise[source[joint]]
    return errors


def kinect_errors(name: str, observed_camera: np.ndarray, dt: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 25, 3) camera-space errors of all Kinect joints (followers take their centres' errors)."""
    centre = centre_errors(name, observed_camera, dt, rng)
    out = np.zeros((observed_camera.shape[0], N_KINECT_JOINTS, 3))
    out[:, KINECT_OF_CENTRE] = centre
    for joint, parents in FOLLOWERS.items():
        out[:, KINECT_INDEX[joint]] = np.mean([centre[:, MODEL_JOINT_CENTRES.index(p)] for p in parents], axis=0)
    return model_to_camera(out)
