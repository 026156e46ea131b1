"""Time alignment of a Kinect repetition (30 Hz) and a Vicon repetition (100 Hz) of the same trial.

UI-PRMD cut the two devices' repetitions separately, with no shared clock. `align_repetitions`
resamples both (n, 15, 3) joint-centre series (model frame, metres) to a common rate and searches
the time offset that maximises the pooled Pearson correlation of yaw-invariant signals of all
joints at once: each joint's height (Y) and its horizontal distance from SpineBase, each with its
own mean over the overlap removed (so the devices' different origins and the subject's place do
not matter, and channels weigh by how much they move). Only offsets leaving at least
`min_overlap` of the shorter repetition are tried. The quality is reported as the correlation at
the best offset and the RMS residual of the joint centres over the overlap after a rigid (Kabsch)
registration of the Kinect points onto the Vicon ones. `time_normalise` is the other option:
each repetition resampled to 0-100 % (101 samples).

The Kinect's real rate can also be searched (`time_scales`), and bounded by the files' durations
(`duration_tolerance`): both devices' files are cut from the same performance of one repetition, so
the Kinect file, re-timed, should last about as long as the Vicon one. Unbounded, a weakly moving
repetition (UI-PRMD's shoulder extension, pooled correlation 0.5-0.8) can peak at twice the real
scale, the re-timed Kinect covering the Vicon with half of its frames, on a tracking artefact's jumps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_interp_spline
from scipy.spatial.transform import Rotation

from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

SPINE_BASE = MODEL_JOINT_CENTRES.index("SpineBase")
VERTICAL_AXIS = 1  # model frame Y is up
DEFAULT_COMMON_RATE_HZ = 100.0
DEFAULT_MIN_OVERLAP = 0.6
# The durations bound the time scale only if, at their ratio, the two files overlap as wholes: the
# best offset within this fraction of the shorter repetition (measured at most 13 % where the traces
# agree, m07_s01_e01; UI-PRMD's m09 s01 pairs sit at the 40 % that min_overlap allows at any scale).
MAX_DURATION_OFFSET = 0.25
# The time-scale search's grids: coarse, then refined around the coarse peak.
COARSE_SCALE_STEP, FINE_SCALE_STEP = 0.05, 0.01


def duration_ratio(n_kinect: int, kinect_rate_hz: float, n_vicon: int, vicon_rate_hz: float) -> float:
    """How much longer the Vicon repetition lasts than the Kinect's frames at their nominal rate say."""
    kinect_s = (n_kinect - 1) / kinect_rate_hz
    if kinect_s <= 0:
        raise AlignmentError(f"Kinect repetition of {n_kinect} frames has no duration")
    return ((n_vicon - 1) / vicon_rate_hz) / kinect_s


def scale_window(ratio: float, tolerance: float, limits: tuple[float, float]) -> tuple[float, float]:
    """The time scales within `tolerance` (a fraction) of the duration ratio, inside limits (lowest, highest).

    A window wholly outside the limits shrinks to the nearest limit (a Kinect file longer than the
    Vicon one when the Kinect cannot run faster than its nominal rate: the nominal rate).
    """
    lowest, highest = limits
    if not 0 < lowest <= highest:
        raise AlignmentError(f"time scale limits must satisfy 0 < lowest <= highest, got {limits}")
    if not tolerance >= 0:
        raise AlignmentError(f"duration tolerance must be >= 0, got {tolerance}")
    low = min(max(ratio * (1.0 - tolerance), lowest), highest)
    high = max(min(ratio * (1.0 + tolerance), highest), lowest)
    return low, high


class AlignmentError(ValueError):
    """The two series cannot be aligned (too short, no shared valid samples, wrong shapes)."""


def _check_series(points: np.ndarray, what: str) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    if points.ndim != 3 or points.shape[2] != 3:
        raise AlignmentError(f"{what}: expected an (n_frames, n_joints, 3) array, got shape {points.shape}")
    if points.shape[0] < 4:
        raise AlignmentError(f"{what}: {points.shape[0]} frames, need at least 4")
    return points


def resample(points: np.ndarray, rate_hz: float, new_rate_hz: float) -> np.ndarray:
    """(n, j, 3) evenly sampled at rate_hz -> the same time span at new_rate_hz (cubic; NaN stays NaN).

    A NaN sample is bridged in the fit (linear interpolation over the valid samples of that
    coordinate) and the output near it (within one input sample) is set back to NaN.
    """
    points = np.asarray(points, dtype=float)
    n = points.shape[0]
    t_in = np.arange(n) / rate_hz
    t_out = np.arange(int(np.floor(t_in[-1] * new_rate_hz + 1e-9)) + 1) / new_rate_hz
    flat = points.reshape(n, -1).copy()
    invalid = ~np.isfinite(flat)
    for col in np.flatnonzero(invalid.any(axis=0)):
        good = ~invalid[:, col]
        flat[:, col] = np.interp(t_in, t_in[good], flat[good, col]) if good.any() else 0.0
    out = make_interp_spline(t_in, flat, k=3 if n >= 4 else 1)(t_out)
    if invalid.any():
        near = np.abs(t_out[:, None] - t_in[None, :]) < 1.0 / rate_hz
        out[(near.astype(float) @ invalid.astype(float)) > 0] = np.nan
    return out.reshape(t_out.size, *points.shape[1:])


def time_normalise(points: np.ndarray, n_samples: int = 101) -> np.ndarray:
    """(n, ...) one repetition -> (n_samples, ...) at 0..100 % of its duration (cubic spline)."""
    points = np.asarray(points, dtype=float)
    u = np.linspace(0.0, 1.0, points.shape[0])
    return make_interp_spline(u, points, k=3 if points.shape[0] >= 4 else 1, axis=0)(np.linspace(0.0, 1.0, n_samples))


def alignment_signals(points: np.ndarray) -> np.ndarray:
    """(n, j, 3) model-frame joint centres -> (n, 2j) yaw-invariant channels: heights, radii about SpineBase."""
    relative = points - points[:, SPINE_BASE : SPINE_BASE + 1]
    horizontal = np.delete(relative, VERTICAL_AXIS, axis=2)
    radius = np.linalg.norm(horizontal, axis=2)
    return np.concatenate([points[:, :, VERTICAL_AXIS], np.delete(radius, SPINE_BASE, axis=1)], axis=1)


def _pooled_correlation(a: np.ndarray, b: np.ndarray) -> float:
    valid = np.isfinite(a) & np.isfinite(b)
    counts = valid.sum(axis=0)
    use = counts >= 3
    if not use.any():
        return np.nan
    a = np.where(valid, a, 0.0)[:, use]
    b = np.where(valid, b, 0.0)[:, use]
    valid = valid[:, use]
    a = np.where(valid, a - a.sum(axis=0) / counts[use], 0.0)
    b = np.where(valid, b - b.sum(axis=0) / counts[use], 0.0)
    denominator = np.sqrt(np.sum(a * a) * np.sum(b * b))
    return float(np.sum(a * b) / denominator) if denominator > 0 else np.nan


def rigid_register(moving: np.ndarray, fixed: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Kabsch: rotation R, translation t minimising |R p + t - q| over the finite point pairs.

    moving, fixed: (..., 3) with matching shapes. Returns (R, t, rms residual in metres).
    """
    p = np.asarray(moving, dtype=float).reshape(-1, 3)
    q = np.asarray(fixed, dtype=float).reshape(-1, 3)
    ok = np.isfinite(p).all(axis=1) & np.isfinite(q).all(axis=1)
    if ok.sum() < 3:
        raise AlignmentError(f"rigid registration needs at least 3 valid point pairs, got {int(ok.sum())}")
    p, q = p[ok], q[ok]
    p_mean, q_mean = p.mean(axis=0), q.mean(axis=0)
    rotation, _ = Rotation.align_vectors(q - q_mean, p - p_mean)
    matrix = rotation.as_matrix()
    translation = q_mean - matrix @ p_mean
    residual = p @ matrix.T + translation - q
    return matrix, translation, float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))


@dataclass(frozen=True, eq=False)
class Alignment:
    """Result of `align_repetitions`.

    offset_s: time of the Vicon start on the Kinect clock (kinect_t = vicon_t + offset_s), the Kinect
    clock being its nominal one stretched by kinect_time_scale (kinect_t = scale · frame / nominal rate).
    kinect, vicon: the overlapping parts at `rate_hz`, sample k of one matching sample k of the other.
    kinect_time_scale: how much longer the Kinect recording really lasted than its frame count at the
    nominal rate says (1 unless `align_repetitions` was asked to search it).
    correlation: pooled Pearson correlation at the best offset; rms_m: joint-centre RMS residual
    over the overlap after rigid registration (rotation, translation) of Kinect onto Vicon.
    """

    offset_s: float
    rate_hz: float
    kinect: np.ndarray
    vicon: np.ndarray
    correlation: float
    rms_m: float
    rotation: np.ndarray
    translation: np.ndarray
    kinect_time_scale: float = 1.0

    def kinect_registered(self) -> np.ndarray:
        """The overlapping Kinect joint centres after the rigid registration onto Vicon."""
        return self.kinect @ self.rotation.T + self.translation


def best_lag(a: np.ndarray, b: np.ndarray, min_overlap: float) -> tuple[int, float]:
    """Lag L (samples) maximising the pooled correlation of a[k + L] with b[k]; (L, correlation)."""
    n_a, n_b = a.shape[0], b.shape[0]
    need = max(3, int(np.ceil(min_overlap * min(n_a, n_b))))
    best = (0, -np.inf)
    for lag in range(-(n_b - need), n_a - need + 1):
        start_b = max(0, -lag)
        stop_b = min(n_b, n_a - lag)
        if stop_b - start_b < need:
            continue
        r = _pooled_correlation(a[start_b + lag : stop_b + lag], b[start_b:stop_b])
        if np.isfinite(r) and r > best[1]:
            best = (lag, r)
    if not np.isfinite(best[1]):
        raise AlignmentError("no offset gives a valid correlation (no moving, shared channels)")
    return best


def _on_tolerance_edge(scale: float, window: tuple[float, float], limits: tuple[float, float]) -> bool:
    """Whether a scale sits on an end of the window that the duration tolerance (not a limit) set."""
    step = FINE_SCALE_STEP + 1e-9
    low_edge = window[0] > limits[0] and scale <= window[0] + step
    high_edge = window[1] < limits[1] and scale >= window[1] - step
    return low_edge or high_edge


def align_repetitions(
    kinect: np.ndarray,
    vicon: np.ndarray,
    kinect_rate_hz: float = 30.0,
    vicon_rate_hz: float = 100.0,
    rate_hz: float = DEFAULT_COMMON_RATE_HZ,
    min_overlap: float = DEFAULT_MIN_OVERLAP,
    time_scales: tuple[float, float] | None = None,
    duration_tolerance: float | None = None,
) -> Alignment:
    """Align two joint-centre series of one repetition, both (n, 15, 3) in the model frame.

    `time_scales` (lowest, highest): also search how much longer the Kinect recording really lasted
    than its frame count at `kinect_rate_hz` says (coarse grid, then refined to 0.01). UI-PRMD's
    subject-1 Kinect recordings of the shoulder movements hold 1.4-2.1 times fewer frames than 30 Hz
    over the Vicon's duration (dropped frames; the pooled correlation rises from ~0.98 to ~0.995
    with the scale), subject 2's match within 4 %. `duration_tolerance` (a fraction, with `time_scales`):
    search only the scales within it of the files' duration ratio (`duration_ratio`, `scale_window`),
    and take the ratio itself when the best scale is on an end of that window (no correlation peak);
    unbounded when, at the ratio, the best offset exceeds MAX_DURATION_OFFSET of the shorter repetition.
    """
    kinect = _check_series(kinect, "Kinect joint centres")
    vicon = _check_series(vicon, "Vicon joint centres")
    if kinect.shape[1:] != vicon.shape[1:]:
        raise AlignmentError(f"Kinect joints {kinect.shape[1:]} and Vicon joints {vicon.shape[1:]} differ")
    v = resample(vicon, vicon_rate_hz, rate_hz)
    v_signals = alignment_signals(v)

    def attempt(scale: float) -> tuple[float, int, float, np.ndarray]:
        k = resample(kinect, kinect_rate_hz / scale, rate_hz)
        lag, correlation = best_lag(alignment_signals(k), v_signals, min_overlap)
        return correlation, lag, scale, k

    if time_scales is None:
        best = attempt(1.0)
    else:
        lowest, highest = time_scales
        at_ratio = None
        if duration_tolerance is not None:
            ratio = duration_ratio(kinect.shape[0], kinect_rate_hz, vicon.shape[0], vicon_rate_hz)
            at_ratio = attempt(min(max(ratio, lowest), highest))
            if abs(at_ratio[1]) <= MAX_DURATION_OFFSET * min(at_ratio[3].shape[0], v.shape[0]):
                lowest, highest = scale_window(ratio, duration_tolerance, time_scales)
            else:  # at the durations' scale the files do not overlap as wholes: not the same cut
                at_ratio = None
        coarse = [attempt(s) for s in np.arange(lowest, highest + 1e-9, COARSE_SCALE_STEP)]
        centre = max(coarse, key=lambda a: a[0])[2]
        fine = np.arange(
            max(lowest, centre - COARSE_SCALE_STEP), min(highest, centre + COARSE_SCALE_STEP) + 1e-9, FINE_SCALE_STEP
        )
        best = max([attempt(s) for s in fine] + coarse, key=lambda a: a[0])
        if at_ratio is not None and _on_tolerance_edge(best[2], (lowest, highest), time_scales):
            # No peak inside the window: the correlation still rises where the stretched Kinect
            # overlaps less of itself (its bias on a weakly moving repetition), so the durations decide.
            best = at_ratio
    correlation, lag, scale, k = best
    start_v = max(0, -lag)
    stop_v = min(v.shape[0], k.shape[0] - lag)
    k_part, v_part = k[start_v + lag : stop_v + lag], v[start_v:stop_v]
    rotation, translation, rms = rigid_register(k_part, v_part)
    return Alignment(
        offset_s=lag / rate_hz,
        rate_hz=rate_hz,
        kinect=k_part,
        vicon=v_part,
        correlation=correlation,
        rms_m=rms,
        rotation=rotation,
        translation=translation,
        kinect_time_scale=float(scale),
    )
