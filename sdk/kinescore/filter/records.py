"""What the CEKF hands out: one FilterOutput per frame, and the StepRecords the RTS smoother needs.

Apart from the filter (kinescore.filter.cekf) so that the smoother and the readers of outputs need
not import the filter itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinescore.filter.constraints import Bounds


class FrameOrderError(ValueError):
    """A frame that is not later than the previous one: rejected, the filter state is untouched."""


@dataclass(frozen=True, eq=False)
class FilterOutput:
    """The filter's estimate after one frame; every array is finite."""

    t: float
    params: np.ndarray  # [coordinates (rad, m), lengths (m)] as BodyModel takes them
    velocities: np.ndarray  # coordinate velocities (rad/s, m/s)
    active_constraints: tuple[str, ...]  # e.g. ("knee_angle_r:upper",)
    nis: float | None  # normalised innovation squared vᵀS⁻¹v / m; None when nothing was measured
    n_used: int  # joint centres used in the update
    n_inferred: int  # of those, the ones the sensor inferred (used with R inflated)
    reinitialised: str | None  # why the filter (re)started at this frame, if it did
    predicted_only: bool  # no usable joint centre: the estimate is the prediction


@dataclass(frozen=True, eq=False)
class StepRecord:
    """What the RTS smoother needs of one frame (kept when the filter is built with keep_history)."""

    t: float
    dt: float  # the prediction step that led to this frame (0 at a (re)initialisation)
    x_prior: np.ndarray | None  # F X̂_{k-1}, before any projection; None at a (re)initialisation
    p_prior: np.ndarray | None
    x_post: np.ndarray
    p_post: np.ndarray
    bounds: Bounds  # the constraints in force at this frame
