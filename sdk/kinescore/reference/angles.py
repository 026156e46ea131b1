"""Reference joint angles: a whole-trial kinematic optimisation of the BodyModel over marker-based joint centres.

The paper's reference (§3.5) is the stereophotogrammetric system with a multibody kinematic
optimisation (MKO): the same model as the filter, fitted to the marker-based joint centres with the
segment lengths constant over the trial. Here, on a (n, 15, 3) model-frame series (e.g.
`vicon_joint_centres_model`):

1. start lengths: the median of free one-frame fits (`kinescore.model.ik.fit_frame`) over a
   subsample of frames (evenly spread over the trial, so the whole range of motion is in it);
2. one sparse bounded least-squares problem over the subsampled frames: every frame's coordinates
   plus ONE set of lengths shared by all of them (scipy `least_squares`, trust-region-reflective,
   the analytic block-sparse Jacobian: each frame's residuals depend on its own coordinates and on
   the lengths only), started from per-frame fits at the start lengths;
3. per-frame fits at all frames with those lengths fixed, warm-started from the previous frame.

Angles in radians inside the model's joint limits; lengths in metres, identical at every frame.

The pelvis tilt needs one more point than the two hip centres: the model's SpineBase sits behind
the hips (they lean HIP_FORWARD_ANGLE_RAD forward of the pelvis's lateral axis), while the marker
rule puts SpineBase at the hips' midpoint, which leaves pelvis tilt unobservable (only the
hip-flexion + tilt and lumbar + tilt sums would be, and the fit drifts along that valley: a lumbar
ROM of 120 deg in sit-to-stand). `model_consistent_spine_base` moves the reference SpineBase behind
the hip midpoint along the pelvis's own backward axis (mid-ASIS -> mid-PSIS, made perpendicular to
the hip axis) by half the hip distance x tan(HIP_FORWARD_ANGLE_RAD): 42 mm for 0.18 m between hips,
against the 37 mm measured between UI-PRMD's Kinect SpineBase and its hips (docs/reference.md).
`vicon_reference_angles` does both steps from a UI-PRMD Vicon file.

That lever is short (42 mm), so with every centre weighted alike the fit still traded pelvis tilt
for the centres it reaches badly (the trunk and ankles, whose marker-based distances vary over a
trial while the model's lengths cannot): on the 200 shared repetitions its hip flexion was 5°
(median) and up to 21° off the centres' own three-point hip flexion, 48 repetitions by more than
10° (m01 s02, m04, m05; standing at the end of m01_s02_e01: pelvis tilt -46° against -20° from
the markers, hip flexion 58° against 33° three-point and 34° in UI-PRMD's own Vicon angles, lumbar
extension 34° against 4°). The pelvis is the best-measured segment (four markers on bone, three
centres), so steps 2 and 3 weight the residuals of SpineBase and the hips by PELVIS_WEIGHT = 10
(`centre_weights`); 10 and 30 give the same angles within 0.2°, 3 leaves 2-3° (docs/reference.md).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import csr_matrix, lil_matrix

from kinescore.model import BodyModel
from kinescore.model.coordinates import HIP_FORWARD_ANGLE_RAD
from kinescore.model.derived import DERIVED_ANGLES
from kinescore.model.ik import fit_frame, parameter_bounds
from kinescore.reference.frames import lab_to_model, trial_lab_to_model
from kinescore.reference.joint_centres import joint_centres
from kinescore.reference.markers import read_vicon_markers
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

_SPINE_BASE, _HIP_R, _HIP_L = (MODEL_JOINT_CENTRES.index(n) for n in ("SpineBase", "HipRight", "HipLeft"))

DEFAULT_SUBSAMPLE = 24  # frames in the whole-trial length problem
PELVIS_WEIGHT = 10.0  # residual weight of SpineBase and the hips (module doc)
MIN_CENTRES = 5  # as fit_frame


class ReferenceAnglesError(ValueError):
    """The joint-centre series cannot give reference angles (shape, too few usable frames)."""


@dataclass(frozen=True, eq=False)
class ReferenceAngles:
    """Per-frame model parameters of a trial with constant segment lengths.

    params (n, n_params) = [coordinates, lengths] per frame, NaN rows where the frame had fewer than
    5 joint centres; rms_m (n,) joint-centre residual per frame; lengths (n_lengths,).
    """

    times: np.ndarray
    params: np.ndarray
    rms_m: np.ndarray
    lengths: np.ndarray
    coordinate_names: tuple[str, ...]
    length_names: tuple[str, ...]
    subsample_rms_m: float  # residual of the whole-trial length problem

    def angle(self, name: str) -> np.ndarray:
        """(n,) one coordinate or derived angle (kinescore.model.derived), radians (metres for pelvis_t*)."""
        if name in self.coordinate_names:
            return self.params[:, self.coordinate_names.index(name)]
        if name in DERIVED_ANGLES:
            return derived_series(self.params, self.coordinate_names, name)
        raise KeyError(f"unknown coordinate {name!r}")

    def angles(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        """(n, k) the named angles."""
        return np.column_stack([self.angle(n) for n in names])


def derived_series(
    params: np.ndarray,
    coordinate_names: tuple[str, ...],
    name: str,
    table: Mapping[str, tuple[tuple[str, ...], Callable[..., float]]] = DERIVED_ANGLES,
) -> np.ndarray:
    """(n,) a derived angle of every row of (n, >= n_coords) parameters (NaN rows stay NaN).

    `table`: name -> (source coordinates, function), the model's derived angles by default (a later step
    passes its own, e.g. kinescore.exercise.derived.ALL_DERIVED).
    """
    sources, function = table[name]
    columns = [coordinate_names.index(s) for s in sources]
    out = np.full(params.shape[0], np.nan)
    for k, row in enumerate(params):
        if np.isfinite(row[columns]).all():
            out[k] = function(*row[columns])
    return out


def _subsample(usable: np.ndarray, count: int) -> np.ndarray:
    frames = np.flatnonzero(usable)
    if frames.size <= count:
        return frames
    return frames[np.unique(np.linspace(0, frames.size - 1, count).round().astype(int))]


def centre_weights(pelvis_weight: float = PELVIS_WEIGHT) -> np.ndarray:
    """(15,) residual weight of each joint centre: `pelvis_weight` for SpineBase and the hips, 1 elsewhere."""
    weights = np.ones(len(MODEL_JOINT_CENTRES))
    weights[[_SPINE_BASE, _HIP_R, _HIP_L]] = pelvis_weight
    return weights


def _trial_length_problem(
    model: BodyModel,
    centres: np.ndarray,
    start: np.ndarray,
    lengths: np.ndarray,
    height_m: float | None,
    weights: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Step 2: coordinates of m frames + shared lengths. centres (m, 15, 3), start (m, n_coords)."""
    m, nc, nl = centres.shape[0], model.n_coords, model.n_lengths
    usable = np.isfinite(centres).all(axis=2)  # (m, 15)
    rows = [np.repeat(u, 3) for u in usable]
    row_weights = [np.repeat(weights[u], 3) for u in usable]
    targets = [c[u].ravel() for c, u in zip(centres, usable, strict=True)]
    lower_c, upper_c = model.lower, model.upper
    lower_p, upper_p = parameter_bounds(model, height_m)
    lower_l, upper_l = lower_p[nc:], upper_p[nc:]
    lower = np.concatenate([np.tile(lower_c, m), lower_l])
    upper = np.concatenate([np.tile(upper_c, m), upper_l])
    margin = 1e-7 * np.maximum(upper - lower, 1e-6)
    x0 = np.clip(np.concatenate([start.ravel(), lengths]), lower + margin, upper - margin)
    offsets = np.cumsum([0] + [r.sum() for r in rows])

    def unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return x[: m * nc].reshape(m, nc), x[m * nc :]

    def residual(x: np.ndarray) -> np.ndarray:
        coords, lens = unpack(x)
        return np.concatenate(
            [
                row_weights[i] * (model.positions(np.concatenate([coords[i], lens]))[usable[i]].ravel() - targets[i])
                for i in range(m)
            ]
        )

    def jacobian(x: np.ndarray) -> csr_matrix:
        coords, lens = unpack(x)
        jac = lil_matrix((int(offsets[-1]), m * nc + nl))
        for i in range(m):
            block = row_weights[i][:, None] * model.kinematics(np.concatenate([coords[i], lens])).jacobian[rows[i]]
            jac[offsets[i] : offsets[i + 1], i * nc : (i + 1) * nc] = block[:, :nc]
            jac[offsets[i] : offsets[i + 1], m * nc :] = block[:, nc:]
        return jac.tocsr()

    solution = least_squares(
        residual, x0, jac=jacobian, bounds=(lower, upper), method="trf", tr_solver="lsmr", x_scale="jac", max_nfev=100
    )
    coords, lens = unpack(solution.x)
    unweighted = residual(solution.x) / np.concatenate(row_weights)
    return coords, lens, float(np.sqrt(np.mean(unweighted**2) * 3.0))


def fit_reference_frame(
    model: BodyModel, centres: np.ndarray, start: np.ndarray, lengths: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, float]:
    """One frame at fixed lengths, weighted joint-centre residuals -> (params, unweighted RMS residual in m).

    As `kinescore.model.ik.fit_frame` with `lengths`, plus the per-centre weights (`centre_weights`).
    """
    usable = np.isfinite(centres).all(axis=1)
    rows = np.repeat(usable, 3)
    row_weights = np.repeat(weights[usable], 3)
    target = centres[usable].ravel()
    lower, upper = parameter_bounds(model, None, lengths)
    margin = 1e-7 * np.maximum(upper - lower, 1e-6)
    x0 = np.clip(np.concatenate([start[: model.n_coords], lengths]), lower + margin, upper - margin)

    def residual(x: np.ndarray) -> np.ndarray:
        return row_weights * (model.kinematics(x).positions[usable].ravel() - target)

    def jacobian(x: np.ndarray) -> np.ndarray:
        return row_weights[:, None] * model.kinematics(x).jacobian[rows]

    tol = 1e-10
    sol = least_squares(
        residual, x0, jac=jacobian, bounds=(lower, upper), method="trf", x_scale="jac",
        ftol=tol, xtol=tol, gtol=tol, max_nfev=500,
    )  # fmt: skip
    return sol.x, float(np.sqrt(np.mean((sol.fun / row_weights) ** 2) * 3.0))


def reference_angles(
    model: BodyModel,
    centres: np.ndarray,
    rate_hz: float,
    *,
    height_m: float | None = None,
    subsample: int = DEFAULT_SUBSAMPLE,
    pelvis_weight: float = PELVIS_WEIGHT,
) -> ReferenceAngles:
    """Reference angles of a trial: (n, 15, 3) model-frame joint centres (NaN rows = missing) -> per frame.

    pelvis_weight: the residual weight of SpineBase and the hips (1 = every centre alike, see the module doc).
    """
    centres = np.asarray(centres, dtype=float)
    if centres.ndim != 3 or centres.shape[1:] != (len(model.frame_ids), 3):
        raise ReferenceAnglesError(f"expected (n_frames, {len(model.frame_ids)}, 3) joint centres, got {centres.shape}")
    if not rate_hz > 0:
        raise ReferenceAnglesError(f"rate must be > 0 Hz, got {rate_hz}")
    usable = np.isfinite(centres).all(axis=2).sum(axis=1) >= MIN_CENTRES
    if usable.sum() < 2:
        raise ReferenceAnglesError(f"only {int(usable.sum())} frames have >= {MIN_CENTRES} joint centres")
    nc = model.n_coords
    picked = _subsample(usable, subsample)

    # 1. start lengths: median of free fits, each frame started from its own geometric solution.
    free = np.stack([fit_frame(model, centres[i], height_m=height_m).params for i in picked])
    lengths = np.median(free[:, nc:], axis=0)
    # 2. the whole-trial problem, from per-frame fits at those lengths.
    start = np.stack(
        [fit_frame(model, centres[i], start=free[k], lengths=lengths).params for k, i in enumerate(picked)]
    )
    weights = centre_weights(pelvis_weight)
    _, lengths, subsample_rms = _trial_length_problem(model, centres[picked], start[:, :nc], lengths, height_m, weights)
    # 3. every frame at the trial's lengths, warm-started.
    n = centres.shape[0]
    params = np.full((n, model.n_params), np.nan)
    rms = np.full(n, np.nan)
    previous: np.ndarray | None = None
    first = int(np.flatnonzero(usable)[0])
    for i in range(n):
        if not usable[i]:
            continue
        seed = previous if previous is not None else start[int(np.argmin(np.abs(picked - first)))]
        params[i], rms[i] = fit_reference_frame(model, centres[i], seed, lengths, weights)
        previous = params[i]
    params[usable, nc:] = lengths  # exactly constant (fit_frame pins them within 1e-9)
    return ReferenceAngles(
        times=np.arange(n) / rate_hz,
        params=params,
        rms_m=rms,
        lengths=lengths,
        coordinate_names=model.coordinate_names,
        length_names=model.length_names,
        subsample_rms_m=subsample_rms,
    )


def model_consistent_spine_base(centres: np.ndarray, asis_mid: np.ndarray, psis_mid: np.ndarray) -> np.ndarray:
    """(n, 15, 3) centres with SpineBase moved behind the hips as the model has it (see the module doc).

    asis_mid, psis_mid: (n, 3) the mid-ASIS and mid-PSIS points in the same frame as `centres`.
    """
    out = np.array(centres, dtype=float)
    right, left = out[:, _HIP_R], out[:, _HIP_L]
    lateral = right - left
    half_width = 0.5 * np.linalg.norm(lateral, axis=1, keepdims=True)
    lateral = lateral / (2.0 * half_width)
    backward = psis_mid - asis_mid
    backward = backward - np.sum(backward * lateral, axis=1, keepdims=True) * lateral
    backward = backward / np.linalg.norm(backward, axis=1, keepdims=True)
    out[:, _SPINE_BASE] = 0.5 * (right + left) + half_width * np.tan(HIP_FORWARD_ANGLE_RAD) * backward
    return out


def vicon_reference_centres(path: str) -> tuple[np.ndarray, float]:
    """A UI-PRMD Vicon positions file -> ((n, 15, 3) model-frame centres for the MKO, rate in Hz)."""
    trial = read_vicon_markers(path)
    rotation = trial_lab_to_model(trial)
    centres = lab_to_model(joint_centres(trial).positions, rotation)
    asis = lab_to_model(0.5 * (trial.marker("LASI") + trial.marker("RASI")), rotation)
    psis = lab_to_model(0.5 * (trial.marker("LPSI") + trial.marker("RPSI")), rotation)
    return model_consistent_spine_base(centres, asis, psis), trial.rate_hz


def vicon_reference_angles(
    path: str, model: BodyModel, subsample: int = DEFAULT_SUBSAMPLE, pelvis_weight: float = PELVIS_WEIGHT
) -> ReferenceAngles:
    """Reference angles of one UI-PRMD Vicon repetition (markers -> centres -> whole-trial MKO)."""
    centres, rate_hz = vicon_reference_centres(path)
    return reference_angles(model, centres, rate_hz, subsample=subsample, pelvis_weight=pelvis_weight)
