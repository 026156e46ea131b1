"""The optimal tuning of Q (paper §3.4.2, eq. 8), for any reference: scripted truth or marker-based angles.

Find the 11 group σ² (legs 4, arms 4, base 2, trunk 1; left and right shared) that minimise the squared
difference between the CEKF's angles and the reference angles over all trials, inside the paper's box
[1e-3, 1e2], with scipy's trust-region-reflective least squares. The search runs on log10 σ² (the cost
varies over decades of σ²; the box becomes [-3, 2]); the finite-difference Jacobian's columns are
filter runs that are independent of each other, so they run in parallel worker processes.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from kinescore.exercise.derived import ALL_DERIVED
from kinescore.filter import SIGMA2_GROUPS, FilterTuning
from kinescore.filter.run import filter_measurements
from kinescore.model import BodyModel
from kinescore.reference.angles import derived_series

SIGMA2_BOUNDS = (1e-3, 1e2)  # the paper's eq. 8
GROUPS: tuple[str, ...] = tuple(SIGMA2_GROUPS)
FD_STEP = 0.2  # decades
COARSE_SHIFTS = (-2.0, -1.0, 0.0, 1.0, 2.0, 3.0, 4.0)  # decades, clipped to the box


@dataclass
class TuningTrial:
    """One recording and its reference, already in the filter's terms.

    times (n,), centres (n, 15, 3) model frame with NaN rows, states (n, 15) TrackingState;
    reference (n, k) radians for `joints` (NaN where the reference has no value).
    """

    name: str
    times: np.ndarray
    centres: np.ndarray
    states: np.ndarray
    reference: np.ndarray
    joints: tuple[str, ...]
    height_m: float | None = None


@dataclass
class TuningResult:
    sigma2: dict[str, float]
    cost_before: float  # mean squared angle error (deg²) with the starting σ²
    cost_after: float
    rmsd_before_deg: float
    rmsd_after_deg: float
    evaluations: int
    seconds: float
    trials: list[str] = field(default_factory=list)


def angle_columns(coordinate_names: Sequence[str], joints: Sequence[str]) -> Callable[[np.ndarray], np.ndarray]:
    """A function (n, n_coords) coordinates -> (n, k) values of `joints`, derived angles included."""
    index = {name: i for i, name in enumerate(coordinate_names)}

    def pick(coords: np.ndarray) -> np.ndarray:
        columns = []
        for joint in joints:
            if joint in ALL_DERIVED:
                columns.append(derived_series(coords, tuple(coordinate_names), joint, ALL_DERIVED))
            else:
                columns.append(coords[:, index[joint]])
        return np.column_stack(columns)

    return pick


def run_trial(model: BodyModel, tuning: FilterTuning, trial: TuningTrial, constrained: bool = True) -> np.ndarray:
    """The filter's angles (n, k) for the trial's joints; NaN before the filter initialises."""
    params = filter_measurements(
        model, tuning, trial.times, trial.centres, trial.states, height_m=trial.height_m, constrained=constrained
    )
    return angle_columns(model.coordinate_names, trial.joints)(params[:, : model.n_coords])


def trial_residuals(model: BodyModel, tuning: FilterTuning, trials: Sequence[TuningTrial]) -> np.ndarray:
    """Angle differences (deg) at every reference sample; a frame the filter did not estimate counts 90°."""
    parts = []
    for trial in trials:
        estimate = run_trial(model, tuning, trial)
        valid = np.isfinite(trial.reference)
        diff = np.degrees(np.where(np.isfinite(estimate), estimate - trial.reference, math.pi / 2))
        parts.append(diff[valid])
    return np.concatenate(parts)


def _tuning_with(base: FilterTuning, log_sigma2: np.ndarray, groups: Sequence[str] = GROUPS) -> FilterTuning:
    sigma2 = {g: float(10.0**v) for g, v in zip(groups, log_sigma2, strict=True)}
    return base.model_copy(update={"sigma2": {**base.sigma2, **sigma2}})


# --- worker processes: each builds its model and keeps the trials once --------------------------------
_WORKER: dict = {}


def _worker_init(variant: str, base: FilterTuning, trials: Sequence[TuningTrial], groups: Sequence[str]) -> None:
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    _WORKER.update(model=BodyModel(variant), base=base, trials=trials, groups=tuple(groups))


def _worker_residuals(log_sigma2: np.ndarray) -> np.ndarray:
    tuning = _tuning_with(_WORKER["base"], log_sigma2, _WORKER["groups"])
    return trial_residuals(_WORKER["model"], tuning, _WORKER["trials"])


def tune_sigma2(
    trials: Sequence[TuningTrial],
    *,
    variant: str,
    base: FilterTuning | None = None,
    start: dict[str, float] | None = None,
    workers: int | None = None,
    max_evaluations: int = 25,
    bounds: tuple[float, float] = SIGMA2_BOUNDS,
    fixed: dict[str, float] | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> TuningResult:
    """Solve eq. 8 on `trials`; `start` σ² by group (default: the base tuning's); `bounds` the σ² box.

    `fixed`: groups held at the σ² given and left out of the search — e.g. a limb's axial rotation,
    which joint centres cannot see while the limb is straight and which no joint of the cost measures,
    so eq. 8 has no information about it (docs/filter.md, "Why eq. 8 ends at the box's top").
    """
    fixed = dict(fixed or {})
    unknown = sorted(set(fixed) - set(GROUPS))
    if unknown:
        raise ValueError(f"fixed σ² groups {unknown} are not groups of Q; the groups are {', '.join(GROUPS)}")
    bad = {g: v for g, v in fixed.items() if not (math.isfinite(v) and v > 0.0)}
    if bad:
        raise ValueError(f"fixed σ² must be positive and finite, got {bad}")
    free = tuple(g for g in GROUPS if g not in fixed)
    if not free:
        raise ValueError("every σ² group is fixed: nothing left for eq. 8 to tune")
    base = base or FilterTuning()
    base = base.model_copy(update={"sigma2": {**base.sigma2, **fixed}})
    start_sigma2 = {**base.sigma2, **(start or {})}
    if not 0.0 < bounds[0] < bounds[1]:
        raise ValueError(f"σ² bounds must satisfy 0 < lower < upper, got {bounds}")
    x0 = np.log10(np.clip([start_sigma2[g] for g in free], *bounds))
    lower, upper = np.log10(bounds[0]), np.log10(bounds[1])
    x0 = np.clip(x0, lower + 1e-6, upper - 1e-6)
    workers = workers or min(len(free) + 1, os.cpu_count() or 1)
    began = time.perf_counter()
    evaluations = 0

    with ProcessPoolExecutor(workers, initializer=_worker_init, initargs=(variant, base, list(trials), free)) as pool:

        def residuals(x: np.ndarray) -> np.ndarray:
            nonlocal evaluations
            evaluations += 1
            r = pool.submit(_worker_residuals, x).result()
            if progress:
                progress(evaluations, float(np.mean(r**2)))
            return r

        def jacobian(x: np.ndarray) -> np.ndarray:
            # Forward differences of FD_STEP decade, each column a filter run in a worker.
            nonlocal evaluations
            step = np.where(x + FD_STEP <= upper, FD_STEP, -FD_STEP)
            points = [x + step[i] * np.eye(len(x))[i] for i in range(len(x))]
            centre = pool.submit(_worker_residuals, x)
            columns = list(pool.map(_worker_residuals, points))
            r0 = centre.result()
            evaluations += len(points) + 1
            return np.column_stack([(c - r0) / step[i] for i, c in enumerate(columns)])

        r_start = residuals(x0)
        # Coarse start: every σ² scaled by the same number of decades.
        shifts = [d for d in COARSE_SHIFTS if d != 0.0]
        grid = [np.clip(x0 + d, lower + 1e-6, upper - 1e-6) for d in shifts]
        costs = [float(np.mean(r**2)) for r in pool.map(_worker_residuals, grid)]
        evaluations += len(grid)
        if min(costs) < float(np.mean(r_start**2)):
            x0 = grid[int(np.argmin(costs))]
        solution = least_squares(
            residuals, x0, jac=jacobian, bounds=(lower, upper), method="trf", x_scale=1.0, max_nfev=max_evaluations
        )
    cost_before = float(np.mean(r_start**2))
    cost_after = float(np.mean(solution.fun**2))
    if cost_after > cost_before:  # never hand back something worse than the start
        solution.x, cost_after = x0, cost_before
    return TuningResult(
        sigma2={**{g: float(10.0**v) for g, v in zip(free, solution.x, strict=True)}, **fixed},
        cost_before=cost_before,
        cost_after=cost_after,
        rmsd_before_deg=math.sqrt(cost_before),
        rmsd_after_deg=math.sqrt(cost_after),
        evaluations=evaluations,
        seconds=time.perf_counter() - began,
        trials=[t.name for t in trials],
    )
