"""RMSD and Pearson CC of estimated against reference angles, per joint, mean ± SD over repetitions."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import pearsonr


def rmsd_and_cc(estimate: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
    """(RMSD in the input's unit, Pearson CC) over the samples where both are finite; NaN if < 3 samples.

    CC is NaN when either series is constant (a correlation is undefined there).
    """
    estimate, reference = np.asarray(estimate, dtype=float), np.asarray(reference, dtype=float)
    valid = np.isfinite(estimate) & np.isfinite(reference)
    if valid.sum() < 3:
        return float("nan"), float("nan")
    e, r = estimate[valid], reference[valid]
    rmsd = float(np.sqrt(np.mean((e - r) ** 2)))
    if np.ptp(e) == 0.0 or np.ptp(r) == 0.0:
        return rmsd, float("nan")
    return rmsd, float(pearsonr(e, r).statistic)


@dataclass
class MethodResult:
    """One method's per-repetition metrics: rmsd_deg[joint] and cc[joint], one value per repetition."""

    method: str
    repetitions: list[str]
    rmsd_deg: dict[str, list[float]]
    cc: dict[str, list[float]]


def _mean_sd(values: Sequence[float]) -> tuple[float | None, float | None]:
    finite = [v for v in values if np.isfinite(v)]
    if not finite:
        return None, None
    return float(np.mean(finite)), float(np.std(finite, ddof=1)) if len(finite) > 1 else 0.0


def summarise(result: MethodResult) -> dict[str, object]:
    """JSON-ready: {"repetitions", "joints": {joint: {"rmsd_deg", "rmsd_sd_deg", "cc", "cc_sd", "n"}}, means}."""
    joints: dict[str, dict[str, float | int | None]] = {}
    for joint in result.rmsd_deg:
        rmsd, rmsd_sd = _mean_sd(result.rmsd_deg[joint])
        cc, cc_sd = _mean_sd(result.cc[joint])
        joints[joint] = {
            "rmsd_deg": _round(rmsd),
            "rmsd_sd_deg": _round(rmsd_sd),
            "cc": _round(cc, 3),
            "cc_sd": _round(cc_sd, 3),
            "n": int(sum(np.isfinite(v) for v in result.rmsd_deg[joint])),
        }
    means_rmsd = [j["rmsd_deg"] for j in joints.values() if j["rmsd_deg"] is not None]
    means_cc = [j["cc"] for j in joints.values() if j["cc"] is not None]
    return {
        "repetitions": list(result.repetitions),
        "joints": joints,
        "mean_rmsd_deg": _round(float(np.mean(means_rmsd))) if means_rmsd else None,
        "mean_cc": _round(float(np.mean(means_cc)), 3) if means_cc else None,
    }


def _round(value: float | None, digits: int = 2) -> float | None:
    return None if value is None else round(value, digits)


def method_result(
    method: str, names: Sequence[str], per_rep: Sequence[Mapping[str, tuple[float, float]]]
) -> MethodResult:
    """Collect per-repetition {joint: (rmsd_deg, cc)} into a MethodResult."""
    joints = list(dict.fromkeys(j for rep in per_rep for j in rep))
    return MethodResult(
        method,
        list(names),
        {j: [rep.get(j, (np.nan, np.nan))[0] for rep in per_rep] for j in joints},
        {j: [rep.get(j, (np.nan, np.nan))[1] for rep in per_rep] for j in joints},
    )
