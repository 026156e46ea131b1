"""Offline tuning of the filter's noise (paper §3.4): the optimal Q of eq. 8, from a reference.

The names below are imported on first use (kinescore._lazy), so that `kinescore tune --help` does not
load scipy's optimiser and the filter.
"""

from typing import TYPE_CHECKING

from kinescore._lazy import lazy_exports

if TYPE_CHECKING:
    from kinescore.tuning.optimal import SIGMA2_BOUNDS, TuningResult, TuningTrial, run_trial, tune_sigma2

__all__ = ["SIGMA2_BOUNDS", "TuningResult", "TuningTrial", "run_trial", "tune_sigma2"]
__getattr__ = lazy_exports(__name__, dict.fromkeys(__all__, "kinescore.tuning.optimal"))
