"""The synth `kinect` preset reproduces the error model it was calibrated on (UI-PRMD s01), seeded."""

from __future__ import annotations

import numpy as np
import pytest

from kinescore.reference.kinect_error import pose_bias, pose_variables
from kinescore.sensors import recording_measurement
from kinescore.sensors.mapping import KINECT_OF_CENTRE, MODEL_JOINT_CENTRES, camera_to_model
from kinescore.synth import noise_config, synthesize
from kinescore.synth.kinect_model import calibration

# No swaps, drops or inferred joints here: only the measured error model.
CLEAN = {"swaps_per_min": 0.0, "drop_rate": 0.0, "inferred_per_min": 0.0, "timestamp_jitter_s": 0.0}


def _errors(exercise: str, seed: int, **synth) -> tuple[np.ndarray, np.ndarray]:
    result = synthesize(exercise, seed=seed, height_m=1.7, noise=noise_config("kinect", **CLEAN), **synth)
    _, centres, _ = recording_measurement(result.recording.frames)
    clean = camera_to_model(result.truth.positions[:, KINECT_OF_CENTRE])
    return centres - clean, pose_variables(clean)


@pytest.mark.parametrize("joint", ["KneeRight", "AnkleRight", "AnkleLeft"])
def test_the_legs_fold_by_the_fitted_amount_in_deep_flexion(joint) -> None:
    errors, pose = _errors("deep_squat", seed=5, reps=10)
    table = calibration("uiprmd_s01")[joint]
    column = 0 if joint.endswith("Right") else 1
    i = MODEL_JOINT_CENTRES.index(joint)
    deep = (pose[:, column] > 110) & (pose[:, column] < 130)
    rest = pose[:, column] < 5
    assert deep.sum() > 20 and rest.sum() > 20
    expected = pose_bias(pose[deep, column], np.asarray(table["knots_deg"]), np.asarray(table["bias_m"])).mean(axis=0)
    rise = errors[deep, i].mean(axis=0) - errors[rest, i].mean(axis=0)
    # The ankle and the knee rise (Y) by the fitted 16-35 cm, within 4 cm: the deep-flexion jitter (SD 8-17 cm,
    # 0.1 s) averaged over the ~3 s at 110-130° of 10 repetitions.
    assert expected[1] > 0.1
    np.testing.assert_allclose(rise, expected, atol=0.04)


def test_jitter_at_rest_matches_the_still_frame_fit_and_is_far_below_paper() -> None:
    errors, _ = _errors("deep_squat", seed=8, reps=[], lead_in_s=12.0)
    table = calibration("uiprmd_s01")
    for joint in ("SpineBase", "SpineShoulder", "KneeRight", "ElbowLeft"):
        i = MODEL_JOINT_CENTRES.index(joint)
        sd = errors[:, i].std(axis=0)
        np.testing.assert_allclose(sd, table[joint]["jitter_sd_m"], rtol=0.3)
    paper = noise_config("paper")
    paper_sd = np.sqrt(np.asarray(paper.noise_variance_m2))[[2, 1, 0]]  # camera z, y, x = model X, Y, Z
    spine = errors[:, MODEL_JOINT_CENTRES.index("SpineBase")].std(axis=0)
    # s01's still-frame SDs are 1.8-2.8x below paper's (the table: X 0.55, Y 0.36, Z 0.36 of it); one 12 s
    # realisation of an AR(1) with tau 0.14 s scatters ~15 % around that.
    assert (spine < 0.7 * paper_sd).all()


def test_the_preset_is_seeded_and_paper_is_unchanged() -> None:
    a, _ = _errors("squat_lateral_arms", seed=2, reps=1)
    b, _ = _errors("squat_lateral_arms", seed=2, reps=1)
    np.testing.assert_array_equal(a, b)
    paper = noise_config("paper")
    assert paper.kinect_model == "" and paper.noise_variance_m2 == pytest.approx((0.00095, 0.0025, 0.00045))


def test_cli_synth_noise_kinect(tmp_path, capsys) -> None:
    from kinescore.cli import main

    assert (
        main(
            [
                "synth",
                "--exercise",
                "deep_squat",
                "--reps",
                "1",
                "--noise",
                "kinect",
                "--out",
                str(tmp_path / "r.jsonl"),
            ]
        )
        == 0
    )
    assert (tmp_path / "r.jsonl").stat().st_size > 0


def _raw_knee_flexion_deg(centres: np.ndarray) -> np.ndarray:
    """(n, 2) right/left hip-knee-ankle flexion of model-frame centres (0 = straight)."""
    out = []
    for hip, knee, ankle in (("HipRight", "KneeRight", "AnkleRight"), ("HipLeft", "KneeLeft", "AnkleLeft")):
        h, k, a = (centres[:, MODEL_JOINT_CENTRES.index(name)] for name in (hip, knee, ankle))
        u, v = h - k, a - k
        cos = (u * v).sum(axis=1) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1)
        out.append(180.0 - np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return np.stack(out, axis=1)


def test_standing_knees_read_as_bent_as_real_kinect_knees_not_more() -> None:
    """The per-session offsets are one real repetition's, all joints together (the calibration's table).

    UI-PRMD's first Kinect frames (s01+s02, m01-m06) read a standing raw knee flexion of 4-27° (median per
    movement, per side). Drawn per joint independently, the offsets of knee and ankle gave 40-70° on 3 of 6
    seeds here, so that the filter never saw a straight leg and restarted through every squat.
    """
    medians = []
    for seed in range(6):
        result = synthesize("deep_squat", seed=seed, reps=1, noise="kinect")
        _, centres, _ = recording_measurement(result.recording.frames[:40])
        medians.append(np.nanmedian(_raw_knee_flexion_deg(centres), axis=0))
    assert np.max(medians) < 30.0, np.round(medians, 1)
    offsets = calibration_file_offsets()
    assert len(offsets) > 50 and set(offsets[0]) == set(MODEL_JOINT_CENTRES)


def calibration_file_offsets() -> list[dict]:
    from kinescore.synth.kinect_model import _calibration_file

    return _calibration_file("uiprmd_s01")["session_offsets_m"]
