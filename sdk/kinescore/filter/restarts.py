"""How the CEKF starts and when it starts again: the one-frame fit, the anatomical Euler branch, the
divergence rules, and the repair of a covariance that round-off made indefinite.

The filter starts (paper §3.4) from a one-frame kinematic fit; joint centres do not pick an Euler
branch, so the start and every later estimate at a limit are moved onto the anatomical twin of each
ball joint. It starts again after a dropout, or when its innovations say it has lost the person
(`Divergence`: docs/filter.md, "Measurements as they come: dropouts, divergence, order").
"""

from __future__ import annotations

from functools import lru_cache, partial

import numpy as np
from scipy.linalg import eigh
from scipy.linalg.lapack import dpotrf
from scipy.special import gammaincinv

from kinescore.filter import kernels
from kinescore.filter.constraints import Bounds
from kinescore.filter.tuning import FilterTuning
from kinescore.model import BodyModel
from kinescore.model.coordinates import DEFAULT_HEIGHT_M
from kinescore.model.ik import FitResult, fit_frame, initial_guess

# Ball joints as intrinsic Z-X-Y Euler triples (model.coordinates): (a, b, c) and its twin
# (a + π, π − b, c + π) put every joint centre at exactly the same place.
BALL_JOINTS: tuple[tuple[str, str, str], ...] = (
    ("pelvis_tilt", "pelvis_list", "pelvis_rotation"),
    ("hip_flexion_r", "hip_adduction_r", "hip_rotation_r"),
    ("hip_flexion_l", "hip_adduction_l", "hip_rotation_l"),
    ("arm_flex_r", "arm_add_r", "arm_rot_r"),
    ("arm_flex_l", "arm_add_l", "arm_rot_l"),
    ("lumbar_extension", "lumbar_bending", "lumbar_rotation"),
)
MIN_CENTRES_TO_INITIALISE = 5  # fewer and the one-frame fit is meaningless (model.ik.fit_frame)
MIN_EIGENVALUE = 1e-12
LM_TOLERANCE = 1e-8  # a restart's fit stops when a step lowers the squared residual by less than this fraction


def nearest_positive_definite(covariance: np.ndarray) -> np.ndarray:
    """`covariance` itself if its Cholesky factor exists, else its eigenvalues clipped to MIN_EIGENVALUE."""
    _, info = dpotrf(covariance, lower=1)
    if info == 0:
        return covariance
    values, vectors = eigh(covariance)
    repaired = (vectors * np.maximum(values, MIN_EIGENVALUE)) @ vectors.T
    return 0.5 * (repaired + repaired.T)


def ball_joint_indices(model: BodyModel, filter_model: BodyModel) -> np.ndarray:
    """(joints, 3) coordinate indices of the Euler-triple ball joints of `model` that the filter's own
    model (`filter_model`) carries as Euler angles (not its exponential-coordinate shoulders)."""
    names = set(model.coordinate_names)
    euler = [t for t in BALL_JOINTS if not (filter_model.shoulder == "exp" and t[0].startswith("arm_flex"))]
    return np.array(
        [[model.index(n) for n in triple] for triple in euler if set(triple) <= names], dtype=np.intp
    ).reshape(-1, 3)


def anatomical_fit(
    model: BodyModel,
    centres: np.ndarray,
    height_m: float | None,
    lengths: np.ndarray | None,
    limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> FitResult:
    """The filter's first start: the one-frame fit (model.ik.fit_frame, scipy's trf, which the profiles were tuned
    with), started from the geometric solution and from the neutral pose, inside `limits` (the filter's joint
    limits: the model's with a profile's joint_limits_deg; model.ik.parameter_bounds). A restart fits once, by
    Levenberg-Marquardt (`restart_fit`).

    Joint centres do not pick an Euler branch (a straight arm hanging down fits as (0°, -8°, 0°)
    and as (185°, -190°, 50°)); the geometric start sometimes lands on the far one and the filter
    then stays there. The fit from the neutral pose is kept unless it fits clearly worse, or unless it
    traps an elbow the geometric fit does not (`trapped_elbows`).
    """
    fit = partial(fit_frame, model, centres, height_m=height_m, lengths=lengths, limits=limits)
    geometric = fit()
    start = model.neutral(height_m or DEFAULT_HEIGHT_M)
    if np.isfinite(centres[0]).all():
        start[:3] = centres[0]  # the SpineBase is the pelvis position
    neutral = fit(start=start)
    if neutral.rms_m > 1.1 * geometric.rms_m + 0.002:
        return geometric
    return geometric if trapped_elbows(model, neutral.params) > trapped_elbows(model, geometric.params) else neutral


def restart_fit(
    model: BodyModel,
    centres: np.ndarray,
    height_m: float | None,
    lengths: np.ndarray | None,
    limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> FitResult:
    """A restart's fit (cekf, after a divergence with restart_from "fit" or a dropout): one Levenberg-Marquardt fit
    from the frame's raw geometric angles inside `limits`, ~2 ms on a worker's frame thread (issue 11 item 3: <= 3
    ms). It starts at the raw angles and only lowers the residual, so it never fits the frame worse than they do.
    The start's pair (`anatomical_fit`'s two fits, by LM ~3 ms) lost nothing on the shared restarts but cost more than 3 ms on
    most of them (docs/filter.md, "Restarts in 3 ms")."""
    return fit_frame(
        model, centres, height_m=height_m, lengths=lengths, solver="lm", tolerance=LM_TOLERANCE, limits=limits
    )


def trapped_elbows(model: BodyModel, params: np.ndarray) -> int:
    """How many arms of `params` have the elbow and the humerus's axial rotation both on a limit.

    A nearly straight elbow fits bent either way with the humerus turned half a turn, so a fit can land
    hyperextended on the elbow's -10° limit with arm_rot on its -100° limit, each held there by the other:
    the filter then stays on both for the whole recording (UI-PRMD m10_s02_e10's left arm: the raw elbow
    20°, the filter's -10°; docs/filter.md, "The trapped elbow at the start").
    """
    names = model.coordinate_names
    at_limit = np.radians(0.5)
    count = 0
    for side in ("r", "l"):
        pair = [model.index(f"{joint}_{side}") for joint in ("elbow_flex", "arm_rot") if f"{joint}_{side}" in names]
        if len(pair) == 2 and all(min(params[i] - model.lower[i], model.upper[i] - params[i]) < at_limit for i in pair):
            count += 1
    return count


def geometric_start(
    model: BodyModel, centres: np.ndarray, height_m: float | None, lengths: np.ndarray | None
) -> np.ndarray:
    """The frame's raw geometric parameters (model.ik.initial_guess: the neutral pose where a centre is
    missing), `lengths` instead of the frame's own where given: a restart without a fit (tuning.restart_from).

    The two fits of `anatomical_fit` cost 17-25 ms and may land on the far limits that one wrong centre
    pulls them to; the raw angles are what the data says (docs/filter.md, "Real Kinect legs, round 2").
    """
    params = initial_guess(model, centres, height_m)
    if lengths is not None:
        params[model.n_coords :] = lengths
    return params


def prefer_anatomical_branches(
    x: np.ndarray, p: np.ndarray, ball_joints: np.ndarray, bounds: Bounds, n_coords: int
) -> bool:
    """In place: move every ball joint whose Euler twin is nearer to zero (and inside the limits) onto it.

    Joint centres cannot tell the two apart; the twin nearer the neutral pose is the anatomical
    reading (an arm hanging down is (0, -8°, 0), not (185°, -190°, 50°)). The state `x` and its
    covariance `p` are transformed exactly: θ_a, θ_c shift by π (mod 2π), θ_b -> π − θ_b, so the
    velocity and acceleration of θ_b, and the (θ_b, θ̇_b, θ̈_b) rows and columns of P, change
    sign. Returns whether anything moved.
    """
    if not ball_joints.size:
        return False
    return kernels.anatomical_branches(x, p, ball_joints, bounds.lower_full, bounds.upper_full, n_coords)


@lru_cache(maxsize=256)
def _nis_threshold(quantile: float, n_measurements: int) -> float:
    # The χ² quantile as scipy.stats.chi2.ppf computes it (2 P⁻¹(k/2, q), equal bit for bit), without importing
    # scipy.stats (~0.5 s; a live service imports before it takes its first frame).
    return float(2.0 * gammaincinv(n_measurements / 2.0, quantile) / n_measurements)


def _threshold(value: float | None, unit: str = "") -> str:
    """A restart rule's threshold as a reason says it: 'off' for a rule the tuning turned off."""
    return "off" if value is None else f"{value:g}{unit}"


class Divergence:
    """The restart rules: a NIS jump (a person swap, a skeleton flip), or for several frames a NIS, one
    joint's innovation or one joint's offset above its threshold, once the last start is
    reinit_holdoff_s old (FilterTuning's nis_*, joint_*, divergence_frames, offset_frames)."""

    def __init__(self, tuning: FilterTuning) -> None:
        self.tuning = tuning
        self.started_t = -np.inf  # time of the last (re)initialisation
        self.diverging = 0
        self.offset_frames = 0

    def started(self, t: float) -> None:
        """The filter (re)started at `t`: the counts begin again."""
        self.started_t = t
        self.diverging = self.offset_frames = 0

    def check(
        self, t: float, nis: float, n_used: int, worst_joint: float, worst_offset: float
    ) -> tuple[str, bool] | None:
        """After an update: None, or why the filter must start again and whether it was a jump (which
        forgets the held lengths: another person)."""
        tuning = self.tuning
        threshold = max(_nis_threshold(tuning.nis_quantile, 3 * n_used), tuning.nis_floor)
        outlier, offset = tuning.joint_outlier, tuning.joint_offset_m
        diverging = nis > threshold or (outlier is not None and worst_joint > outlier)
        self.diverging = self.diverging + 1 if diverging else 0
        self.offset_frames = self.offset_frames + 1 if offset is not None and worst_offset > offset else 0
        jump = nis > tuning.nis_jump
        settled = t - self.started_t >= tuning.reinit_holdoff_s
        stuck = self.offset_frames >= tuning.offset_frames
        restart = jump or stuck or self.diverging >= tuning.divergence_frames
        if not (restart and settled and n_used >= MIN_CENTRES_TO_INITIALISE):
            return None
        frames = max(self.diverging, self.offset_frames)
        reason = (
            f"divergence: NIS {nis:.1f} above {tuning.nis_jump:g} (a jump: person swap or skeleton flip)"
            if jump
            else f"divergence for {frames} frames: NIS {nis:.1f} (threshold {threshold:.2f}), worst joint"
            f" innovation {worst_joint:.1f} (threshold {_threshold(outlier)}),"
            f" {worst_offset:.2f} m off (threshold {_threshold(offset, ' m')})"
        )
        return reason, jump
