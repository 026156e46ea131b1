"""One-frame kinematic optimisation: the angles and lengths that best fit one frame's joint centres.

Bounded nonlinear least squares (scipy's trust-region-reflective `least_squares`) inside the joint
limits, started from the geometric solution. It initialises the filter (the paper's §3.4 MKO on the
first sample) and re-initialises it after a dropout or a divergence; it is also baseline (b) of the
accuracy benchmark.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from kinescore.model.body import BodyModel
from kinescore.model.coordinates import DEFAULT_HEIGHT_M
from kinescore.model.geometric import geometric_parameters

# Lengths may be fitted anywhere in this range around the anthropometric default: wide, because the
# subject's height is usually unknown and Kinect joint centres are not anatomical ones.
LENGTH_SEARCH_RANGE = (0.5, 1.6)


@dataclass(frozen=True)
class FitResult:
    params: np.ndarray  # [coordinates, lengths]
    rms_m: float  # root-mean-square joint-centre residual over the centres used
    n_centres: int
    success: bool
    message: str


def parameter_bounds(
    model: BodyModel, height_m: float | None = None, lengths: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the one-frame fit: the joint limits, and lengths fixed (given) or in a wide range."""
    if lengths is not None:
        lengths = np.asarray(lengths, dtype=float)
        lo_len, hi_len = lengths - 1e-9, lengths + 1e-9
    else:
        default = model.default_lengths(height_m or DEFAULT_HEIGHT_M)
        lo_len, hi_len = default * LENGTH_SEARCH_RANGE[0], default * LENGTH_SEARCH_RANGE[1]
    return np.concatenate([model.lower, lo_len]), np.concatenate([model.upper, hi_len])


def initial_guess(model: BodyModel, centres: np.ndarray, height_m: float | None = None) -> np.ndarray:
    """The geometric solution with NaN (missing centres) replaced by the neutral pose."""
    guess = model.from_reported(geometric_parameters(model, centres))
    neutral = model.neutral(height_m or DEFAULT_HEIGHT_M)
    base = np.asarray(centres)[0]
    if np.isfinite(base).all():
        neutral[:3] = base
    return np.where(np.isfinite(guess), guess, neutral)


def fit_frame(
    model: BodyModel,
    centres: np.ndarray,
    *,
    height_m: float | None = None,
    start: np.ndarray | None = None,
    lengths: np.ndarray | None = None,
    tolerance: float = 1e-10,
) -> FitResult:
    """Fit one frame. `centres` (15, 3) model frame, NaN rows ignored; `lengths` fixes the lengths.

    Raises ValueError when fewer than 5 joint centres are usable (the fit would be meaningless).
    """
    centres = np.asarray(centres, dtype=float)
    if centres.shape != (len(model.frame_ids), 3):
        raise ValueError(f"expected ({len(model.frame_ids)}, 3) joint centres, got {centres.shape}")
    usable = np.isfinite(centres).all(axis=1)
    if usable.sum() < 5:
        raise ValueError(f"only {int(usable.sum())} usable joint centres in the frame; at least 5 are needed")
    rows = np.repeat(usable, 3)
    target = centres[usable].ravel()
    lower, upper = parameter_bounds(model, height_m, lengths)
    x0 = initial_guess(model, centres, height_m) if start is None else np.asarray(start, dtype=float).copy()
    if lengths is not None:
        x0[model.n_coords :] = lengths
    # trf needs a strictly feasible start.
    margin = 1e-7 * np.maximum(upper - lower, 1e-6)
    x0 = np.clip(x0, lower + margin, upper - margin)
    # Only what the usable centres see is fitted; the rest keeps its start (an arm without its elbow and
    # wrist keeps the neutral pose). Fitted too, such parameters never let trf's tolerances be met: it ran to
    # max_nfev, 0.5 s a fit instead of 20 ms, on the frame thread of a live service. With every chain seen,
    # `free` is every parameter and the fit is the same as without it, bit for bit.
    free = np.flatnonzero(model.moved_parameters(usable))

    def full(x_free: np.ndarray) -> np.ndarray:
        x = x0.copy()
        x[free] = x_free
        return x

    def residual(x_free: np.ndarray) -> np.ndarray:
        return model.kinematics(full(x_free)).positions[usable].ravel() - target

    def jacobian(x_free: np.ndarray) -> np.ndarray:
        return model.kinematics(full(x_free)).jacobian[np.ix_(rows, free)]

    sol = least_squares(
        residual,
        x0[free],
        jac=jacobian,
        bounds=(lower[free], upper[free]),
        method="trf",
        x_scale="jac",
        ftol=tolerance,
        xtol=tolerance,
        gtol=tolerance,
        max_nfev=500,
    )
    rms = float(np.sqrt(np.mean(sol.fun**2) * 3.0)) if sol.fun.size else float("nan")
    return FitResult(full(sol.x), rms, int(usable.sum()), bool(sol.success), str(sol.message))
