"""The methods `kinescore evaluate` compares with the CEKF: its RTS-smoothed run, geometric angles, One-Euro.

- `run_filter(..., smooth=True)`: `kinescore.filter.run.filter_measurements(..., smooth=True)`, the CEKF's RTS smoother
  (each re-initialisation starts a new smoothed segment), on the same stacked measurements as the CEKF.
- `geometric_series`: per frame, `kinescore.model.geometric.geometric_parameters` of the raw Kinect
  joint centres (no fit, no filter): the model's own angle definitions, so it gives every coordinate of
  interest and the derived ones (shoulder elevation) from them.
- `one_euro`: the One-Euro filter (Casiez, Roussel, Vogel, CHI 2012) of one angle series, with the
  authors' own implementation (PyPI `OneEuroFilter`), on the series in radians with its timestamps;
  NaN samples are skipped (the filter carries on from the last valid one) and stay NaN. beta is in
  1/rad: 0.007 (the paper's standard value) barely raises the cut-off of an angle in radians, hence
  the sweep (`ONE_EURO_SWEEP`).
"""

from __future__ import annotations

import numpy as np
from OneEuroFilter import OneEuroFilter

from kinescore.filter import FilterTuning
from kinescore.filter.run import filter_measurements
from kinescore.model import BodyModel
from kinescore.model.geometric import geometric_parameters

ONE_EURO_STANDARD = {"min_cutoff_hz": 1.0, "beta": 0.007, "d_cutoff_hz": 1.0}
# The sweep: min_cutoff (Hz) x beta (1/rad), d_cutoff at its standard 1 Hz.
ONE_EURO_SWEEP = tuple(
    {"min_cutoff_hz": fc, "beta": beta, "d_cutoff_hz": 1.0}
    for fc in (0.5, 1.0, 2.0, 4.0)
    for beta in (0.0, 0.007, 0.1, 1.0)
)


def run_filter(
    model: BodyModel,
    tuning: FilterTuning,
    times: np.ndarray,
    centres: np.ndarray,
    states: np.ndarray,
    smooth: bool = False,
) -> np.ndarray:
    """(n, n_params) the CEKF's (or with `smooth`, the RTS smoother's) parameters per frame; NaN before it starts."""
    return filter_measurements(model, tuning, times, centres, states, smooth=smooth)


def geometric_series(model: BodyModel, centres: np.ndarray) -> np.ndarray:
    """(n, n_params) geometric parameters of each frame of (n, 15, 3) model-frame joint centres."""
    return np.stack([geometric_parameters(model, frame) for frame in np.asarray(centres, dtype=float)])


def one_euro(
    series: np.ndarray, times: np.ndarray, min_cutoff_hz: float = 1.0, beta: float = 0.007, d_cutoff_hz: float = 1.0
) -> np.ndarray:
    """(n,) One-Euro-filtered series (same unit), causal; NaN samples skipped and kept NaN."""
    series, times = np.asarray(series, dtype=float), np.asarray(times, dtype=float)
    out = np.full(series.shape, np.nan)
    valid = np.flatnonzero(np.isfinite(series))
    if valid.size == 0:
        return out
    rate = 1.0 / float(np.median(np.diff(times))) if times.size > 1 else 30.0
    # The package takes a timestamp of 0 for "none": shift the clock so the first one is > 0.
    clock = times - times[valid[0]] + 1.0 / rate
    flt = OneEuroFilter(rate, mincutoff=min_cutoff_hz, beta=beta, dcutoff=d_cutoff_hz)
    for k in valid:
        out[k] = flt(float(series[k]), float(clock[k]))
    return out
