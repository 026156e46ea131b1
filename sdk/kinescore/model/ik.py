"""One-frame kinematic optimisation: the angles and lengths that best fit one frame's joint centres.

Bounded nonlinear least squares inside the joint limits, started from the geometric solution: scipy's
trust-region-reflective `least_squares` (`solver="trf"`, to tight tolerances: the filter's first start, the
paper's §3.4 MKO on the first sample; the reference fits; baseline (b) of the accuracy benchmark), or a projected
Levenberg-Marquardt (`solver="lm"`) that reaches the same minimum from the same start at a seventh of the cost:
the filter's restarts after a dropout or a divergence, which run on a live worker's frame thread.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotrs
from scipy.optimize import least_squares

from kinescore.model.body import BodyModel
from kinescore.model.coordinates import DEFAULT_HEIGHT_M
from kinescore.model.geometric import geometric_parameters

# Lengths may be fitted anywhere in this range around the anthropometric default: wide, because the
# subject's height is usually unknown and Kinect joint centres are not anatomical ones.
LENGTH_SEARCH_RANGE = (0.5, 1.6)
# From the geometric start the fits of the shared UI-PRMD (re)start frames take a median 5 iterations (p90 13);
# from the neutral pose 14, and the p90 that ran to 40 ended no better than at 20 (a different local minimum).
LM_MAX_ITERATIONS = 20
# Levenberg-Marquardt's first damping, its fall on a success and rise on a failure; from a first damping of 1e-3 the
# fit from the neutral pose left the minimum trf finds on 25 of 214 shared (re)start frames, from 0.1 on 14.
LM_DAMPING = (0.1, 3.0, 4.0)
LM_MAX_DAMPING = 1e10  # beyond it no step lowers the residual: the fit has stopped
Solver = Literal["trf", "lm"]


@dataclass(frozen=True)
class FitResult:
    params: np.ndarray  # [coordinates, lengths]
    rms_m: float  # root-mean-square joint-centre residual over the centres used
    n_centres: int
    success: bool
    message: str


def parameter_bounds(
    model: BodyModel,
    height_m: float | None = None,
    lengths: np.ndarray | None = None,
    limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the one-frame fit: the joint limits (the model's, or `limits`: every coordinate's lower and
    upper bound, radians), and lengths fixed (given) or in a wide range."""
    if lengths is not None:
        lengths = np.asarray(lengths, dtype=float)
        lo_len, hi_len = lengths - 1e-9, lengths + 1e-9
    else:
        default = model.default_lengths(height_m or DEFAULT_HEIGHT_M)
        lo_len, hi_len = default * LENGTH_SEARCH_RANGE[0], default * LENGTH_SEARCH_RANGE[1]
    lower, upper = (model.lower, model.upper) if limits is None else limits
    if lower.shape != (model.n_coords,) or upper.shape != (model.n_coords,):
        raise ValueError(
            f"limits must be two arrays of {model.n_coords} coordinate bounds, got {lower.shape}, {upper.shape}"
        )
    return np.concatenate([lower, lo_len]), np.concatenate([upper, hi_len])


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
    solver: Solver = "trf",
    limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> FitResult:
    """Fit one frame. `centres` (15, 3) model frame, NaN rows ignored; `lengths` fixes the lengths;
    `limits` (lower, upper: radians, one per coordinate) replace the model's joint limits.

    `tolerance` is trf's ftol/xtol/gtol, and for "lm" the relative fall of the squared residual below
    which it stops. Raises ValueError when fewer than 5 joint centres are usable (the fit would be
    meaningless).
    """
    centres = np.asarray(centres, dtype=float)
    if centres.shape != (len(model.frame_ids), 3):
        raise ValueError(f"expected ({len(model.frame_ids)}, 3) joint centres, got {centres.shape}")
    usable = np.isfinite(centres).all(axis=1)
    if usable.sum() < 5:
        raise ValueError(f"only {int(usable.sum())} usable joint centres in the frame; at least 5 are needed")
    rows = np.repeat(usable, 3)
    target = centres[usable].ravel()
    lower, upper = parameter_bounds(model, height_m, lengths, limits)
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

    seen = np.ix_(rows, free)
    everything = bool(usable.all()) and free.size == x0.size

    def residual(x_free: np.ndarray) -> np.ndarray:
        return model.kinematics(full(x_free)).positions[usable].ravel() - target

    def residual_and_jacobian(x_free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        kinematics = model.kinematics(full(x_free))
        jacobian = kinematics.jacobian.copy() if everything else kinematics.jacobian[seen]
        return kinematics.positions[usable].ravel() - target, jacobian

    if solver == "lm":
        x_free, fitted, message = _projected_lm(
            residual_and_jacobian, x0[free], lower[free], upper[free], tolerance, LM_MAX_ITERATIONS
        )
        rms = float(np.sqrt(fitted @ fitted / usable.sum()))
        return FitResult(full(x_free), rms, int(usable.sum()), True, message)
    if solver != "trf":
        raise ValueError(f"unknown one-frame fit solver {solver!r}; known: trf, lm")
    sol = least_squares(
        residual,  # trf evaluates the residual more often than the Jacobian: not both every time
        x0[free],
        jac=lambda x: residual_and_jacobian(x)[1],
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


def _projected_lm(
    evaluate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    tolerance: float,
    max_iterations: int,
) -> tuple[np.ndarray, np.ndarray, str]:
    """Levenberg-Marquardt inside box bounds: each step solves (JᵀJ + λ diag JᵀJ) δ = −Jᵀr (Marquardt's
    scaling, as trf's x_scale="jac") over the parameters not held on a bound by the gradient, and is
    clipped into the box; a step that does not lower the squared residual raises λ and is tried again.

    Why not trf: at this size (≤ 45 residuals, 39 parameters) scipy's trf spends ~0.65 ms of Python and an
    SVD per iteration around a 7 µs Pinocchio evaluation; a restart on a live worker's frame thread must
    cost ≤ 3 ms (issue 11). Returns the parameters, their residual and how it stopped.
    """
    first, fall, rise = LM_DAMPING
    residual, jacobian = evaluate(x)
    cost = float(residual @ residual)
    damping = first
    pinned = upper - lower < 1e-8  # fixed lengths (parameter_bounds)
    for iteration in range(1, max_iterations + 1):
        gradient = jacobian.T @ residual
        held = pinned | ((x <= lower) & (gradient > 0.0)) | ((x >= upper) & (gradient < 0.0))
        moving = ~held
        if not moving.any():
            return x, residual, f"lm: every parameter held on a bound after {iteration - 1} iterations"
        j = jacobian[:, moving]
        normal = j.T @ j
        scale = np.maximum(np.diag(normal), 1e-12 * max(float(normal.diagonal().max()), 1e-12))
        while damping <= LM_MAX_DAMPING:
            # LAPACK's Cholesky directly: scipy.linalg's cho_factor/cho_solve wrappers cost more than the 39×39
            # factorisation itself.
            factor, info = dpotrf(normal + damping * np.diag(scale), lower=1)
            if info == 0:
                step, _ = dpotrs(factor, gradient[moving], lower=1)
                trial = x.copy()
                trial[moving] = np.clip(x[moving] - step, lower[moving], upper[moving])
                trial_residual, trial_jacobian = evaluate(trial)
                trial_cost = float(trial_residual @ trial_residual)
                if trial_cost < cost:
                    break
            damping *= rise
        else:
            return x, residual, f"lm: no step lowers the residual after {iteration - 1} iterations"
        fell = (cost - trial_cost) / max(cost, 1e-300)
        x, residual, jacobian, cost = trial, trial_residual, trial_jacobian, trial_cost
        damping = max(damping / fall, 1e-9)
        if fell < tolerance:
            return x, residual, f"lm: converged after {iteration} iterations"
    return x, residual, f"lm: {max_iterations} iterations"
