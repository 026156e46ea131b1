"""`kinescore evaluate` on UI-PRMD: the CEKF and its baselines against one Vicon reference, on the same frames.

Per repetition, over the Kinect frames inside the Vicon repetition (kinescore.tuning.datasets): RMSD
(deg) and Pearson CC of each joint of interest (evaluation.metrics); mean ± SD over repetitions.
Before anything is run, every repetition's reference is checked (`reference.quality`: the fit against
three-point angles of its own Vicon centres, and its residual); a repetition whose reference failed
is reported under "excluded_repetitions" / "reference_check" and left out of every method. Methods:
- "optimal": the CEKF with the tuning profile's Q and R (the exercise's built-in profile, or --tuning);
- "smoothed": the same CEKF run, RTS-smoothed (kinescore.filter.smoother);
- "classical": the same R, Q by eq. 6-7 from the evaluated repetitions' reference trajectories;
- "kinect": the Kinect's own angles (the UI-PRMD angles files), where a coordinate maps cleanly: knee
  and elbow flexion, the angle between the parent bone and the child bone after the joint's rotation
  (Rz·Ry·Rx of the file's Euler angles; twist about the bone drops out). The hip, shoulder and trunk
  angles of the file are Euler angles of its own skeleton's segment frames, whose axes are not the
  model's (and not documented): they are not converted;
- "geometric": the model's geometric angles of the raw Kinect joint centres, frame by frame;
- "one_euro": those smoothed by the One-Euro filter, standard parameters; "one_euro_best": the best
  (lowest mean RMSD) of a small sweep, chosen on the evaluated repetitions themselves (optimistic).
Every method is scored on the same frames: per repetition and joint, those where the reference and
every method that has the joint are finite. The humerus's axial rotation (`arm_rot_r/l`) is scored by
the rotation, for every method alike: the estimate's series is the reference's angle plus the rotation
about the humerus's own axis from the reference shoulder to the estimated one
(model.shoulder.axial_rotation_error). With the arm hanging that is the angle's own difference; with
the arm abducted 90° (the shoulder rotation, m09: the reference's adduction at 87–100° on s02) the
Z-X-Y split of one rotation into flexion and rotation is ill-conditioned for reference and estimate
alike, and the difference of the angles measured that split (s02 right arm: CEKF 48.6° by the angle,
13.6° by the rotation; raw geometric 58.8° / 8.2°), not the arm.
SPM (paper Fig. 6): a paired t-test (spm1d) of |optimal - reference| against |classical - reference|
on time-normalised repetitions (101 samples).
"""

from __future__ import annotations

import gzip
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from kinescore.evaluation import baselines
from kinescore.evaluation.baselines import ONE_EURO_STANDARD, ONE_EURO_SWEEP, one_euro
from kinescore.evaluation.metrics import method_result, rmsd_and_cc, summarise
from kinescore.exercise import load_profile
from kinescore.exercise.derived import ALL_DERIVED
from kinescore.exercise.profile import TuningProfile
from kinescore.filter import FilterTuning
from kinescore.model import BodyModel
from kinescore.model.shoulder import axial_rotation_error
from kinescore.model.tree import arm_triple
from kinescore.reference.align import time_normalise
from kinescore.reference.angles import derived_series
from kinescore.reference.quality import ReferenceQuality, reference_quality
from kinescore.reference.vicon_angles import read_vicon_angles
from kinescore.sensors.readers.uiprmd_layout import parse_repetition, uiprmd_movement
from kinescore.terminal import Track, no_progress
from kinescore.tuning.datasets import PairedTrial, classical_tuning, uiprmd_trials

# UI-PRMD Kinect joint index of (the joint, its child) for the angles that map cleanly.
KINECT_HINGES: dict[str, tuple[int, int]] = {
    "knee_angle_r": (19, 20),
    "knee_angle_l": (15, 16),
    "elbow_flex_r": (12, 13),
    "elbow_flex_l": (8, 9),
}
# Joints scored by the rotation rather than by their Euler angle (module doc), and their side.
AXIAL_ROTATIONS: dict[str, str] = {"arm_rot_r": "r", "arm_rot_l": "l"}
PAPER_TABLE1 = {
    "optimal": {"mean_rmsd_deg": 9.7, "mean_cc": 0.80},
    "classical": {"mean_rmsd_deg": 16.4, "mean_cc": 0.70},
}


def _read_table(path: Path) -> np.ndarray:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as handle:
        return np.loadtxt(handle, delimiter=",", ndmin=2)


def kinect_own_angles(angles_path: Path, positions_path: Path) -> dict[str, np.ndarray]:
    """Knee and elbow flexion (rad, per frame) from a UI-PRMD Kinect angles file and its positions file.

    Flexion = the angle between the joint's bone (its offset from its parent, in the parent's frame)
    and the child's bone after the joint's rotation R = Rz(c3)·Ry(c2)·Rx(c1).
    """
    angles, offsets = _read_table(angles_path), _read_table(positions_path)
    if angles.shape[1] != 66 or offsets.shape[1] != 66 or angles.shape[0] != offsets.shape[0]:
        raise ValueError(f"{angles_path}: expected 66 columns and as many rows as {positions_path.name}")
    out = {}
    for name, (joint, child) in KINECT_HINGES.items():
        euler = angles[:, 3 * joint : 3 * joint + 3]
        rotation = Rotation.from_euler("ZYX", euler[:, ::-1], degrees=True)
        parent_bone = offsets[:, 3 * joint : 3 * joint + 3]
        child_bone = rotation.apply(offsets[:, 3 * child : 3 * child + 3])
        cos = np.sum(parent_bone * child_bone, axis=1) / (
            np.linalg.norm(parent_bone, axis=1) * np.linalg.norm(child_bone, axis=1)
        )
        out[name] = np.arccos(np.clip(cos, -1.0, 1.0))
    return out


def run_filter(model: BodyModel, tuning: FilterTuning, trial: PairedTrial, smooth: bool = False) -> np.ndarray:
    """(n, n_params) the CEKF's (with `smooth`: the RTS smoother's) parameters per Kinect frame; NaN before it starts."""
    return baselines.run_filter(model, tuning, trial.times, trial.centres, trial.states, smooth=smooth)


def _angle(params: np.ndarray, model: BodyModel, name: str) -> np.ndarray:
    if name in ALL_DERIVED:
        return derived_series(params, model.coordinate_names, name, ALL_DERIVED)
    return params[:, model.index(name)]


def check_reference(root: Path, trial: PairedTrial, model: BodyModel) -> ReferenceQuality:
    """The repetition's reference against the three-point angles of its Vicon centres (reference.quality)."""
    path = parse_repetition(trial.name).find(root, "Vicon", "angles")
    vicon = read_vicon_angles(path) if path is not None else None
    if trial.vicon_centres is None:
        raise ValueError(f"{trial.name}: the paired trial has no Vicon centres to check its reference against")
    return reference_quality(model, trial.reference, trial.vicon_centres, trial.name, vicon)


Series = list[dict[str, np.ndarray]]  # per repetition: joint -> (n_kinect,) radians


def _on_common_frames(series: dict[str, Series], references: Series, joints: Sequence[str]) -> None:
    """Set every method's estimate to NaN where the reference or any method (that has the joint) is NaN."""
    for i, reference in enumerate(references):
        for joint in joints:
            valid = np.isfinite(reference[joint])
            for runs in series.values():
                if joint in runs[i]:
                    valid &= np.isfinite(runs[i][joint])
            for runs in series.values():
                if joint in runs[i]:
                    runs[i][joint] = np.where(valid, runs[i][joint], np.nan)


def _per_repetition(runs: Series, references: Series) -> list[dict[str, tuple[float, float]]]:
    return [{j: _metrics(est[j], ref[j]) for j in est} for est, ref in zip(runs, references, strict=True)]


def evaluate_uiprmd(
    root: str | Path,
    exercise_id: str,
    subjects: Sequence[int] = (1, 2),
    tuning: TuningProfile | None = None,
    figures: Path | None = None,
    track: Track = no_progress,
) -> dict[str, object]:
    """The evaluation as a JSON-ready dict (see the module doc); PNGs into `figures` if given; `track` is
    told the progress of the slow loops (kinescore.terminal)."""
    root = Path(root)
    profile = load_profile(exercise_id)
    tuning = tuning or profile.tuning
    model = BodyModel(tuning.model_variant)
    loaded: list[PairedTrial] = []
    for subject in subjects:
        loaded.extend(uiprmd_trials(root, profile.id, subject, model, track))
    checks = {t.name: check_reference(root, t, model) for t in track(loaded, "reference checks")}
    trials = [t for t in loaded if not checks[t.name].failed]
    if not trials:
        raise ValueError(f"{profile.id}: the reference of every repetition failed its check: {sorted(checks)}")
    joints = list(profile.exercise.joints_of_interest)
    optimal = tuning
    classical = classical_tuning(trials, optimal)
    estimates: dict[str, list[np.ndarray]] = {"optimal": [], "classical": [], "smoothed": [], "geometric": []}
    for t in track(trials, "filter runs"):
        estimates["optimal"].append(run_filter(model, optimal, t))
        estimates["classical"].append(run_filter(model, classical, t))
        estimates["smoothed"].append(run_filter(model, optimal, t, smooth=True))
        estimates["geometric"].append(baselines.geometric_series(model, t.centres))
    references = [{j: trial.reference_angle(j) for j in joints} for trial in trials]

    series: dict[str, Series] = {
        m: [{j: _angle(run, model, j) for j in joints} for run in runs] for m, runs in estimates.items()
    }
    for joint in (j for j in joints if j in AXIAL_ROTATIONS):
        for method, runs in estimates.items():
            for i, (run, trial) in enumerate(zip(runs, trials, strict=True)):
                series[method][i][joint] = _axially_scored(run, trial, model, joint)
    geometric_params = estimates["geometric"]
    series["one_euro"] = _one_euro_runs(series["geometric"], trials, ONE_EURO_STANDARD, model, geometric_params)
    kinect_joints = [j for j in joints if j in KINECT_HINGES]
    own = [kinect_own_angles(t.kinect_angles, t.kinect_positions) if t.kinect_angles else {} for t in trials]
    if kinect_joints and any(own):
        series["kinect"] = [{j: o[j] for j in kinect_joints if j in o} for o in own]
    _on_common_frames(series, references, joints)
    per_method = {m: _per_repetition(runs, references) for m, runs in series.items()}
    sweep = _one_euro_sweep(series["geometric"], trials, references, model, geometric_params, track)
    best = min(sweep, key=lambda row: (row["mean_rmsd_deg"] is None, row["mean_rmsd_deg"] or 0.0))
    per_method["one_euro_best"] = _per_repetition(
        _one_euro_runs(series["geometric"], trials, best["parameters"], model, geometric_params), references
    )

    names = [t.name for t in trials]
    summaries = {m: summarise(method_result(m, names, reps)) for m, reps in per_method.items()}
    order = ("optimal", "smoothed", "classical", "kinect", "geometric", "one_euro", "one_euro_best")
    spm = spm_paired(estimates, references, model, joints, figures)
    result: dict[str, object] = {
        "exercise": profile.id,
        "movement": uiprmd_movement(profile.id),
        "subjects": list(subjects),
        "tuning": {"method": tuning.provenance.method, "data": tuning.provenance.data},
        **summaries["optimal"],
        "methods": {m: summaries[m] for m in order if m in summaries and m != "optimal"},
        "method_means": {
            m: {"mean_rmsd_deg": summaries[m]["mean_rmsd_deg"], "mean_cc": summaries[m]["mean_cc"]}
            for m in order
            if m in summaries
        },
        "one_euro": {"standard": ONE_EURO_STANDARD, "best": best["parameters"], "sweep": sweep},
        "excluded_repetitions": [t.name for t in loaded if checks[t.name].failed],
        "reference_check": {name: check.as_dict() for name, check in checks.items()},
        "classical_sigma2": {k: float(f"{v:.4g}") for k, v in classical.sigma2_per_coordinate.items()},
        "alignment": {
            t.name: {
                "offset_s": round(t.alignment.offset_s, 3),
                "kinect_time_scale": round(t.alignment.kinect_time_scale, 3),
                "correlation": round(t.alignment.correlation, 3),
                "rms_m": round(t.alignment.rms_m, 3),
                "overlap_frames": int(np.isfinite(t.reference_params[:, 0]).sum()),
            }
            for t in trials
        },  # fmt: skip
        "spm": spm,
        "paper_table1": PAPER_TABLE1,
    }
    if figures is not None:
        from kinescore.evaluation.figures import angles_figure, lengths_figure

        angles_figure(figures / f"{profile.id}_angles.png", trials[0], estimates, own[0], model, joints)
        lengths_figure(figures / f"{profile.id}_lengths.png", trials[0], estimates["optimal"][0], model)
    return result


def _axially_scored(params: np.ndarray, trial: PairedTrial, model: BodyModel, joint: str) -> np.ndarray:
    """(n,) an `AXIAL_ROTATIONS` joint of a method's (n, n_params) parameters as scored: the reference's angle
    plus the rotation about the humerus's axis from the reference shoulder to the method's."""
    triple, signs = arm_triple(model, AXIAL_ROTATIONS[joint])
    reference = trial.reference_params[:, triple]
    return reference[:, 2] + axial_rotation_error(params[:, triple], reference, signs)


def _one_euro_runs(
    geometric: Series,
    trials: Sequence[PairedTrial],
    parameters: dict[str, float],
    model: BodyModel,
    geometric_params: Sequence[np.ndarray],
) -> Series:
    """The One-Euro filter of the geometric angles; NaN where the geometric ones were set NaN (common
    frames). An `AXIAL_ROTATIONS` joint: each angle of its shoulder filtered, then scored by the rotation."""
    runs = []
    for g, t, params in zip(geometric, trials, geometric_params, strict=True):
        run = {}
        for j in g:
            if j in AXIAL_ROTATIONS:
                smoothed = params.copy()
                for column in arm_triple(model, AXIAL_ROTATIONS[j])[0]:
                    smoothed[:, column] = one_euro(params[:, column], t.times, **parameters)
                estimate = _axially_scored(smoothed, t, model, j)
            else:
                estimate = one_euro(g[j], t.times, **parameters)
            run[j] = np.where(np.isfinite(g[j]), estimate, np.nan)
        runs.append(run)
    return runs


def _one_euro_sweep(
    geometric: Series,
    trials: Sequence[PairedTrial],
    references: Series,
    model: BodyModel,
    geometric_params: Sequence[np.ndarray],
    track: Track = no_progress,
) -> list[dict[str, Any]]:
    """Every ONE_EURO_SWEEP setting on the same frames: {"parameters", "mean_rmsd_deg", "mean_cc"}."""
    rows = []
    for parameters in track(ONE_EURO_SWEEP, "One-Euro sweep"):
        reps = _per_repetition(_one_euro_runs(geometric, trials, parameters, model, geometric_params), references)
        summary = summarise(method_result("one_euro", [t.name for t in trials], reps))
        rows.append(
            {"parameters": parameters, "mean_rmsd_deg": summary["mean_rmsd_deg"], "mean_cc": summary["mean_cc"]}
        )
    return rows


def _metrics(estimate: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
    rmsd, cc = rmsd_and_cc(np.degrees(estimate), np.degrees(reference))
    return rmsd, cc


def normalised_errors(estimate: np.ndarray, reference: np.ndarray) -> np.ndarray | None:
    """|estimate - reference| (deg) over the span where both are finite, time-normalised to 101 samples."""
    valid = np.isfinite(estimate) & np.isfinite(reference)
    if valid.sum() < 4:
        return None
    first, last = np.flatnonzero(valid)[[0, -1]]
    error = np.abs(np.degrees(estimate[first : last + 1] - reference[first : last + 1]))
    span = np.arange(error.size)
    good = np.isfinite(error)
    return time_normalise(np.interp(span, span[good], error[good]))


def spm_paired(
    estimates: dict[str, list[np.ndarray]],
    references: list[dict[str, np.ndarray]],
    model: BodyModel,
    joints: Sequence[str],
    figures: Path | None,
) -> dict[str, object]:
    """Per joint: spm1d paired t-test of the absolute errors, optimal vs classical (positive t: optimal worse)."""
    import spm1d

    out: dict[str, object] = {}
    curves: dict[str, tuple[np.ndarray, np.ndarray, object]] = {}
    for joint in joints:
        pairs = []
        for opt, cla, ref in zip(estimates["optimal"], estimates["classical"], references, strict=True):
            a = normalised_errors(_angle(opt, model, joint), ref[joint])
            b = normalised_errors(_angle(cla, model, joint), ref[joint])
            if a is not None and b is not None:
                pairs.append((a, b))
        if len(pairs) < 2:
            out[joint] = {"skipped": f"{len(pairs)} repetition(s) with both errors; a paired test needs 2"}
            continue
        a, b = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
        if np.allclose(a - b, 0.0):
            out[joint] = {"skipped": "optimal and classical errors are identical"}
            continue
        try:
            inference = spm1d.stats.ttest_paired(a, b).inference(0.05, two_tailed=True)
        # spm1d's data checks raise ValueError subclasses (their class lives in a private module), e.g.
        # when both filters start from the same fit: zero variance at 0 %.
        except ValueError as exc:
            out[joint] = {"skipped": " ".join(str(exc).split())}
            continue
        z = np.asarray(inference.z)
        out[joint] = {
            "n": len(pairs),
            "t_star": round(float(inference.zstar), 3),
            "h0_rejected": bool(inference.h0reject),
            "fraction_optimal_better": round(float(np.mean(z < -inference.zstar)), 3),
            "fraction_classical_better": round(float(np.mean(z > inference.zstar)), 3),
        }
        curves[joint] = (a, b, inference)
    if figures is not None and curves:
        from kinescore.evaluation.figures import spm_figure

        spm_figure(figures / "spm_optimal_vs_classical.png", curves)
    return out
