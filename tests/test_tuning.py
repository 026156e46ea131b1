"""Optimal tuning of Q (eq. 8) on a scripted session: it lowers the angle error and stays in the box."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kinescore.exercise import load_profile
from kinescore.filter import FilterTuning
from kinescore.model import BodyModel
from kinescore.tuning import SIGMA2_BOUNDS, run_trial, tune_sigma2
from kinescore.tuning.datasets import synthetic_trials, tuned_joints


@pytest.fixture(scope="module")
def squat_trial():
    profile = load_profile("deep_squat")
    return profile, synthetic_trials(profile, seeds=(7,), reps=2)


def test_trials_hold_the_reference_of_the_tuned_joints(squat_trial) -> None:
    profile, (trial,) = squat_trial
    assert trial.joints == tuned_joints(profile)
    assert "knee_angle_r" in trial.joints and "pelvis_tx" not in trial.joints
    assert trial.reference.shape == (len(trial.times), len(trial.joints))
    estimate = run_trial(BodyModel(profile.tuning.model_variant), FilterTuning(), trial)
    assert estimate.shape == trial.reference.shape and np.isfinite(estimate[-1]).all()


def test_optimal_tuning_lowers_the_error_from_a_poor_start(squat_trial) -> None:
    profile, trials = squat_trial
    poor = dict.fromkeys(FilterTuning().sigma2, 1e-2)  # a sluggish filter: large lag errors
    result = tune_sigma2(trials, variant=profile.tuning.model_variant, start=poor, workers=2, max_evaluations=3)
    assert result.cost_after < 0.8 * result.cost_before
    assert all(SIGMA2_BOUNDS[0] <= v <= SIGMA2_BOUNDS[1] for v in result.sigma2.values())
    assert result.trials == [trials[0].name]


def test_fixed_groups_stay_where_they_are_held_and_the_others_are_tuned(squat_trial) -> None:
    profile, trials = squat_trial
    poor = dict.fromkeys(FilterTuning().sigma2, 1e-2)
    result = tune_sigma2(
        trials,
        variant=profile.tuning.model_variant,
        start=poor,
        workers=2,
        max_evaluations=2,
        fixed={"hip_rotation": 1e-3, "shoulder_rotation": 2e-3},
    )
    assert (result.sigma2["hip_rotation"], result.sigma2["shoulder_rotation"]) == (1e-3, 2e-3)
    assert set(result.sigma2) == set(FilterTuning().sigma2)
    assert result.cost_after < result.cost_before  # the free groups moved
    with pytest.raises(ValueError, match="hip_rotaton"):
        tune_sigma2(trials, variant=profile.tuning.model_variant, fixed={"hip_rotaton": 1e-3})
    with pytest.raises(ValueError, match="positive"):
        tune_sigma2(trials, variant=profile.tuning.model_variant, fixed={"knee": -1.0})


def test_tune_command_fix_option_names_a_bad_group() -> None:
    from kinescore.cli import main

    assert main(["tune", "--exercise", "deep_squat", "--fix", "hip_rotaton=1e-3", "--max-evaluations", "1"]) != 0


def test_tune_command_writes_a_valid_tuning_profile(tmp_path, capsys) -> None:
    from kinescore.cli import main
    from kinescore.exercise.profile import load_tuning_file

    out = tmp_path / "deep_squat.json"
    command = ["tune", "--exercise", "deep_squat", "--seeds", "7", "--max-evaluations", "1", "--out", str(out)]
    code = main([*command, "--fix", "hip_rotation=1e-3"])
    assert code == 0
    tuning = load_tuning_file(out)
    assert tuning.id == "deep_squat" and "optimal" in tuning.provenance.method
    assert "seeds [7]" in tuning.provenance.data
    assert tuning.sigma2["hip_rotation"] == 1e-3 and "held fixed: hip_rotation=1e-3" in tuning.provenance.method
    printed = json.loads(capsys.readouterr().out)
    assert printed["rmsd_after_deg"] <= printed["rmsd_before_deg"]


def _uiprmd_copy(tmp_path, trials):
    """A UI-PRMD root in tmp_path with the given repetitions (Kinect positions and angles, Vicon positions)."""
    import shutil
    from pathlib import Path

    source = Path(__file__).parent / "data" / "uiprmd" / "Segmented Movements"
    for trial in trials:
        for sub, suffix in (
            ("Kinect/Positions", "positions"),
            ("Kinect/Angles", "angles"),
            ("Vicon/Positions", "positions"),
        ):
            file = source / sub / f"{trial}_{suffix}.txt.gz"
            if file.exists():
                (tmp_path / "Segmented Movements" / sub).mkdir(parents=True, exist_ok=True)
                shutil.copy(file, tmp_path / "Segmented Movements" / sub / file.name)
    return tmp_path


def test_uiprmd_tune_writes_r_from_data_and_provenance(tmp_path, capsys) -> None:
    from kinescore.cli import main
    from kinescore.exercise.profile import load_tuning_file

    root = _uiprmd_copy(tmp_path / "uiprmd", ["m01_s01_e01", "m01_s01_e02", "m01_s02_e01"])
    out = tmp_path / "deep_squat.json"
    args = ["tune", "--dataset", "uiprmd", "--data", str(root), "--exercise", "deep_squat", "--subject", "1"]
    assert main([*args, "--max-evaluations", "1", "--out", str(out)]) == 0
    tuning = load_tuning_file(out)
    assert "subject 1" in tuning.provenance.data and "m01_s01_e02" in tuning.provenance.data
    assert "m01_s02" not in tuning.provenance.data  # tuned on one subject only
    assert tuning.schema_version == 2 and tuning.r.per_joint is not None  # R along the model axes
    # The UI-PRMD Kinect legs disagree with Vicon far more than the trunk does (docs/reference.md).
    assert tuning.r.per_joint["KneeRight"][1] > 3 * tuning.r.per_joint["SpineShoulder"][1]
    printed = json.loads(capsys.readouterr().out)
    assert printed["cost_after_deg2"] <= printed["cost_before_deg2"]


def test_uiprmd_tune_names_a_missing_subject(tmp_path, capsys) -> None:
    from kinescore.cli import main

    root = _uiprmd_copy(tmp_path / "uiprmd", ["m01_s01_e01"])
    assert main(["tune", "--dataset", "uiprmd", "--data", str(root), "--exercise", "deep_squat", "--subject", "7"]) == 2
    assert "no m01 repetitions of subject 7" in capsys.readouterr().err


def test_classical_tuning_follows_the_reference_frequency_content(tmp_path) -> None:
    from kinescore.model import BodyModel
    from kinescore.tuning.datasets import classical_tuning, uiprmd_trials

    root = _uiprmd_copy(tmp_path / "uiprmd", ["m01_s01_e01"])
    model = BodyModel("lumbar3")
    (trial,) = uiprmd_trials(root, "deep_squat", 1, model)
    tuning = classical_tuning([trial], FilterTuning())
    sigma2 = tuning.sigma2_per_coordinate
    assert set(sigma2) >= {"knee_angle_r", "hip_flexion_r", "elbow_flex_r"}
    assert all(v > 0 for v in sigma2.values())
    inside = np.isfinite(trial.reference_params[:, 0])
    assert 0.5 * len(trial.times) < inside.sum() <= len(trial.times)


def test_tune_never_writes_a_shipped_profile_without_write_builtin(tmp_path, monkeypatch, capsys) -> None:
    from kinescore.cli import main
    from kinescore.resources import tuning_profiles_dir

    folder = tuning_profiles_dir()
    shipped = folder / "arm_raise.json"

    def contents() -> dict[str, bytes]:
        return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}

    before = contents()
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "--exercise", "arm_raise", "--seeds", "101", "--max-evaluations", "1"]) == 0
    assert (tmp_path / "arm_raise.tuning.json").is_file()
    # --out anywhere under the shipped folder is refused before any tuning, with the way to do it on purpose.
    for out in (
        shipped,
        folder / "new.json",
        folder / "sub" / "x.json",
        folder / ".." / folder.name / "arm_raise.json",
    ):
        assert main(["tune", "--exercise", "arm_raise", "--out", str(out), "--max-evaluations", "1"]) != 0
        assert "--write-builtin" in capsys.readouterr().err
    assert contents() == before  # no file under tuning_profiles/ written, changed or added


def test_tune_write_builtin_writes_the_shipped_profile(tmp_path, monkeypatch) -> None:
    import kinescore.tuning.cli as tune_cli
    from kinescore.cli import main

    monkeypatch.setattr(tune_cli, "tuning_profiles_dir", lambda: tmp_path)
    assert main(["tune", "--exercise", "arm_raise", "--seeds", "101", "--max-evaluations", "1", "--write-builtin"]) == 0
    written = json.loads((tmp_path / "arm_raise.json").read_text())
    assert written["id"] == "arm_raise" and "eq. 8" in written["provenance"]["method"]
