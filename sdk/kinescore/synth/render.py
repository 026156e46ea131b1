"""From scripted coordinates to the 25 Kinect joints: placing the body on the floor, then the joints.

The pelvis translation is solved frame by frame so that the feet that carry the body stay where
they stood (height and place): that is what makes the pelvis go down and back in a squat and
forward and up when one stands from a chair. While walking into view the pelvis follows the walk
path and the lower ankle stays at floor height. The model gives 15 joint centres; the 10 Kinect
joints it lacks are placed from the model's segment frames (Pinocchio placements): SpineMid and
Neck on the spine, the hand points beyond the wrist along the forearm, the foot ahead of the ankle.
Everything here is in the model's world frame (the camera at the origin); synth.session converts.
"""

from __future__ import annotations

import numpy as np

from kinescore.model.body import BodyModel
from kinescore.sensors.kinect import KINECT_INDEX, N_KINECT_JOINTS
from kinescore.sensors.mapping import KINECT_OF_CENTRE, MODEL_JOINT_CENTRES
from kinescore.synth.subject import Subject
from kinescore.synth.trajectory import Trajectories

_CENTRE = {name: i for i, name in enumerate(MODEL_JOINT_CENTRES)}
_ANKLES = (_CENTRE["AnkleRight"], _CENTRE["AnkleLeft"])
# Placement of the joints the model lacks, as fractions of body height (Winter 2009 hand and foot
# dimensions, Kinect v2 joint conventions: Hand is the palm centre, HandTip the finger tips).
SPINE_MID_FRACTION = 0.5  # of SpineBase -> SpineShoulder
SPINE_MID_BACK = 0.008  # behind that line (lumbar lordosis), / height
NECK_FRACTION = 0.4  # of SpineShoulder -> Head
HAND_FRACTION = 0.045  # wrist -> palm centre along the forearm, / height
HAND_TIP_FRACTION = 0.095
THUMB_ALONG_FRACTION = 0.03
THUMB_SIDE_FRACTION = 0.025  # toward the thumb: forward when the arm hangs with the palm against the thigh
FOOT_FORWARD_FRACTION = 0.055
FOOT_DOWN_FRACTION = 0.02
FOOT_LIFT_M = 0.05  # above this ankle lift the foot follows the shank rather than lying flat


def place_body(model: BodyModel, subject: Subject, traj: Trajectories) -> np.ndarray:
    """Parameter vectors (n, n_params) with the pelvis translation that keeps the stance feet in place."""
    n = traj.coordinates.shape[0]
    params = np.zeros((n, model.n_params))
    params[:, : model.n_coords] = traj.coordinates
    params[:, model.n_coords :] = subject.lengths
    i_tx, i_ty, i_tz = model.index("pelvis_tx"), model.index("pelvis_ty"), model.index("pelvis_tz")
    ankle_y = subject.floor_y_m + subject.ankle_height_m
    rest_spot = np.array([-subject.distance_m, 0.0, subject.lateral_m])
    # Where the right and left ankles stand: from the rest pose at the rest spot, or from the first
    # frame after a walk into view (standing, facing the camera).
    anchors: np.ndarray | None = None
    if traj.walk_z is None:
        rest = np.concatenate([traj.rest, subject.lengths])
        rest[[i_tx, i_ty, i_tz]] = 0.0
        ankles = model.positions(rest)[list(_ANKLES)]
        anchors = ankles + rest_spot + np.array([0.0, ankle_y - ankles[:, 1].min(), 0.0])

    for k in range(n):
        p = params[k]
        p[[i_tx, i_ty, i_tz]] = 0.0
        ankles = model.positions(p)[list(_ANKLES)]
        if traj.walk_z is not None and (traj.walking[k] or anchors is None):
            shift = rest_spot + np.array([0.0, ankle_y - ankles[:, 1].min(), traj.walk_z[k]])
            if not traj.walking[k]:
                anchors = ankles + shift
        else:
            assert anchors is not None  # set at the rest spot, or by the first frame of the walk
            legs = np.flatnonzero(traj.stance[k]) if traj.stance[k].any() else np.arange(2)
            shift = (anchors[legs] - ankles[legs]).mean(axis=0)
        p[[i_tx, i_ty, i_tz]] = shift
    return params


def _joint_rotation(model: BodyModel, joint: str) -> np.ndarray:
    return model.pin_data.oMi[model.pin_model.getJointId(joint)].rotation


def kinect_joints(model: BodyModel, params: np.ndarray, subject: Subject) -> np.ndarray:
    """(n, 25, 3) Kinect joints in the model's world frame: the 15 model centres exactly, 10 placed."""
    h = subject.height_m
    floor_ankle_y = subject.floor_y_m + subject.ankle_height_m
    up = np.array([0.0, 1.0, 0.0])
    out = np.empty((params.shape[0], N_KINECT_JOINTS, 3))
    K = KINECT_INDEX
    for k, p in enumerate(params):
        centres = model.positions(p)  # also updates model.pin_data placements used below
        joints = out[k]
        joints[KINECT_OF_CENTRE] = centres
        base, shoulder, head = (
            centres[_CENTRE["SpineBase"]],
            centres[_CENTRE["SpineShoulder"]],
            centres[_CENTRE["Head"]],
        )
        thorax = _joint_rotation(model, "trunk_length")
        joints[K["SpineMid"]] = base + SPINE_MID_FRACTION * (shoulder - base) - SPINE_MID_BACK * h * thorax[:, 0]
        joints[K["Neck"]] = shoulder + NECK_FRACTION * (head - shoulder)
        for side, suffix in (("Right", "r"), ("Left", "l")):
            elbow, wrist = centres[_CENTRE[f"Elbow{side}"]], centres[_CENTRE[f"Wrist{side}"]]
            along = (wrist - elbow) / np.linalg.norm(wrist - elbow)
            forward = _joint_rotation(model, f"forearm_length_{suffix}")[:, 0]
            joints[K[f"Hand{side}"]] = wrist + HAND_FRACTION * h * along
            joints[K[f"HandTip{side}"]] = wrist + HAND_TIP_FRACTION * h * along
            joints[K[f"Thumb{side}"]] = wrist + THUMB_ALONG_FRACTION * h * along + THUMB_SIDE_FRACTION * h * forward
            ankle = centres[_CENTRE[f"Ankle{side}"]]
            shank = _joint_rotation(model, f"shank_length_{suffix}")
            lifted = float(np.clip((ankle[1] - floor_ankle_y) / FOOT_LIFT_M, 0.0, 1.0))
            flat = shank[:, 0] - shank[1, 0] * up
            flat_norm = np.linalg.norm(flat)
            flat = flat / flat_norm if flat_norm > 1e-9 else shank[:, 0]
            ahead = (1.0 - lifted) * flat + lifted * shank[:, 0]
            below = (1.0 - lifted) * up + lifted * shank[:, 1]
            joints[K[f"Foot{side}"]] = ankle + FOOT_FORWARD_FRACTION * h * ahead - FOOT_DOWN_FRACTION * h * below
    return out
