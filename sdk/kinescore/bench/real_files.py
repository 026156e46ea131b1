"""The UI-PRMD repetition files of `kinescore bench real`: each file's Kinect and Vicon frames, the
geometric angles the detector is fed, its leading still frames and its peak, and the Vicon ROM of
the primary joints that tells which side moved (kinescore.bench.real has the whole method)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kinescore.exercise import Profile
from kinescore.exercise.derived import all_derived_angles
from kinescore.exercise.scoring import targets_for_side
from kinescore.exercise.signal import Signal
from kinescore.model import BodyModel
from kinescore.model.geometric import geometric_parameters
from kinescore.reference.three_point import angle_between, three_point_angles
from kinescore.reference.vicon_angles import VICON_ANGLE_COLUMNS, read_vicon_angles
from kinescore.sensors import read_recording, recording_measurement
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES
from kinescore.sensors.readers.uiprmd_layout import Repetition, repetitions

KINECT_RATE_HZ = 30.0
STILL_M = 0.03  # a joint centre within 3 cm of its first position: still (Kinect noise is 1-2 cm)
SIDE_RATIO = 1.5
_C = {name: i for i, name in enumerate(MODEL_JOINT_CENTRES)}


@dataclass(eq=False)
class Source:
    """One device's view of one repetition file: frames, rate, and the angles the detector is fed."""

    rate: float
    centres: np.ndarray  # (n, 15, 3) model frame
    states: np.ndarray  # (n, 15)
    geometric: np.ndarray  # (n, n_params) geometric parameters of the centres
    still: int = 0  # leading still frames
    peak: int = 0  # frame of the profile signal's peak

    @property
    def n(self) -> int:
        return len(self.centres)


@dataclass(eq=False)
class RepFile:
    """One UI-PRMD repetition: its Kinect and Vicon sources and the Vicon ROM of the primary joints."""

    name: str
    incorrect: bool
    kinect: Source
    vicon: Source
    vicon_rom: dict[str, float]  # deg, by joint: Vicon/Angles where mapped, else three-point
    kinect_geometric_rom: dict[str, float]  # deg
    side: str  # "right", "left" or "both": the limb that moved


def available(root: Path, movement: str, subject: int, incorrect: bool) -> list[int]:
    """Repetition numbers with Kinect and Vicon positions under root."""
    return [r.episode for r in repetitions(root, movement, subject, correct=not incorrect)]


def leading_still(centres: np.ndarray, threshold_m: float = STILL_M) -> int:
    """How many leading frames keep every joint centre within threshold of its first position."""
    moved = np.nanmax(np.linalg.norm(centres - centres[:1], axis=-1), axis=1)
    beyond = np.flatnonzero(~(moved <= threshold_m))
    return int(beyond[0]) if beyond.size else len(centres)


def angle_series(model: BodyModel, params: np.ndarray, names: Iterable[str]) -> dict[str, np.ndarray]:
    """(n,) radians per name, coordinates and derived angles, from (n, n_params) parameters."""
    coords = model.coordinate_names
    out = {}
    for name in names:
        if name in coords:
            out[name] = params[:, coords.index(name)]
        else:
            out[name] = np.array(
                [all_derived_angles(dict(zip(coords, row, strict=False)), (name,))[name] for row in params]
            )
    return out


def _three_point(centres: np.ndarray) -> dict[str, np.ndarray]:
    angles = three_point_angles(centres)
    down = centres[:, _C["SpineBase"]] - centres[:, _C["SpineShoulder"]]
    for side, suffix in (("Right", "r"), ("Left", "l")):
        forearm = centres[:, _C[f"Wrist{side}"]] - centres[:, _C[f"Elbow{side}"]]
        angles[f"forearm_elevation_{suffix}"] = angle_between(forearm, down)
    return angles


def _rom(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.degrees(np.ptp(finite))) if finite.size else math.nan


def primary_pair(profile: Profile) -> tuple[str, str]:
    """The primary joint of each side: the first target joint of the right side and of the left side."""
    exercise = profile.exercise
    right = next(iter(targets_for_side(exercise, "right")))
    left = next(iter(targets_for_side(exercise, "left")))
    return right, left


def _moving_mean(values: np.ndarray, width: int) -> np.ndarray:
    """The mean over `width` frames centred on each frame, the ends padded with the end values (zero
    padding pulled a negative signal's ends up: shoulder_rotation's, -150 deg at rest, peaked at frame 0)."""
    padded = np.pad(values, (width // 2, width - 1 - width // 2), mode="edge")
    return np.convolve(padded, np.ones(width) / width, mode="valid")


def peak_frame(values: np.ndarray, rate: float, still: int, either_end: bool = False) -> int:
    """The frame of a repetition's peak on its signal (deg or rad, (n,)), smoothed over 0.2 s.

    Usually the signal's largest value. For a profile that may rest at either end (sit-to-stand: a
    UI-PRMD file stands, sits and stands), the largest value is the most *standing* frame, which may be
    the file's end: there the peak is the frame farthest from the file's own opening level (the median of
    its leading still frames, at least its first 0.2 s)."""
    width = max(1, int(round(0.2 * rate)))
    if not either_end:
        return int(np.argmax(_moving_mean(np.nan_to_num(values, nan=-np.inf), width)))
    smooth = _moving_mean(values, width)  # NaN where a window holds an untracked frame
    opening = values[: max(still, width)]
    finite = np.isfinite(values)
    if not np.isfinite(smooth).any():
        return 0
    level = float(np.nanmedian(opening)) if np.isfinite(opening).any() else float(values[finite][0])
    return int(np.nanargmax(np.abs(smooth - level)))


def _source(
    model: BodyModel, centres: np.ndarray, states: np.ndarray, rate: float, signal: Callable, either_end: bool
) -> Source:
    geometric = np.stack([geometric_parameters(model, frame) for frame in centres])
    source = Source(rate, centres, states, geometric, still=leading_still(centres))
    values = np.asarray(signal(geometric), dtype=float)
    source.peak = peak_frame(values, rate, source.still, either_end)
    return source


def load_file(
    root: Path, movement: str, subject: int, rep: int, incorrect: bool, profile: Profile, model: BodyModel
) -> RepFile:
    repetition = Repetition(movement, subject, rep, correct=not incorrect)
    recording = read_recording(repetition.path(root, "Kinect", "positions"), format="uiprmd")
    _, k_centres, k_states = recording_measurement(recording.frames)
    from kinescore.reference.angles import vicon_reference_centres

    v_centres, v_rate = vicon_reference_centres(str(repetition.path(root, "Vicon", "positions")))
    v_states = np.full(v_centres.shape[:2], 2, dtype=np.int8)
    right, left = primary_pair(profile)
    names = list(dict.fromkeys(profile.exercise.coordinates_used() | {right, left}))
    three_point = _three_point(v_centres)
    angles_path = repetition.find(root, "Vicon", "angles")
    lab = read_vicon_angles(angles_path) if angles_path is not None else {}
    vicon_rom = {}
    for joint in (right, left):
        if joint in VICON_ANGLE_COLUMNS and joint in lab:
            vicon_rom[joint] = _rom(lab[joint])
        elif joint in three_point:
            vicon_rom[joint] = _rom(three_point[joint])
    r_rom, l_rom = vicon_rom.get(right, math.nan), vicon_rom.get(left, math.nan)
    if r_rom > SIDE_RATIO * l_rom:
        side = "right"
    elif l_rom > SIDE_RATIO * r_rom:
        side = "left"
    else:
        side = "both"
    signal = _signal_function(profile, model, names, side)
    either_end = profile.exercise.repetition.rest_at_either_end
    kinect = _source(model, k_centres, k_states, float(recording.rate_hz or KINECT_RATE_HZ), signal, either_end)
    vicon = _source(model, v_centres, v_states, float(v_rate), signal, either_end)
    geometric = angle_series(model, kinect.geometric, (right, left))
    kinect_rom = {j: _rom(v) for j, v in geometric.items()}
    return RepFile(repetition.label, incorrect, kinect, vicon, vicon_rom, kinect_rom, side)


def _signal_function(
    profile: Profile, model: BodyModel, names: Sequence[str], side: str
) -> Callable[[np.ndarray], np.ndarray]:
    """The profile's signal on (n, n_params) parameters: the signal of the file's `side` (the limb the Vicon
    says moved) where the profile has one, else the larger of its sides' signals frame by frame. Not the
    larger always: a forearm resting upright reads -150 deg on shoulder_rotation's signal while the
    other, hanging, reads -25, so the still arm's was the larger, and the 'peak' of an m09 file anywhere."""
    sides = profile.exercise.repetition.signals
    signals = [Signal(profile.exercise.signal(s)) for s in ([side] if side in sides else sides)]

    def evaluate(params: np.ndarray) -> np.ndarray:
        angles = angle_series(model, params, names)
        return np.nanmax(np.stack([np.asarray(s(angles), dtype=float) for s in signals]), axis=0)

    return evaluate
