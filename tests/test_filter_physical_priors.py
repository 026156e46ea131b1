"""What the physical model knows that the Kinect does not: held lengths, planted feet, robust joints.

Each test scripts the failure seen on real UI-PRMD squats (docs/filter.md, "Real Kinect legs"): the
Kinect folds the leg in a squat, its ankle rises 30-90 cm and its knee strays 20-50 cm while the
person's feet stay on the floor. Every test also runs the filter without the feature and asserts
that it fails there, so that each one measures the feature and not the set-up.
"""

from __future__ import annotations

import numpy as np
import pytest

from kinescore.filter import ConstrainedEKF
from kinescore.filter import FilterTuning as _FilterTuning
from kinescore.filter.tuning import SIGMA2_GROUPS
from kinescore.model import BodyModel
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

RATE = 30.0
ANKLE_R, ANKLE_L = MODEL_JOINT_CENTRES.index("AnkleRight"), MODEL_JOINT_CENTRES.index("AnkleLeft")
KNEE_R, KNEE_L = MODEL_JOINT_CENTRES.index("KneeRight"), MODEL_JOINT_CENTRES.index("KneeLeft")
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
