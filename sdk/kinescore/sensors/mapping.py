"""The one place where Kinect joints become model measurements.

- Which 15 of the 25 Kinect v2 joints the model measures (the joint centres the paper keeps), in
  the order the model and the filter use.
- The fixed change of axes from Kinect camera space (x toward the camera's left, i.e. the
  subject's right when facing the sensor; y up; z away from the sensor) to the model's world frame,
  named as in OpenSim/ISB: X forward (toward the camera), Y up, Z to the subject's right.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from kinescore.hints import suggest
from kinescore.sensors.kinect import KINECT_INDEX, TrackingState

if TYPE_CHECKING:
    from kinescore.sensors.frame import Frame

MODEL_JOINT_CENTRES: tuple[str, ...] = (
    "SpineBase",
    "SpineShoulder",
    "Head",
    "ShoulderRight",
    "ElbowRight",
    "WristRight",
    "ShoulderLeft",
    "ElbowLeft",
    "WristLeft",
    "HipRight",
    "KneeRight",
    "AnkleRight",
    "HipLeft",
    "KneeLeft",
    "AnkleLeft",
)
N_JOINT_CENTRES = len(MODEL_JOINT_CENTRES)


def model_joint_centre(name: str) -> str:
    """`name` if it is one of the model's joint centres, else a ValueError that suggests the nearest one
    (the check of every file that names a centre: a sensor kind's map, a tuning's per-joint R)."""
    if name not in MODEL_JOINT_CENTRES:
        raise ValueError(f"'{name}' is not one of the model's joint centres{suggest(name, MODEL_JOINT_CENTRES)}")
    return name


# Index of each model joint centre among the 25 Kinect joints.
KINECT_OF_CENTRE: np.ndarray = np.array([KINECT_INDEX[n] for n in MODEL_JOINT_CENTRES], dtype=np.intp)

# p_model = CAMERA_TO_MODEL @ p_camera: X_model = -z_cam, Y_model = y_cam, Z_model = x_cam (a rotation, det +1).
CAMERA_TO_MODEL: np.ndarray = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
MODEL_TO_CAMERA: np.ndarray = CAMERA_TO_MODEL.T.copy()


def camera_to_model(points_camera: np.ndarray) -> np.ndarray:
    """(..., 3) camera-space points -> the same points in the model's world frame."""
    return np.asarray(points_camera, dtype=float) @ CAMERA_TO_MODEL.T


def model_to_camera(points_model: np.ndarray) -> np.ndarray:
    """(..., 3) model-frame points -> Kinect camera space."""
    return np.asarray(points_model, dtype=float) @ MODEL_TO_CAMERA.T


# The compiled gather (sensors/mapping_kernel.py), loaded at the first measurement: importing numba
# here would load it, and scipy with it, for every `kinescore ... --help` (tests/test_cli.py).
_kernel: Callable[..., None] | None = None
_NOT_TRACKED = int(TrackingState.NOT_TRACKED)


def _load_kernel() -> Callable[..., None]:
    global _kernel
    from kinescore.sensors.mapping_kernel import centres_and_states

    _kernel = centres_and_states
    return _kernel


def model_measurement(positions_camera: np.ndarray, tracking: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinect joints (25, 3) camera space -> the model's 15 joint centres (model frame) and their states.

    Works on one frame or on stacked frames alike ((n, 25, 3) and (n, 25)). A joint whose position is
    not finite is reported NOT_TRACKED whatever the sensor said.
    """
    positions = np.ascontiguousarray(positions_camera, dtype=float)
    codes = np.ascontiguousarray(tracking, dtype=np.int8)
    lead, n_joints = positions.shape[:-2], positions.shape[-2]
    centres = np.empty((*lead, N_JOINT_CENTRES, 3))
    states = np.empty((*lead, N_JOINT_CENTRES), dtype=np.int8)
    (_kernel or _load_kernel())(
        positions.reshape(-1, n_joints, 3),
        codes.reshape(-1, n_joints),
        KINECT_OF_CENTRE,
        CAMERA_TO_MODEL,
        _NOT_TRACKED,
        centres.reshape(-1, N_JOINT_CENTRES, 3),
        states.reshape(-1, N_JOINT_CENTRES),
    )
    return centres, states


def recording_measurement(frames: Sequence[Frame]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A whole recording's frames -> (times (n,), centres (n, 15, 3) model frame, states (n, 15))."""
    times = np.array([f.t for f in frames], dtype=float)
    if not frames:
        return times, np.zeros((0, N_JOINT_CENTRES, 3)), np.zeros((0, N_JOINT_CENTRES), dtype=np.int8)
    positions = np.stack([f.positions for f in frames])
    centres, states = model_measurement(positions, np.stack([f.tracking for f in frames]))
    return times, centres, states
