"""Joint angles computed directly from one frame's joint centres, segment by segment.

This is the "geometric" baseline of the accuracy benchmark (angles from raw Kinect joint centres,
no model fitting, no filtering) and the starting point of the one-frame kinematic optimisation.
It inverts the model's own conventions (model.coordinates): each ball joint is an intrinsic Z-X-Y
Euler sequence; the left side is solved as the mirror image (Z -> -Z) of the right side.
Rows that are NaN give NaN angles for the coordinates they determine.
"""

from __future__ import annotations

import math

import numpy as np

from kinescore.model.body import BodyModel
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

_C = {name: i for i, name in enumerate(MODEL_JOINT_CENTRES)}
_MIRROR = np.array([1.0, 1.0, -1.0])
TWO_PI = 2.0 * np.pi


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 1e-12 else np.full(3, np.nan)


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _euler_zxy(r: np.ndarray) -> tuple[float, float, float]:
    """R = Rz(a) Rx(b) Ry(c) -> (a, b, c)."""
    b = np.arcsin(np.clip(r[2, 1], -1.0, 1.0))
    a = np.arctan2(-r[0, 1], r[1, 1])
    c = np.arctan2(-r[2, 0], r[2, 2])
    return float(a), float(b), float(c)


def _ball_and_hinge(d_upper: np.ndarray, d_lower: np.ndarray, hinge_sign: float) -> tuple[float, ...]:
    """A right-side Z-X-Y ball joint with a hanging (-Y) segment, followed by a hinge about sign*Z.

    d_upper, d_lower: the two segments' directions in the ball joint's parent frame.
    Returns (flexion, adduction, rotation, hinge).
    """
    d = _unit(d_upper)
    add = float(np.arcsin(np.clip(-d[2], -1.0, 1.0)))
    flex = float(np.arctan2(d[0], -d[1]))
    frame = _rz(flex) @ _rx(add)
    w = _unit(frame.T @ d_lower)
    hinge = float(np.arccos(np.clip(-w[1], -1.0, 1.0)))
    # hinge about +Z: w = (cos r sin h, -cos h, -sin r sin h); about -Z: (-cos r sin h, -cos h, sin r sin h)
    rot = float(np.arctan2(-hinge_sign * w[2], hinge_sign * w[0])) if np.sin(hinge) > 1e-3 else 0.0
    return flex, add, rot, hinge


def _wrap_into(value: float, lower: float, upper: float) -> float:
    """The 2π-equivalent of an angle that lies in [lower, upper], or the one nearest to it."""
    # Scalar floats, not a numpy array of the five candidates: ~40 calls a frame, and a (re)start of the
    # filter runs this on a live worker's frame thread (same values, bit for bit).
    best, best_score = value, math.inf
    for turns in (-2, -1, 0, 1, 2):
        candidate = value + TWO_PI * turns
        score = max(lower - candidate, 0.0) + max(candidate - upper, 0.0) + 1e-9 * abs(candidate)
        if score < best_score:
            best, best_score = candidate, score
    return float(best)


# The second Euler branch is taken only when the limits rule the first out by more than this: with a
# nearly straight elbow or knee the axial rotation is barely observable, and noise alone would
# otherwise flip the estimate between two branches that put the segment in the same place.
BRANCH_MARGIN_RAD = np.radians(20.0)


def _best_branch(
    model: BodyModel, names: tuple[str, ...], flex: float, add: float, rot: float, *rest: float
) -> tuple[float, ...]:
    """A Z-X-Y Euler triple has two solutions, (a, b, c) and (a+π, π-b, c+π): keep the one the limits allow.

    The principal branch (|b| <= 90°) is kept unless its limit violation exceeds the other's by
    BRANCH_MARGIN_RAD. Angles are wrapped by 2π into (or nearest to) their limits.
    """
    candidates = []
    for branch in ((flex, add, rot), (flex + np.pi, np.pi - add, rot + np.pi)):
        values, violation = [], 0.0
        for name, value in zip(names, (*branch, *rest), strict=False):
            if name in model.coordinate_names:
                i = model.index(name)
                value = _wrap_into(value, model.lower[i], model.upper[i])
                violation += max(model.lower[i] - value, 0.0) + max(value - model.upper[i], 0.0)
            values.append(value)
        candidates.append((tuple(values), violation))
    (principal, v_principal), (other, v_other) = candidates
    # NaN (missing centres) compares False: the principal branch is kept.
    return other if v_principal - v_other > BRANCH_MARGIN_RAD else principal


def geometric_parameters(model: BodyModel, centres: np.ndarray) -> np.ndarray:
    """(15, 3) joint centres in the model frame -> a parameter vector [coordinates, lengths]; angles are
    wrapped into (or nearest to) the joint limits but not clipped."""
    p = np.asarray(centres, dtype=float)
    out = np.full(model.n_params, np.nan)

    def set_(name: str, value: float) -> None:
        if name in model.coordinate_names:
            out[model.index(name)] = value

    def length(name: str, *pairs: tuple[str, str]) -> None:
        # math on scalars, as np.linalg.norm and np.mean compute them (same bits, a third of the frame's cost).
        values = [math.sqrt(d.dot(d)) for d in (p[_C[b]] - p[_C[a]] for a, b in pairs)]
        values = [v for v in values if math.isfinite(v)]
        out[model.n_coords + model.length_index(name)] = sum(values) / len(values) if values else np.nan

    base, hip_r, hip_l = p[_C["SpineBase"]], p[_C["HipRight"]], p[_C["HipLeft"]]
    out[model.index("pelvis_tx") : model.index("pelvis_tz") + 1] = base
    z = _unit(hip_r - hip_l)
    forward = 0.5 * (hip_r + hip_l) - base
    x = _unit(forward - forward.dot(z) * z)
    pelvis = np.column_stack([x, np.cross(z, x), z])
    tilt, list_, rotation = _best_branch(model, ("pelvis_tilt", "pelvis_list", "pelvis_rotation"), *_euler_zxy(pelvis))
    set_("pelvis_tilt", tilt)
    set_("pelvis_list", list_)
    set_("pelvis_rotation", rotation)

    # Trunk: SpineBase -> SpineShoulder is the thorax +Y axis; the shoulder line fixes its rotation.
    u = _unit(pelvis.T @ (p[_C["SpineShoulder"]] - base))
    has_bending = "lumbar_bending" in model.coordinate_names
    bend = float(np.arcsin(np.clip(u[2], -1.0, 1.0))) if has_bending else 0.0
    ext = float(np.arctan2(-u[0], u[1]))
    lumbar = _rz(ext) @ _rx(bend)
    twist = 0.0
    if "lumbar_rotation" in model.coordinate_names:
        s = (pelvis @ lumbar).T @ (p[_C["ShoulderRight"]] - p[_C["ShoulderLeft"]])
        twist = float(np.arctan2(s[0], s[2]))
    set_("lumbar_extension", ext)
    set_("lumbar_bending", bend)
    set_("lumbar_rotation", twist)
    thorax = pelvis @ lumbar @ _ry(twist)
    spine_shoulder = p[_C["SpineShoulder"]]

    for side, suffix in (("Right", "r"), ("Left", "l")):
        flip = _MIRROR if suffix == "l" else np.ones(3)
        # Legs, in the pelvis frame, mirrored for the left side.
        hip, knee, ankle = p[_C[f"Hip{side}"]], p[_C[f"Knee{side}"]], p[_C[f"Ankle{side}"]]
        names = tuple(f"{n}_{suffix}" for n in ("hip_flexion", "hip_adduction", "hip_rotation", "knee_angle"))
        angles = _ball_and_hinge(flip * (pelvis.T @ (knee - hip)), flip * (pelvis.T @ (ankle - knee)), -1.0)
        for name, value in zip(names, _best_branch(model, names, *angles), strict=True):
            set_(name, value)
        # Shoulder girdle: the clavicle swings the shoulder about the thorax's forward axis.
        v = flip * (thorax.T @ (p[_C[f"Shoulder{side}"]] - spine_shoulder))
        elevation = float(np.arctan2(v[1], v[2]))
        set_(f"clavicle_elev_{suffix}", elevation)
        clavicle = thorax @ (np.diag(flip) @ _rx(-elevation) @ np.diag(flip))
        shoulder, elbow, wrist = p[_C[f"Shoulder{side}"]], p[_C[f"Elbow{side}"]], p[_C[f"Wrist{side}"]]
        names = tuple(f"{n}_{suffix}" for n in ("arm_flex", "arm_add", "arm_rot", "elbow_flex"))
        angles = _ball_and_hinge(flip * (clavicle.T @ (elbow - shoulder)), flip * (clavicle.T @ (wrist - elbow)), 1.0)
        for name, value in zip(names, _best_branch(model, names, *angles), strict=True):
            set_(name, value)

    length("pelvis", ("SpineBase", "HipRight"), ("SpineBase", "HipLeft"))
    length("trunk", ("SpineBase", "SpineShoulder"))
    length("neck", ("SpineShoulder", "Head"))
    length("clavicle", ("SpineShoulder", "ShoulderRight"), ("SpineShoulder", "ShoulderLeft"))
    for side, suffix in (("Right", "r"), ("Left", "l")):
        length(f"thigh_{suffix}", (f"Hip{side}", f"Knee{side}"))
        length(f"shank_{suffix}", (f"Knee{side}", f"Ankle{side}"))
        length(f"upper_arm_{suffix}", (f"Shoulder{side}", f"Elbow{side}"))
        length(f"forearm_{suffix}", (f"Elbow{side}", f"Wrist{side}"))
    return out
