"""State constraints C X ≤ d of the CEKF (eq. 4) and their enforcement by the restricted gain (eq. 5).

Every constraint is a simple bound on one state component: a coordinate within its joint limits, a
segment length within ± a fraction of its initial estimate. Rows of C are ± unit vectors, so
C Cᵀ = I on any set of active constraints and the restricted gain of Gupta & Hauser (2007)
reduces to clamping the violated components of the unconstrained a-posteriori estimate
(docs/filter.md derives it). With W = P⁻¹ the correction is spread to correlated states instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve

_NO_CORRECTION = np.zeros(0)  # correction of a projection that moved nothing (every component 0)
_NOTHING_MOVED = np.zeros(0, dtype=np.intp)


@dataclass(frozen=True)
class Projection:
    state: np.ndarray  # the constrained estimate X̂
    correction: np.ndarray  # X̃ − X̂ = W⁻¹Cₐᵀ(Cₐ W⁻¹ Cₐᵀ)⁻¹(Cₐ X̃ − dₐ); empty when nothing moved
    active: tuple[str, ...]  # names of the active constraints, e.g. "knee_angle_r:upper"
    moved: np.ndarray  # state indices the projection changed (all of them for W = P⁻¹ in general)


@dataclass(frozen=True, eq=False)
class Bounds:
    """lower ≤ X[index] ≤ upper, one named bound pair per constrained state component."""

    index: np.ndarray  # state indices, increasing
    lower: np.ndarray
    upper: np.ndarray
    names: tuple[str, ...]
    size: int  # length of the state vector

    def __post_init__(self) -> None:
        if not (np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper))):
            raise ValueError("constraint bounds must be finite")
        if np.any(self.lower >= self.upper):
            bad = [n for n, lo, hi in zip(self.names, self.lower, self.upper, strict=True) if lo >= hi]
            raise ValueError(f"empty constraint interval for {bad}")
        # Bounds over the whole state (±inf where unconstrained): one comparison per side, no gather.
        lower_full, upper_full = np.full(self.size, -np.inf), np.full(self.size, np.inf)
        lower_full[self.index], upper_full[self.index] = self.lower, self.upper
        names_full = [""] * self.size
        for i, name in zip(self.index, self.names, strict=True):
            names_full[i] = name
        object.__setattr__(self, "lower_full", lower_full)
        object.__setattr__(self, "upper_full", upper_full)
        object.__setattr__(self, "lower_names", tuple(f"{n}:lower" for n in names_full))
        object.__setattr__(self, "upper_names", tuple(f"{n}:upper" for n in names_full))

    def with_bounds(self, state_index: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Bounds:
        """The same bounds with those of the given state components replaced."""
        lo, hi = self.lower.copy(), self.upper.copy()
        where = np.searchsorted(self.index, state_index)
        lo[where], hi[where] = lower, upper
        return Bounds(self.index, lo, hi, self.names, self.size)

    def satisfied(self, state: np.ndarray, tolerance: float = 0.0) -> bool:
        values = state[self.index]
        return bool(np.all(values >= self.lower - tolerance) and np.all(values <= self.upper + tolerance))

    def _active_names(self, active: np.ndarray, below: np.ndarray) -> tuple[str, ...]:
        lower, upper = self.lower_names, self.upper_names
        return tuple(lower[i] if below[i] else upper[i] for i in active.tolist())

    def project(self, state: np.ndarray, covariance: np.ndarray | None = None) -> Projection:
        """The estimate put exactly on the constraints it violates.

        Without `covariance` the weight is W = I (the paper's eq. 5): the violated components are
        clamped and nothing else moves. With it, W = P⁻¹: X̂ = X̃ − P Cₐᵀ(Cₐ P Cₐᵀ)⁻¹(Cₐ X̃ − dₐ), the
        active set grown until no other bound is violated (a final clamp removes round-off).
        """
        lower, upper = self.lower_full, self.upper_full
        below, above = state < lower, state > upper
        if not (below.any() or above.any()):
            return Projection(state, _NO_CORRECTION, (), _NOTHING_MOVED)
        if covariance is None:
            projected = np.minimum(np.maximum(state, lower), upper)
            moved = np.flatnonzero(below | above)
            return Projection(projected, state - projected, self._active_names(moved, below), moved)
        active_below, active_above = below.copy(), above.copy()
        projected = state
        for _ in range(self.index.size):
            active = active_below | active_above
            cols = np.flatnonzero(active)
            target = np.where(active_below, lower, upper)[cols]
            factor = cho_factor(covariance[np.ix_(cols, cols)], check_finite=False)
            projected = state - covariance[:, cols] @ cho_solve(factor, state[cols] - target, check_finite=False)
            new_below = (projected < lower) & ~active
            new_above = (projected > upper) & ~active
            if not (new_below.any() or new_above.any()):
                break
            active_below |= new_below
            active_above |= new_above
        projected = np.minimum(np.maximum(projected, lower), upper)
        active = np.flatnonzero(active_below | active_above)
        return Projection(projected, state - projected, self._active_names(active, active_below), np.arange(state.size))


def restricted_gain(gain: np.ndarray, innovation: np.ndarray, s_factor: tuple, correction: np.ndarray) -> np.ndarray:
    """Gupta & Hauser's restricted gain K^R = K − Cᵀ(CCᵀ)⁻¹(C X̃ − d) (vᵀS⁻¹v)⁻¹ vᵀS⁻¹.

    `correction` is Cᵀ(CCᵀ)⁻¹(C X̃ − d) = X̃ − X̂ (Projection.correction) with X̃ = X̂⁻ + K v the
    unconstrained a-posteriori estimate, so that K^R v = K v − (X̃ − X̂) and X̂⁻ + K^R v = X̂.
    The filter applies the projection directly; this gives the gain itself, for its covariance.
    """
    s_inv_v = cho_solve(s_factor, innovation, check_finite=False)
    return gain - np.outer(correction, s_inv_v) / float(innovation @ s_inv_v)
