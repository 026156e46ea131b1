"""The shoulder as a ball joint without a singularity: exponential coordinates, and the OpenSim angles.

OpenSim's (and the paper's) shoulder is an intrinsic Z-X-Y Euler triple — flexion, adduction, axial
rotation — which is singular at ±90° adduction: every lateral arm raise passes through it, and a
filter whose state is those three angles cannot follow the arm there (the flexion and the rotation
swing by 180° in opposite directions while the arm moves a few degrees). The filter's model can
instead carry the shoulder as its rotation vector φ = A·p (exponential coordinates, R = exp([φ]×),
Pinocchio's `exp3`), where A = [a₁ a₂ a₃] holds the three Euler axes (signed, mirrored on the left),
so that p ≈ (flexion, adduction, rotation) near the arm hanging down. The exponential map's
derivative (Pinocchio's `Jexp3`, the right Jacobian) is invertible for |φ| < 2π, which covers every
orientation a humerus reaches (arm overhead by flexion or by abduction is |φ| = π): no singularity in
the range of motion. The same limits bound p as bound the Euler angles (they coincide near rest).

The reported coordinates keep their OpenSim names and meaning: `euler_from_rotation` gives the Z-X-Y
angles of a rotation on the anatomical one of the two Euler branches, (f, a, r) and (f + π, π − a,
r + π) — inside the limits and nearest the arm hanging down — each within ±π of the middle of its
limits, holding the flexion where the adduction is within a degree of ±90° (there only f ∓ r is
defined). Z-X-Y angles are discontinuous near that singularity by their definition (the
branch nearest the neutral pose changes there); the humerus elevation (model.derived) is not. Written by hand (numba): the conversions run for every frame of every live session.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Within this of ±90° adduction (cos a below it) only f ∓ r is defined: the flexion is held.
SINGULAR_COS = math.sin(math.radians(1.0))


@njit(cache=True)
def _skew(phi: np.ndarray) -> np.ndarray:
    """[φ]×."""
    k = np.zeros((3, 3))
    k[0, 1], k[0, 2], k[1, 2] = -phi[2], phi[1], -phi[0]
    k[1, 0], k[2, 0], k[2, 1] = phi[2], -phi[1], phi[0]
    return k


@njit(cache=True)
def rotation_from_vector(phi: np.ndarray) -> np.ndarray:
    """exp([φ]×) (Rodrigues)."""
    angle = math.sqrt(phi[0] ** 2 + phi[1] ** 2 + phi[2] ** 2)
    k = _skew(phi)
    if angle < 1e-8:
        return np.eye(3) + k + 0.5 * (k @ k)
    return np.eye(3) + (math.sin(angle) / angle) * k + ((1.0 - math.cos(angle)) / angle**2) * (k @ k)


@njit(cache=True)
def right_jacobian(phi: np.ndarray) -> np.ndarray:
    """Jr(φ): exp([φ + δ]×) ≈ exp([φ]×) exp([Jr(φ) δ]×) (what Pinocchio's Jexp3 returns)."""
    angle = math.sqrt(phi[0] ** 2 + phi[1] ** 2 + phi[2] ** 2)
    k = _skew(phi)
    if angle < 1e-6:
        return np.eye(3) - 0.5 * k + (k @ k) / 6.0
    a = (1.0 - math.cos(angle)) / angle**2
    b = (angle - math.sin(angle)) / angle**3
    return np.eye(3) - a * k + b * (k @ k)


@njit(cache=True)
def vector_from_rotation(r: np.ndarray) -> np.ndarray:
    """log of a rotation matrix (|φ| ≤ π)."""
    cosine = min(1.0, max(-1.0, 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)))
    angle = math.acos(cosine)
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if angle < 1e-8:
        return 0.5 * axis
    if angle > math.pi - 1e-6:
        # Near π the antisymmetric part vanishes: the axis from the symmetric part's largest column.
        s = 0.5 * (r + r.T) - cosine * np.eye(3)
        i = np.argmax(np.array([s[0, 0], s[1, 1], s[2, 2]]))
        v = s[:, i] / math.sqrt(max(s[i, i], 1e-300))
        if v @ axis < 0.0:
            v = -v
        return angle * v
    return (angle / (2.0 * math.sin(angle))) * axis


@njit(cache=True)
def _zxy(r: np.ndarray) -> tuple[float, float, float]:
    """One solution of R = Rz(f) Rx(a) Ry(r), a in [-π/2, π/2]."""
    a = math.asin(min(1.0, max(-1.0, r[2, 1])))
    return math.atan2(-r[0, 1], r[1, 1]), a, math.atan2(-r[2, 0], r[2, 2])


@njit(cache=True)
def _nearest_shift(value: float, target: float) -> float:
    """value + 2πk nearest target."""
    return value + 2.0 * math.pi * round((target - value) / (2.0 * math.pi))


@njit(cache=True)
def euler_from_rotation(
    r: np.ndarray, previous: np.ndarray, lower: np.ndarray, upper: np.ndarray, signs: np.ndarray
) -> np.ndarray:
    """The OpenSim (f, a, r) of R in the signed axes (signs: ±1 of each Euler axis against Z, X, Y).

    The branch is the anatomical one: inside the limits and nearest the arm hanging down (the same
    rule as the filter's Euler branches), so that a reading never depends on how the arm got there;
    each angle within ±π of the middle of its limits. Where the adduction is within a degree of ±90°
    the flexion is held at its `previous` value (NaN: none) and the rotation solved for (only f ∓ r
    is defined there).
    """
    f0, a0, r0 = _zxy(r)
    candidates = np.empty((2, 3))
    candidates[0, 0], candidates[0, 1], candidates[0, 2] = f0, a0, r0
    candidates[1, 0], candidates[1, 1], candidates[1, 2] = f0 + math.pi, math.pi - a0, r0 + math.pi
    have_previous = not math.isnan(previous[0])
    best, best_cost = 0, np.inf
    for c in range(2):
        cost = 0.0
        for k in range(3):
            # Each angle within ±π of the middle of its limits (arm overhead reads 180°, not -180°).
            candidates[c, k] = _nearest_shift(signs[k] * candidates[c, k], 0.5 * (lower[k] + upper[k]))
            v = candidates[c, k]
            # Outside the limits counts by how far (a state at its rotation limit may report just past it).
            excess = max(lower[k] - v, v - upper[k], 0.0)
            cost += v * v + 100.0 * excess * excess
        if cost < best_cost:
            best, best_cost = c, cost
    out = candidates[best].copy()
    if have_previous and abs(math.cos(out[1])) < SINGULAR_COS:
        # Only f ∓ r is defined: keep the flexion, solve the rotation: Ry(s3 r) = Rx(s2 a)ᵀ Rz(s1 f)ᵀ R.
        f = previous[0]
        cf, sf = math.cos(signs[0] * f), math.sin(signs[0] * f)
        ca, sa = math.cos(signs[1] * out[1]), math.sin(signs[1] * out[1])
        rz = np.array([[cf, -sf, 0.0], [sf, cf, 0.0], [0.0, 0.0, 1.0]])
        rx = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
        m = rx.T @ rz.T @ r
        out[0] = f
        out[2] = _nearest_shift(signs[2] * math.atan2(m[0, 2], m[0, 0]), 0.5 * (lower[2] + upper[2]))
    return out


@njit(cache=True)
def rotation_from_euler(angles: np.ndarray, signs: np.ndarray) -> np.ndarray:
    """Rz(s1 f) Rx(s2 a) Ry(s3 r)."""
    f, a, r = signs[0] * angles[0], signs[1] * angles[1], signs[2] * angles[2]
    cf, sf, ca, sa, cr, sr = math.cos(f), math.sin(f), math.cos(a), math.sin(a), math.cos(r), math.sin(r)
    rz = np.array([[cf, -sf, 0.0], [sf, cf, 0.0], [0.0, 0.0, 1.0]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    ry = np.array([[cr, 0.0, sr], [0.0, 1.0, 0.0], [-sr, 0.0, cr]])
    return rz @ rx @ ry


# --- whole-vector kernels of BodyModel(shoulder="exp"): one compiled call per kinematics / report ---


@njit(cache=True)
def _vector_of(p: np.ndarray, signs: np.ndarray) -> np.ndarray:
    """φ = A p: p = (flexion-, adduction-, rotation-like) about the signed Z, X, Y axes."""
    return np.array([signs[1] * p[1], signs[2] * p[2], signs[0] * p[0]])


@njit(cache=True)
def configuration(
    params: np.ndarray,
    n_q: int,
    single_q: np.ndarray,
    single_param: np.ndarray,
    ball_q: np.ndarray,
    ball_params: np.ndarray,
    ball_signs: np.ndarray,
) -> np.ndarray:
    """Pinocchio's q: the 1-DoF joints' parameters, and each spherical shoulder's (x, y, z, w) quaternion."""
    q = np.empty(n_q)
    for i in range(single_q.size):
        q[single_q[i]] = params[single_param[i]]
    for b in range(ball_q.size):
        phi = _vector_of(params[ball_params[b]], ball_signs[b])
        angle = math.sqrt(phi[0] ** 2 + phi[1] ** 2 + phi[2] ** 2)
        scale = 0.5 if angle < 1e-12 else math.sin(0.5 * angle) / angle
        for k in range(3):
            q[ball_q[b] + k] = scale * phi[k]
        q[ball_q[b] + 3] = math.cos(0.5 * angle)
    return q


@njit(cache=True)
def parameter_jacobian(
    columns: np.ndarray,
    params: np.ndarray,
    n_params: int,
    ball_params: np.ndarray,
    ball_signs: np.ndarray,
    ball_columns: np.ndarray,
) -> np.ndarray:
    """(3c, n_params) from the point Jacobian over [parameters, the shoulders' local angular velocities]:
    ω_local = Jr(φ) dφ and dφ = A dp, so a shoulder's parameter columns are its ω columns times Jr(φ) A."""
    rows = columns.shape[0]
    jacobian = np.ascontiguousarray(columns[:, :n_params])
    for b in range(ball_params.shape[0]):
        signs = ball_signs[b]
        jr = right_jacobian(_vector_of(params[ball_params[b]], signs))
        # A's columns: s1·z, s2·x, s3·y -> Jr(φ) A.
        to_params = np.empty((3, 3))
        for i in range(3):
            to_params[i, 0] = jr[i, 2] * signs[0]
            to_params[i, 1] = jr[i, 0] * signs[1]
            to_params[i, 2] = jr[i, 1] * signs[2]
        first = ball_columns[b]
        for r in range(rows):
            for c in range(3):
                total = 0.0
                for i in range(3):
                    total += columns[r, first + i] * to_params[i, c]
                jacobian[r, ball_params[b, c]] = total
    return jacobian


@njit(cache=True)
def report(
    params: np.ndarray,
    previous: np.ndarray,
    ball_params: np.ndarray,
    ball_signs: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> np.ndarray:
    """A copy of `params` with each shoulder's exponential coordinates as its OpenSim Z-X-Y angles
    (`euler_from_rotation`; `previous`: the last report, NaN for none)."""
    out = params.copy()
    for b in range(ball_params.shape[0]):
        triple = ball_params[b]
        p = params[triple]
        if not (np.isfinite(p[0]) and np.isfinite(p[1]) and np.isfinite(p[2])):
            continue
        rotation = rotation_from_vector(_vector_of(p, ball_signs[b]))
        angles = euler_from_rotation(rotation, previous[triple], lower[triple], upper[triple], ball_signs[b])
        for k in range(3):
            out[triple[k]] = angles[k]
    return out


@njit(cache=True)
def _cos_elevation(p0: float, p1: float, p2: float, signs: np.ndarray, spherical: bool) -> float:
    """cos of the humerus elevation (the angle between the upper arm and its parent's −Y): R[1, 1].

    Z-X-Y angles: cos f · cos a. Exponential coordinates: R = I + (sin θ/θ) K + ((1 − cos θ)/θ²) K², whose
    [1, 1] entry is 1 − ((1 − cos θ)/θ²)(φx² + φz²), with φ = A p (`_vector_of`)."""
    if not spherical:
        return math.cos(p0) * math.cos(p1)
    x, y, z = signs[1] * p1, signs[2] * p2, signs[0] * p0
    angle2 = x * x + y * y + z * z
    if angle2 < 1e-12:
        factor = 0.5 - angle2 / 24.0
    else:
        angle = math.sqrt(angle2)
        factor = (1.0 - math.cos(angle)) / angle2
    return min(1.0, max(-1.0, 1.0 - factor * (x * x + z * z)))


@njit(cache=True)
def elevation_and_gradient(p: np.ndarray, signs: np.ndarray, spherical: bool) -> tuple[float, np.ndarray]:
    """The humerus elevation relative to the shoulder girdle (the clavicle's frame: glenohumeral) of a
    shoulder's three parameters (either chart) and its gradient in them; the reported
    `shoulder_elevation` (model.derived) turns it by the clavicle into the thorax's frame.

    cos(elevation) = R[1, 1] (= cos f · cos a for the Z-X-Y angles). The gradient by
    central differences of R[1, 1]; it is set to zero within 3° of the arm hanging straight down,
    where the elevation (a cone's apex) has no direction to grow in.
    """
    c = _cos_elevation(p[0], p[1], p[2], signs, spherical)
    elevation = math.acos(c)
    gradient = np.zeros(3)
    sine = math.sqrt(max(0.0, 1.0 - c * c))
    if sine < math.sin(math.radians(3.0)):
        return elevation, gradient
    h = 1e-6
    gradient[0] = _cos_elevation(p[0] + h, p[1], p[2], signs, spherical) - _cos_elevation(
        p[0] - h, p[1], p[2], signs, spherical
    )
    gradient[1] = _cos_elevation(p[0], p[1] + h, p[2], signs, spherical) - _cos_elevation(
        p[0], p[1] - h, p[2], signs, spherical
    )
    gradient[2] = _cos_elevation(p[0], p[1], p[2] + h, signs, spherical) - _cos_elevation(
        p[0], p[1], p[2] - h, signs, spherical
    )
    for k in range(3):
        gradient[k] = -gradient[k] / (2.0 * h) / sine
    return elevation, gradient


def axial_rotation_error(estimate: np.ndarray, reference: np.ndarray, signs: np.ndarray) -> np.ndarray:
    """(n,) the rotation (rad) about the humerus's own axis that takes the `reference` shoulder to the
    `estimate` (both (n, 3) Z-X-Y triples in the signed axes): the child-frame Y component of
    log(R_refᵀ R_est), signed as the rotation angle. With the arm hanging it is the difference of the
    rotation angles; at ±90° adduction, where the Z-X-Y split of a rotation into flexion and rotation is
    ill-conditioned (both turn the humerus about its own axis), it is the error of their defined sum or
    difference. NaN where either triple is not finite."""
    out = np.full(len(estimate), np.nan)
    signs = np.ascontiguousarray(signs, dtype=float)
    for i in range(len(estimate)):
        if np.isfinite(estimate[i]).all() and np.isfinite(reference[i]).all():
            turn = rotation_from_euler(np.ascontiguousarray(reference[i]), signs).T @ rotation_from_euler(
                np.ascontiguousarray(estimate[i]), signs
            )
            out[i] = signs[2] * vector_from_rotation(np.ascontiguousarray(turn))[1]
    return out
