"""What the physical model knows that the Kinect does not: held lengths, planted feet, robust joints,
the Kinect's knee bend on a leg it has lost, and restarts without a fit.

Each test scripts the failure seen on real UI-PRMD squats (docs/filter.md, "Real Kinect legs"): the
Kinect folds the leg in a squat, its ankle rises 30-90 cm and its knee strays 20-50 cm while the
person's feet stay on the floor. Every test also runs the filter without the feature and asserts
that it fails there, so that each one measures the feature and not the set-up.
"""

from __future__ import annotations

import numpy as np
import pytest

import kinescore.filter.restarts as restarts
from kinescore.filter import ConstrainedEKF
from kinescore.filter import FilterTuning as _FilterTuning
from kinescore.filter.tuning import SIGMA2_GROUPS
from kinescore.model import BodyModel
from kinescore.model.ik import initial_guess
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

RATE = 30.0
ANKLE_R, ANKLE_L = MODEL_JOINT_CENTRES.index("AnkleRight"), MODEL_JOINT_CENTRES.index("AnkleLeft")
KNEE_R, KNEE_L = MODEL_JOINT_CENTRES.index("KneeRight"), MODEL_JOINT_CENTRES.index("KneeLeft")
HIP_R = MODEL_JOINT_CENTRES.index("HipRight")
HIP_L = MODEL_JOINT_CENTRES.index("HipLeft")
# σ² as the built-in squat profiles have it (the paper's default 100 lags this 2 s squat by ~20°).
FOLLOWING = {group: 1e4 for group in SIGMA2_GROUPS}


def FilterTuning(**values: object) -> _FilterTuning:  # noqa: N802 - the filter's tuning with FOLLOWING σ²
    return _FilterTuning(sigma2=FOLLOWING, **values)


PLANTED = {
    "length_learning_s": 0.3,
    "length_settled_sd_m": 0.001,
    "foot_contact": ("right", "left"),
    "robust_joint_threshold": 9.0,
}


def _squat(model: BodyModel, seconds: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    """1 s standing, then a squat (knees to 100°, hips to 80°, pelvis 0.3 m down) and back."""
    times = np.arange(0.0, seconds, 1.0 / RATE)
    depth = np.where(times < 1.0, 0.0, np.sin(np.pi * np.clip((times - 1.0) / 2.0, 0.0, 1.0)) ** 2)
    truth = np.tile(model.neutral(), (times.size, 1))
    for side in ("r", "l"):
        truth[:, model.index(f"knee_angle_{side}")] = np.radians(100.0) * depth
        truth[:, model.index(f"hip_flexion_{side}")] = np.radians(80.0) * depth
    truth[:, model.index("pelvis_ty")] -= 0.3 * depth
    return times, truth


def _folding_kinect(model: BodyModel, truth: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Exact joint centres, except that in the squat the ankles rise up to 40 cm and the knees 30 cm."""
    centres = np.stack([model.positions(p) for p in truth])
    depth = (truth[:, model.index("knee_angle_r")] / np.radians(100.0))[:, None]
    for ankle in (ANKLE_R, ANKLE_L):
        centres[:, ankle, 1] += 0.40 * depth[:, 0]
    for knee in (KNEE_R, KNEE_L):
        centres[:, knee, 1] += 0.30 * depth[:, 0]
    return centres


def _run(model: BodyModel, tuning: FilterTuning, times: np.ndarray, centres: np.ndarray) -> list:
    ekf = ConstrainedEKF(model, tuning)
    return [ekf.step(t, c) for t, c in zip(times, centres, strict=True)]


def _knee_error_deg(model: BodyModel, outputs: list, truth: np.ndarray) -> float:
    """RMS error of the right knee over the session (deg)."""
    knee = model.index("knee_angle_r")
    estimate = np.array([o.params[knee] for o in outputs])
    return float(np.sqrt(np.mean(np.degrees(estimate - truth[:, knee]) ** 2)))


def test_planted_feet_and_held_lengths_keep_the_knee_when_the_kinect_folds_the_leg(model: BodyModel) -> None:
    times, truth = _squat(model)
    centres = _folding_kinect(model, truth, times)
    plain = _run(model, FilterTuning(), times, centres)
    planted = _run(model, FilterTuning(**PLANTED), times, centres)
    # Without the priors the folded Kinect leg is followed (knee RMS error measured 19°) ...
    assert _knee_error_deg(model, plain, truth) > 15.0
    # ... with them the knee stays nearer the person's (measured 8.8°; the Kinect knee still pulls).
    assert _knee_error_deg(model, planted, truth) < 0.6 * _knee_error_deg(model, plain, truth)
    # The shank was not stretched to reach the risen ankle.
    shank = model.n_coords + model.length_names.index("shank_r")
    true_shank = truth[0, shank]
    assert abs(planted[-1].params[shank] - true_shank) < 0.02
    assert abs(plain[-1].params[shank] - true_shank) > 0.02


def test_the_planted_ankle_is_measured_at_its_standing_place(model: BodyModel) -> None:
    times, truth = _squat(model)
    centres = _folding_kinect(model, truth, times)
    ekf = ConstrainedEKF(model, FilterTuning(**PLANTED))
    standing = centres[0, ANKLE_R].copy()
    for t, c in zip(times, centres, strict=True):
        out = ekf.step(t, c)
    ankle = model.positions(out.params)[ANKLE_R]
    assert np.linalg.norm(ankle - standing) < 0.03


def test_lengths_are_held_once_learnt(model: BodyModel) -> None:
    times = np.arange(0.0, 3.0, 1.0 / RATE)
    pose = model.neutral()
    centres = np.tile(model.positions(pose), (times.size, 1, 1))
    # After 1 s the Kinect's shank grows by 8 cm (a folded leg): the held length does not follow.
    centres[times >= 1.0, ANKLE_R, 1] -= 0.08
    shank = model.n_coords + model.length_names.index("shank_r")
    held = _run(model, FilterTuning(length_learning_s=0.5, length_settled_sd_m=0.001), times, centres)
    free = _run(model, FilterTuning(), times, centres)
    assert abs(held[-1].params[shank] - pose[shank]) < 0.01
    assert free[-1].params[shank] - pose[shank] > 0.03


def test_a_short_kinect_spike_moves_a_robust_estimate_far_less(model: BodyModel) -> None:
    # Mechanism (i) of the real recordings: a spike of a few frames drove hip and knee to their limits.
    times = np.arange(0.0, 2.0, 1.0 / RATE)
    pose = model.neutral()
    centres = np.tile(model.positions(pose), (times.size, 1, 1))
    centres[(times >= 1.0) & (times < 1.1), KNEE_R, 0] += 0.4  # the Kinect's knee 40 cm forward for 3 frames
    knee = model.index("knee_angle_r")
    # Restarts off in both runs, so that only the update's weighting differs; the paper's default σ².
    quiet = {"joint_outlier": 1e9, "offset_frames": 10**6, "nis_jump": 1e9, "nis_floor": 1e9}

    def worst_deg(tuning: _FilterTuning) -> float:
        return float(np.degrees(max(abs(o.params[knee] - pose[knee]) for o in _run(model, tuning, times, centres))))

    plain, robust = worst_deg(_FilterTuning(**quiet)), worst_deg(_FilterTuning(robust_joint_threshold=9.0, **quiet))
    assert plain > 40.0  # measured 63°
    assert robust < 0.4 * plain  # measured 14°


def test_a_planted_knee_far_from_the_kinect_does_not_restart_the_filter(model: BodyModel) -> None:
    times, truth = _squat(model)
    centres = _folding_kinect(model, truth, times)
    centres[:, KNEE_R, 1] += 0.25 * (truth[:, model.index("knee_angle_r")] / np.radians(100.0))
    restarts = [o.reinitialised for o in _run(model, FilterTuning(**PLANTED), times, centres)[1:]]
    assert not any(restarts)


@pytest.mark.parametrize("bad", [{"foot_contact": ("front",)}, {"foot_contact": ("right",)}])
def test_foot_contact_settings_are_checked(bad: dict) -> None:
    with pytest.raises(ValueError, match="foot_contact"):
        _FilterTuning(**bad)


def _raised_leg_lost_by_the_kinect(model: BodyModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A straight right leg raised to 80° of hip flexion over 2 s; the Kinect keeps that leg straight but
    loses its direction, as on UI-PRMD's straight leg raise (a leg pointing at the camera): no depth, the
    leg swung out sideways and up, 120° from hanging at the top (the real Kinect knee read 30-40 cm beside
    or above the hip)."""
    times = np.arange(0.0, 4.0, 1.0 / RATE)
    lift = np.sin(np.pi * np.clip((times - 1.0) / 2.0, 0.0, 1.0)) ** 2
    truth = np.tile(model.neutral(), (times.size, 1))
    truth[:, model.index("hip_flexion_r")] = np.radians(80.0) * lift
    centres = np.stack([model.positions(p) for p in truth])
    for k, swing in enumerate(np.radians(120.0) * lift):
        hip = centres[k, HIP_R]
        thigh = np.linalg.norm(centres[k, KNEE_R] - hip)
        leg = thigh + np.linalg.norm(centres[k, ANKLE_R] - centres[k, KNEE_R])
        direction = np.array([0.0, -np.cos(swing), np.sin(swing)])
        centres[k, KNEE_R], centres[k, ANKLE_R] = hip + thigh * direction, hip + leg * direction
    return times, truth, centres


def test_the_kinect_knee_bend_keeps_a_lost_raised_leg_straight(model: BodyModel) -> None:
    times, truth, centres = _raised_leg_lost_by_the_kinect(model)
    no_restart = {"robust_joint_threshold": 9.0, "joint_outlier": None, "joint_offset_m": None}
    knee = model.index("knee_angle_r")

    def worst_knee_deg(tuning: _FilterTuning) -> float:
        return float(np.degrees(max(abs(o.params[knee] - truth[0, knee]) for o in _run(model, tuning, times, centres))))

    # Without the pseudo-measurement the filter bends the knee to put the lost ankle beside the hip
    # (measured 31°); with it the knee follows the Kinect's straight leg (measured 1.2°).
    assert worst_knee_deg(FilterTuning(**no_restart)) > 20.0
    assert worst_knee_deg(FilterTuning(knee_angle_sd_deg=5.0, **no_restart)) < 5.0


def test_a_folded_knee_of_a_planted_leg_is_not_measured_by_its_bend(model: BodyModel) -> None:
    # In a squat the Kinect's own knee bend is wrong (the folded leg): a leg whose ankle is put at its
    # foot's place keeps the knee that the hip, the place and the held lengths give.
    times, truth = _squat(model)
    centres = _folding_kinect(model, truth, times)
    planted = _knee_error_deg(model, _run(model, FilterTuning(**PLANTED), times, centres), truth)
    measured = _knee_error_deg(
        model, _run(model, FilterTuning(knee_angle_sd_deg=5.0, **PLANTED), times, centres), truth
    )
    assert measured == pytest.approx(planted, abs=1.0)


def test_a_geometric_restart_starts_from_the_raw_angles_without_a_fit(model: BodyModel, monkeypatch) -> None:
    # The person is swapped for a crouching one (every centre jumps): a NIS jump restarts the filter.
    standing, crouching = model.neutral(), model.neutral()
    for side in ("r", "l"):
        crouching[model.index(f"knee_angle_{side}")] = np.radians(70.0)
        crouching[model.index(f"hip_flexion_{side}")] = np.radians(60.0)
    first, second = model.positions(standing), model.positions(crouching) + np.array([1.0, 0.0, 0.0])

    def no_fit(*args: object, **kwargs: object) -> None:
        raise AssertionError("a geometric restart must not fit")

    ekf = ConstrainedEKF(model, _FilterTuning(restart_from="geometric"))
    for k in range(30):  # 1 s: past reinit_holdoff_s
        ekf.step(k / RATE, first)
    monkeypatch.setattr(restarts, "fit_frame", no_fit)
    out = ekf.step(30 / RATE, second)
    assert out.reinitialised and "divergence" in out.reinitialised
    raw = initial_guess(model, second)
    for name in ("knee_angle_r", "hip_flexion_l", "pelvis_tx"):
        assert out.params[model.index(name)] == pytest.approx(raw[model.index(name)], abs=1e-6)
    assert abs(np.degrees(out.params[model.index("knee_angle_r")]) - 70.0) < 1.0


def test_the_spine_base_shift_takes_the_kinects_offset_out_of_the_pelvis_tilt(model: BodyModel) -> None:
    # The UI-PRMD Kinect's SpineBase sits 1.1 cm forward and 0.6 cm low relative to the hips (s01, standing):
    # with a 4 cm lever that is a pelvis tilt the lumbar takes up; the shift puts it back.
    pose = model.neutral()
    times = np.arange(0.0, 2.0, 1.0 / RATE)
    centres = np.tile(model.positions(pose), (times.size, 1, 1))
    spine_base = MODEL_JOINT_CENTRES.index("SpineBase")
    centres[:, spine_base] += np.array([0.011, -0.0058, 0.0])  # facing the camera: X is forward
    tilt = model.index("pelvis_tilt")

    def tilt_error_deg(tuning: _FilterTuning) -> float:
        return float(np.degrees(abs(_run(model, tuning, times, centres)[-1].params[tilt] - pose[tilt])))

    assert tilt_error_deg(_FilterTuning()) > 5.0  # measured 31°, the lumbar −31°
    assert tilt_error_deg(_FilterTuning(spine_base_shift_m=(-0.011, 0.0058))) < 1.0  # measured 0.0°


def _seated_fold(model: BodyModel, truth: np.ndarray) -> np.ndarray:
    """Exact joint centres, except that from 70 % of the squat's depth the Kinect folds the legs up onto the trunk
    (as the UI-PRMD Kinect does with a person seated facing it): knees 0.38 m above the hip, ankles at hip height."""
    centres = np.stack([model.positions(p) for p in truth])
    folded = truth[:, model.index("knee_angle_r")] > 0.7 * np.radians(100.0)
    for hip, knee, ankle in ((HIP_R, KNEE_R, ANKLE_R), (HIP_L, KNEE_L, ANKLE_L)):
        hips = centres[folded, hip]
        centres[folded, knee] = hips + np.array([0.1, 0.38, 0.0])
        centres[folded, ankle] = hips + np.array([0.03, 0.0, 0.0])
    return centres


def test_a_kinect_knee_the_planted_shank_cannot_reach_is_left_out(model: BodyModel) -> None:
    times, truth = _squat(model)
    centres = _seated_fold(model, truth)
    planted = _run(model, FilterTuning(**PLANTED), times, centres)
    gated = _run(model, FilterTuning(planted_knee_gate_m=0.05, **PLANTED), times, centres)

    def error_deg(outputs: list, name: str) -> float:
        index = model.index(name)
        return float(np.sqrt(np.mean(np.degrees(np.array([o.params[index] for o in outputs]) - truth[:, index]) ** 2)))

    # Followed, the knee above the hip pulls the thigh up and bends the knee (RMS error over the session
    # measured 11.6° at the hip, 8.6° at the knee) ...
    assert error_deg(planted, "hip_flexion_r") > 10.0
    assert error_deg(planted, "knee_angle_r") > 7.0
    # ... left out, the hip, the foot's place and the held lengths keep the leg (measured 8.3°, 4.5°).
    assert error_deg(gated, "hip_flexion_r") < 0.8 * error_deg(planted, "hip_flexion_r")
    assert error_deg(gated, "knee_angle_r") < 0.6 * error_deg(planted, "knee_angle_r")


def test_the_lumbar_prior_gives_the_trunks_lean_to_the_pelvis(model: BodyModel) -> None:
    # The Kinect's SpineBase 1.1 cm forward and 0.6 cm low relative to the hips (no shift): followed, the pelvis
    # tilts 31° and the lumbar and hips take it up; held near neutral, the lumbar leaves the pelvis with the trunk.
    pose = model.neutral()
    times = np.arange(0.0, 2.0, 1.0 / RATE)
    centres = np.tile(model.positions(pose), (times.size, 1, 1))
    centres[:, MODEL_JOINT_CENTRES.index("SpineBase")] += np.array([0.011, -0.0058, 0.0])

    def errors_deg(tuning: _FilterTuning) -> dict[str, float]:
        out = _run(model, tuning, times, centres)[-1]
        names = ("pelvis_tilt", "lumbar_extension", "hip_flexion_r")
        return {n: float(np.degrees(abs(out.params[model.index(n)] - pose[model.index(n)]))) for n in names}

    followed, held = errors_deg(_FilterTuning()), errors_deg(_FilterTuning(lumbar_prior_sd_deg=10.0))
    for name in ("pelvis_tilt", "lumbar_extension", "hip_flexion_r"):
        assert followed[name] > 20.0  # measured 31.5°, 31.2°, 30.0°
        assert held[name] < 0.4 * followed[name]  # measured 8.4°, 7.0°, 9.5°


def test_the_lumbar_rhythm_tilts_the_pelvis_back_under_a_raised_leg(model: BodyModel) -> None:
    # A standing straight leg raise to 80° in the room: the pelvis tilts back by 0.23 x the thighs' angle and the
    # lumbar flexes as much (the trunk upright), as UI-PRMD s01's Vicon reference does; the Kinect's hips do not
    # show the tilt (its centres are those of the untilted pelvis with the same thighs and trunk in the room).
    rhythm = 0.23
    times = np.arange(0.0, 3.0, 1.0 / RATE)
    raise_rad = np.radians(80.0) * np.sin(np.pi * np.clip((times - 0.5) / 2.0, 0.0, 1.0)) ** 2
    tilt, lumbar, hip_r, hip_l = (
        model.index(n) for n in ("pelvis_tilt", "lumbar_extension", "hip_flexion_r", "hip_flexion_l")
    )
    truth = np.tile(model.neutral(), (times.size, 1))
    truth[:, tilt] = rhythm * raise_rad
    truth[:, lumbar] = -rhythm * raise_rad
    truth[:, hip_r] = raise_rad - truth[:, tilt]
    truth[:, hip_l] = -truth[:, tilt]
    seen = np.tile(model.neutral(), (times.size, 1))
    seen[:, hip_r] = raise_rad
    centres = np.stack([model.positions(p) for p in seen])

    def top_errors_deg(tuning: _FilterTuning) -> dict[str, float]:
        out = _run(model, tuning, times, centres)[int(1.5 * RATE)]  # the top of the raise
        return {n: float(np.degrees(abs(out.params[model.index(n)] - truth[int(1.5 * RATE), model.index(n)])))
                for n in ("pelvis_tilt", "hip_flexion_r", "hip_flexion_l")}  # fmt: skip

    neutral = top_errors_deg(_FilterTuning(lumbar_prior_sd_deg=2.0))
    with_rhythm = top_errors_deg(_FilterTuning(lumbar_prior_sd_deg=2.0, lumbar_rhythm=rhythm))
    for name in ("pelvis_tilt", "hip_flexion_r", "hip_flexion_l"):
        assert neutral[name] > 15.0  # the 18.4° tilt missed: measured 20.2°, 27.4°, 20.6°
        assert with_rhythm[name] < 0.3 * neutral[name]  # measured 0.4°, 6.2°, 1.6°


def test_the_lumbar_rhythm_needs_the_lumbar_prior() -> None:
    with pytest.raises(ValueError, match="lumbar_rhythm needs lumbar_prior_sd_deg"):
        _FilterTuning(lumbar_rhythm=0.2)


def test_a_short_first_stand_holds_the_lengths_as_the_legs_bend(model: BodyModel) -> None:
    """UI-PRMD's sit-to-stands may stand for 0.17-0.2 s before sitting, under length_learning_s: with
    length_short_stand_s the lengths learnt over that stand are held as the legs bend (and the feet planted),
    so the folding Kinect leg neither stretches the shank nor lifts the ankle; without it nothing is held yet."""
    stand = 0.2  # then the squat; its legs stay within the straight band for 0.2-0.6 s more
    times, truth = _squat(model)
    keep = times >= 1.0 - stand
    times, truth = times[keep] - times[keep][0], truth[keep]
    centres = _folding_kinect(model, truth, times)
    shank = model.n_coords + model.length_names.index("shank_r")
    bottom = int(np.argmax(truth[:, model.index("knee_angle_r")]))
    settings = {**PLANTED, "length_learning_s": 1.0}

    def run(**short: float) -> tuple[float, float]:
        """(shank error at the bottom (m), knee RMS error (deg))"""
        outputs = _run(model, FilterTuning(**settings, **short), times, centres)
        return float(abs(outputs[bottom].params[shank] - truth[0, shank])), _knee_error_deg(model, outputs, truth)

    (plain_shank, plain_knee), (short_shank, short_knee) = run(), run(length_short_stand_s=0.1)
    assert plain_shank > 0.03 and short_shank < 0.015  # measured 5.0 / 0.8 cm
    assert short_knee < 0.6 * plain_knee  # measured 8.8 / 20.6 deg
    assert run(length_short_stand_s=0.6)[0] > 0.03  # a stand shorter than it holds nothing


def test_the_short_stand_is_at_most_the_learning_window() -> None:
    with pytest.raises(ValueError, match="length_short_stand_s"):
        FilterTuning(length_learning_s=0.2, length_short_stand_s=0.3)
    with pytest.raises(ValueError, match="length_short_stand_s"):
        FilterTuning(length_short_stand_s=0.1)


def test_a_one_frame_kinect_bend_spike_does_not_set_the_knee_moving(model: BodyModel) -> None:
    # UI-PRMD hurdle step: as the thigh passes 60-90° the Kinect's bend jumps for one frame (71 -> 140 -> 95°).
    # With the full gain that jump goes into the knee's speed and carries the knee on past the data for the next
    # frames (measured: 21.7° off at worst over the 6 frames after it); angles only, it ends with the frame (6.4°).
    times = np.arange(0.0, 3.0, 1.0 / RATE)
    lift = np.sin(np.pi * np.clip((times - 0.5) / 2.0, 0.0, 1.0)) ** 2
    truth = np.tile(model.neutral(), (times.size, 1))
    knee, hip = model.index("knee_angle_r"), model.index("hip_flexion_r")
    truth[:, knee] = truth[:, hip] = np.radians(90.0) * lift
    centres = np.stack([model.positions(p) for p in truth])
    spike = int(np.searchsorted(times, 1.0))
    bent = truth[spike].copy()
    bent[knee] += np.radians(60.0)
    centres[spike, ANKLE_R] = model.positions(bent)[ANKLE_R]

    def worst_after_spike_deg(moves_motion: bool) -> float:
        tuning = FilterTuning(
            knee_angle_sd_deg=2.0,
            robust_joint_threshold=4.0,
            joint_outlier=None,
            joint_offset_m=None,
            bend_moves_motion=moves_motion,
        )
        outputs = _run(model, tuning, times, centres)
        after = range(spike + 1, spike + 7)
        return float(np.degrees(max(abs(outputs[k].params[knee] - truth[k, knee]) for k in after)))

    assert worst_after_spike_deg(True) > 15.0
    assert worst_after_spike_deg(False) < 10.0


def test_an_angles_only_bend_update_leaves_the_motion_and_keeps_p_exact() -> None:
    # The gain's motion rows are zero; P is the Joseph form of that gain (dense numpy here), symmetric; with no
    # motion rows the gain is the Kalman gain and the update is coordinate_update's.
    from kinescore.filter.hinges import angles_only_update
    from kinescore.filter.kernels import coordinates_update

    rng = np.random.default_rng(7)
    n_coords, size = 3, 11  # 3 angles, 3 velocities, 3 accelerations, 2 lengths
    root = rng.normal(size=(size, size))
    p0 = root @ root.T + size * np.eye(size)
    x0 = rng.normal(size=size)
    coordinates, values, variance = np.array([1, 2]), np.array([0.7, np.nan]), 0.05
    x, p = x0.copy(), p0.copy()
    angles_only_update(x, p, coordinates, values, variance, n_coords)
    c = 1
    gain = p0[:, c] / (p0[c, c] + variance)
    gain[n_coords : 3 * n_coords] = 0.0
    a = np.eye(size) - np.outer(gain, np.eye(size)[c])
    np.testing.assert_allclose(x, x0 + gain * (values[0] - x0[c]), atol=1e-12)
    np.testing.assert_allclose(p, a @ p0 @ a.T + variance * np.outer(gain, gain), atol=1e-10)
    np.testing.assert_array_equal(x[n_coords : 3 * n_coords], x0[n_coords : 3 * n_coords])
    np.testing.assert_allclose(p, p.T, atol=1e-12)
    x_optimal, p_optimal = x0.copy(), p0.copy()
    coordinates_update(x_optimal, p_optimal, coordinates, values, variance)
    x, p = x0.copy(), p0.copy()
    angles_only_update(x, p, coordinates, values, variance, 0)
    np.testing.assert_allclose(x, x_optimal, atol=1e-12)
    np.testing.assert_allclose(p, p_optimal, atol=1e-10)
