"""`kinescore evaluate` on a tiny UI-PRMD root: JSON with the agreed keys, PNG figures, metrics that can fail."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from kinescore.evaluation.baselines import geometric_series, one_euro
from kinescore.evaluation.metrics import rmsd_and_cc
from kinescore.evaluation.uiprmd import kinect_own_angles
from kinescore.model import BodyModel

DATA = Path(__file__).parent / "data" / "uiprmd" / "Segmented Movements"


def _copy(root: Path, trials: list[str]) -> Path:
    for trial in trials:
        for sub, suffix in (
            ("Kinect/Positions", "positions"),
            ("Kinect/Angles", "angles"),
            ("Vicon/Positions", "positions"),
        ):
            (root / "Segmented Movements" / sub).mkdir(parents=True, exist_ok=True)
            shutil.copy(DATA / sub / f"{trial}_{suffix}.txt.gz", root / "Segmented Movements" / sub)
    return root


def test_rmsd_and_cc() -> None:
    t = np.linspace(0, 1, 50)
    assert rmsd_and_cc(np.sin(t) + 0.1, np.sin(t)) == (rmsd_and_cc(np.sin(t) + 0.1, np.sin(t))[0], 1.0)
    assert np.isclose(rmsd_and_cc(np.sin(t) + 0.1, np.sin(t))[0], 0.1)
    assert np.isclose(rmsd_and_cc(-t, t)[1], -1.0)
    assert np.isnan(rmsd_and_cc(np.array([np.nan, 1.0]), np.array([1.0, 1.0]))[0])


def test_kinect_own_knee_flexion_moves_in_the_squat() -> None:
    own = kinect_own_angles(
        DATA / "Kinect/Angles/m01_s01_e01_angles.txt.gz", DATA / "Kinect/Positions/m01_s01_e01_positions.txt.gz"
    )
    knee = np.degrees(own["knee_angle_r"])
    assert knee[:5].max() < 30.0 and knee.max() > 100.0  # standing, then a deep squat
    assert set(own) == {"knee_angle_r", "knee_angle_l", "elbow_flex_r", "elbow_flex_l"}


def test_evaluate_writes_json_and_figures(tmp_path, capsys) -> None:
    from kinescore.cli import main

    root = _copy(tmp_path / "uiprmd", ["m01_s01_e01", "m01_s02_e01"])
    out, figures = tmp_path / "eval.json", tmp_path / "figures"
    args = ["evaluate", "--dataset", "uiprmd", "--data", str(root), "--exercise", "deep_squat", "--subjects", "1,2"]
    assert main([*args, "--json", str(out), "--figures", str(figures)]) == 0
    result = json.loads(out.read_text())
    assert json.loads(capsys.readouterr().out) == result
    assert result["exercise"] == "deep_squat" and result["repetitions"] == ["m01_s01_e01", "m01_s02_e01"]
    assert set(result["joints"]) == {
        "knee_angle_r",
        "knee_angle_l",
        "hip_flexion_r",
        "hip_flexion_l",
        "lumbar_extension",
    }
    knee = result["joints"]["knee_angle_r"]
    assert knee["rmsd_deg"] > 0 and -1.0 <= knee["cc"] <= 1.0 and knee["n"] == 2
    assert np.isclose(result["mean_rmsd_deg"], np.mean([j["rmsd_deg"] for j in result["joints"].values()]), atol=0.01)
    assert {"classical", "kinect", "smoothed", "geometric", "one_euro", "one_euro_best"} <= set(result["methods"])
    assert set(result["method_means"]) == {"optimal", *result["methods"]}
    assert result["method_means"]["geometric"]["mean_rmsd_deg"] == result["methods"]["geometric"]["mean_rmsd_deg"]
    assert set(result["methods"]["geometric"]["joints"]) == set(result["joints"])
    assert result["excluded_repetitions"] == [] and set(result["reference_check"]) == set(result["repetitions"])
    assert result["reference_check"]["m01_s02_e01"]["failed"] is False
    assert len(result["one_euro"]["sweep"]) == 16 and result["one_euro"]["best"] in [
        row["parameters"] for row in result["one_euro"]["sweep"]
    ]
    best = min(row["mean_rmsd_deg"] for row in result["one_euro"]["sweep"])
    assert result["methods"]["one_euro_best"]["mean_rmsd_deg"] == best <= result["methods"]["one_euro"]["mean_rmsd_deg"]
    assert set(result["methods"]["kinect"]["joints"]) == {"knee_angle_r", "knee_angle_l"}
    assert result["spm"]["knee_angle_r"]["n"] == 2
    for name in ("deep_squat_angles.png", "deep_squat_lengths.png", "spm_optimal_vs_classical.png"):
        assert (figures / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_one_euro_follows_a_step_without_overshoot_and_smooths_noise() -> None:
    t = np.arange(90) / 30.0
    step = np.where(t >= 1.0, 1.0, 0.0)
    slow = one_euro(step, t, min_cutoff_hz=1.0, beta=0.0)
    assert np.allclose(slow[t < 1.0], 0.0) and np.all(np.diff(slow) >= -1e-12) and slow.max() <= 1.0
    after = t >= 1.0
    assert 0.1 < slow[after][0] < 0.3 and slow[-1] > 0.99  # alpha = 1/(1 + 30/(2 pi)) = 0.17 on the first sample
    fast = one_euro(step, t, min_cutoff_hz=1.0, beta=1.0)
    assert fast[after][0] > slow[after][0]  # beta raises the cut-off with the speed: less lag
    rng = np.random.default_rng(3)
    noise = rng.normal(0.0, 0.1, 3000)
    smoothed = one_euro(noise, np.arange(3000) / 30.0, min_cutoff_hz=1.0, beta=0.007)
    assert smoothed[100:].std() < 0.45 * noise.std()
    gappy = np.where(np.arange(90) % 10 == 5, np.nan, step)
    out = one_euro(gappy, t)
    assert np.isnan(out[5]) and np.isfinite(out[6]) and np.isnan(one_euro(np.full(4, np.nan), t[:4])).all()


def test_geometric_baseline_of_a_noise_free_pose_is_the_truth() -> None:
    model = BodyModel("lumbar3")
    params = model.neutral()
    for name, degrees in {"pelvis_tilt": -10, "hip_flexion_r": 60, "knee_angle_r": 80, "hip_flexion_l": 20,
                          "knee_angle_l": 30, "lumbar_extension": -15, "clavicle_elev_r": 10, "arm_flex_r": 40,
                          "arm_add_r": -50, "arm_rot_r": 15, "elbow_flex_r": 70, "elbow_flex_l": 25}.items():  # fmt: skip
        params[model.index(name)] = np.radians(degrees)
    estimate = geometric_series(model, np.stack([model.positions(params)] * 2))
    assert estimate.shape == (2, model.n_params)
    for name in ("pelvis_tilt", "hip_flexion_r", "knee_angle_r", "hip_flexion_l", "knee_angle_l", "lumbar_extension",
                 "clavicle_elev_r", "arm_flex_r", "arm_add_r", "elbow_flex_r", "elbow_flex_l"):  # fmt: skip
        assert np.allclose(estimate[:, model.index(name)], params[model.index(name)], atol=1e-6), name


def test_evaluate_leaves_out_a_repetition_whose_reference_failed(tmp_path, monkeypatch) -> None:
    import kinescore.evaluation.uiprmd as uiprmd
    from kinescore.reference.quality import reference_quality

    def flag_subject_2(model, reference, centres, name, vicon=None):
        check = reference_quality(model, reference, centres, name, vicon)
        if name == "m01_s02_e01":
            check.failed, check.reasons = True, ["knee_angle_r 60.0 deg from the centres' three-point angle"]
        return check

    monkeypatch.setattr(uiprmd, "reference_quality", flag_subject_2)
    root = _copy(tmp_path / "uiprmd", ["m01_s01_e01", "m01_s02_e01"])
    result = uiprmd.evaluate_uiprmd(root, "deep_squat", [1, 2])
    assert result["repetitions"] == ["m01_s01_e01"] and result["excluded_repetitions"] == ["m01_s02_e01"]
    assert result["reference_check"]["m01_s02_e01"]["failed"] is True
    assert all(j["n"] == 1 for m in result["methods"].values() for j in m["joints"].values())
    assert list(result["alignment"]) == ["m01_s01_e01"]


def test_evaluation_reads_the_exercise_steps_derived_angles() -> None:
    # shoulder_rotation's primary angle is the exercise step's forearm elevation: evaluate once died on it.
    from kinescore.evaluation.uiprmd import _angle
    from kinescore.model import BodyModel
    from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

    model = BodyModel()
    params = model.neutral()
    params[model.index("arm_add_r")] = np.radians(-90.0)
    params[model.index("elbow_flex_r")] = np.radians(90.0)
    params[model.index("arm_rot_r")] = np.radians(30.0)
    series = _angle(np.stack([params, params]), model, "forearm_elevation_r")
    centres = model.positions(params)
    elbow, wrist = (centres[MODEL_JOINT_CENTRES.index(n)] for n in ("ElbowRight", "WristRight"))
    forearm = (wrist - elbow) / np.linalg.norm(wrist - elbow)
    expected = np.degrees(np.arccos(-forearm[1]))  # against the (upright) thorax's downward axis
    np.testing.assert_allclose(np.degrees(series), expected, atol=1e-6)
