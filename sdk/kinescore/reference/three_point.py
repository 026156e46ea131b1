"""Joint angles straight from joint centres, three points at a time: the check on the reference fit.

Independent of the model's kinematics (no Euler sequence, no fit), so that a reference fit that went
wrong (a knee stuck at its limit, a pelvis tilted the wrong way) shows up as a disagreement. Centres
are (n, 15, 3) in the model frame (X forward, Y up, Z right; `MODEL_JOINT_CENTRES` order), angles in
radians, NaN where a centre is missing:

- knee_angle_r/l: the angle between the thigh (hip -> knee) and the shank (knee -> ankle), 0 straight;
- elbow_flex_r/l: the same for the upper arm (shoulder -> elbow) and the forearm (elbow -> wrist);
- shoulder_elevation_r/l: the angle between the upper arm and the trunk's downward axis
  (SpineShoulder -> SpineBase), the humerus elevation of `kinescore.model.derived`;
- hip_flexion_r/l: the thigh in the pelvis's sagittal plane, atan2(d.x, -d.y), with the pelvis frame
  of the centres (Z = HipLeft -> HipRight, X = SpineBase -> hip midpoint made perpendicular to Z,
  Y = Z x X): with the reference's SpineBase (behind the hips along mid-ASIS -> mid-PSIS,
  `reference.angles.model_consistent_spine_base`) X is the ASIS-PSIS axis, so this is the hip flexion
  relative to the marker pelvis;
- lumbar_extension: the trunk axis (SpineBase -> SpineShoulder) in the same plane, atan2(-u.x, u.y);
- trunk_thigh_r/l: hip flexion minus lumbar extension, the thigh against the trunk's downward axis
  in that plane: what a fit sees even when it gets the pelvis tilt wrong (tilt cancels out).
"""

from __future__ import annotations

import numpy as np

from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

_C = {name: i for i, name in enumerate(MODEL_JOINT_CENTRES)}
SIDES = (("Right", "r"), ("Left", "l"))


def _unit(v: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) the angle between (n, 3) vectors, radians (atan2 of |a x b| and a.b: accurate near 0 and pi)."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def pelvis_frame(centres: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, z) unit axes (n, 3) of the pelvis from its three centres (see the module doc)."""
    base, right, left = (centres[:, _C[n]] for n in ("SpineBase", "HipRight", "HipLeft"))
    z = _unit(right - left)
    forward = 0.5 * (right + left) - base
    x = _unit(forward - np.sum(forward * z, axis=-1, keepdims=True) * z)
    return x, np.cross(z, x), z


def three_point_angles(centres: np.ndarray) -> dict[str, np.ndarray]:
    """The angles of the module doc (radians, (n,) each) of (n, 15, 3) model-frame joint centres."""
    p = np.asarray(centres, dtype=float)
    if p.ndim != 3 or p.shape[1:] != (len(MODEL_JOINT_CENTRES), 3):
        raise ValueError(f"expected (n_frames, {len(MODEL_JOINT_CENTRES)}, 3) joint centres, got {p.shape}")
    x, y, _ = pelvis_frame(p)
    trunk = p[:, _C["SpineShoulder"]] - p[:, _C["SpineBase"]]
    out = {"lumbar_extension": np.arctan2(-np.sum(trunk * x, axis=1), np.sum(trunk * y, axis=1))}
    for side, s in SIDES:
        hip, knee, ankle = (p[:, _C[j + side]] for j in ("Hip", "Knee", "Ankle"))
        shoulder, elbow, wrist = (p[:, _C[j + side]] for j in ("Shoulder", "Elbow", "Wrist"))
        thigh = knee - hip
        out[f"knee_angle_{s}"] = angle_between(thigh, ankle - knee)
        out[f"elbow_flex_{s}"] = angle_between(elbow - shoulder, wrist - elbow)
        out[f"shoulder_elevation_{s}"] = angle_between(elbow - shoulder, -trunk)
        out[f"hip_flexion_{s}"] = np.arctan2(np.sum(thigh * x, axis=1), -np.sum(thigh * y, axis=1))
        out[f"trunk_thigh_{s}"] = out[f"hip_flexion_{s}"] - out["lumbar_extension"]
    return out
