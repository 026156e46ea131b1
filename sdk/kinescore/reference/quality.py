"""Is a repetition's reference fit to be trusted? Its angles against three-point angles of the same centres.

The whole-trial fit (`reference.angles`) can end in a wrong minimum: a knee stuck near its limit
while the markers bend it to 110°, a pelvis tilted the wrong way. Both show up when the same
three-point definitions (`reference.three_point`) are applied to the fit's own joint centres
(`model.positions` of each frame's parameters) and to the measured ones: a converged fit agrees
within a few degrees (the centres it does not reach exactly), a failed one by tens of degrees.
Comparing positions rather than coordinates keeps one definition on both sides (e.g. the model's
shoulder elevation is measured from the clavicle frame, the three-point one from the trunk axis).

`reference_quality` gives, per repetition, the RMSD (deg) of each checked angle, the joint-centre
residual of the fit (median and maximum over frames, mm), and `failed` by the rule of
docs/reference.md (§ Trusting the reference): any checked angle off by more than
MAX_ANGLE_RMSD_DEG, or a frame whose residual exceeds MAX_RESIDUAL_M.
Optionally the RMSD against UI-PRMD's own Vicon angles (`reference.vicon_angles`), for the record.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kinescore.model import BodyModel
from kinescore.reference.angles import ReferenceAngles
from kinescore.reference.three_point import three_point_angles

CHECKED_ANGLES: tuple[str, ...] = (
    "knee_angle_r",
    "knee_angle_l",
    "hip_flexion_r",
    "hip_flexion_l",
    "trunk_thigh_r",
    "trunk_thigh_l",
    "elbow_flex_r",
    "elbow_flex_l",
    "shoulder_elevation_r",
    "shoulder_elevation_l",
)
# Thresholds of the failure rule; how they were chosen from the 200 shared repetitions: docs/reference.md.
MAX_ANGLE_RMSD_DEG = 10.0
MAX_RESIDUAL_M = 0.050


@dataclass
class ReferenceQuality:
    """One repetition's check. rmsd_deg: checked angle -> RMSD (deg) of the fit against the centres."""

    name: str
    rmsd_deg: dict[str, float]
    residual_median_mm: float
    residual_max_mm: float
    failed: bool
    reasons: list[str] = field(default_factory=list)
    vicon_rmsd_deg: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready (degrees and millimetres rounded to 0.1)."""
        return {
            "failed": self.failed,
            "reasons": list(self.reasons),
            "residual_median_mm": round(self.residual_median_mm, 1),
            "residual_max_mm": round(self.residual_max_mm, 1),
            "rmsd_deg": {k: _round(v) for k, v in self.rmsd_deg.items()},
            **(
                {"vicon_angles_rmsd_deg": {k: _round(v) for k, v in self.vicon_rmsd_deg.items()}}
                if self.vicon_rmsd_deg
                else {}
            ),
        }


def _round(value: float) -> float | None:
    return round(float(value), 1) if np.isfinite(value) else None


def _rmsd_deg(a: np.ndarray, b: np.ndarray) -> float:
    error = np.degrees(a - b)
    error = error[np.isfinite(error)]
    return float(np.sqrt(np.mean(error**2))) if error.size else float("nan")


def fitted_centres(model: BodyModel, reference: ReferenceAngles) -> np.ndarray:
    """(n, 15, 3) the joint centres of the fitted model at each frame (NaN rows where the fit has none)."""
    out = np.full((reference.params.shape[0], len(model.frame_ids), 3), np.nan)
    for i, params in enumerate(reference.params):
        if np.isfinite(params).all():
            out[i] = model.positions(params)
    return out


def reference_quality(
    model: BodyModel,
    reference: ReferenceAngles,
    centres: np.ndarray,
    name: str = "",
    vicon_angles: dict[str, np.ndarray] | None = None,
) -> ReferenceQuality:
    """Check one repetition's reference (see the module doc). centres: the (n, 15, 3) series it was fitted to."""
    measured = three_point_angles(centres)
    fitted = three_point_angles(fitted_centres(model, reference))
    rmsd = {j: _rmsd_deg(fitted[j], measured[j]) for j in CHECKED_ANGLES}
    residual = reference.rms_m[np.isfinite(reference.rms_m)]
    median_mm = float(np.median(residual)) * 1e3 if residual.size else float("nan")
    max_mm = float(np.max(residual)) * 1e3 if residual.size else float("nan")
    reasons = [
        f"{j} {v:.1f} deg from the centres' three-point angle" for j, v in rmsd.items() if v > MAX_ANGLE_RMSD_DEG
    ]
    if not max_mm <= MAX_RESIDUAL_M * 1e3:
        reasons.append(f"joint-centre residual up to {max_mm:.0f} mm")
    vicon_rmsd = {}
    for j, series in (vicon_angles or {}).items():
        if j in reference.coordinate_names and series.shape[0] == reference.params.shape[0]:
            vicon_rmsd[j] = _rmsd_deg(reference.angle(j), series)
    return ReferenceQuality(name, rmsd, median_mm, max_mm, bool(reasons), reasons, vicon_rmsd)
