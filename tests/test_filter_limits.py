"""Behaviour at the joint limits and when the estimate is lost: it comes back with the real joint."""

from __future__ import annotations

import numpy as np

from kinescore.filter import ConstrainedEKF, FilterTuning
from kinescore.model import BodyModel


def _knee_through_limit(model: BodyModel) -> tuple[np.ndarray, np.ndarray]:
    """A knee that flexes 40° past its upper limit, then straightens; measurements are exact."""
    times = np.arange(0, 3.0, 1 / 30)
    knee = model.index("knee_angle_l")
    peak = model.upper[knee] + np.radians(40)
    angle = np.where(times < 1.5, peak * np.sin(np.pi * times / 3.0) ** 2 * 2, 0.0)
    angle = np.minimum(angle, peak)
    angle[times >= 1.5] = peak * np.clip(1.0 - (times[times >= 1.5] - 1.5) / 0.5, 0.0, 1.0)
    truth = np.tile(model.neutral(), (len(times), 1))
    truth[:, knee] = angle
    return times, truth


def test_a_joint_held_at_its_limit_comes_back_with_the_real_joint(model: BodyModel) -> None:
    times, truth = _knee_through_limit(model)
    knee = model.index("knee_angle_l")
    ekf = ConstrainedEKF(model, FilterTuning())
    estimate = []
    for t, params in zip(times, truth, strict=True):
        out = ekf.step(t, model.positions(params))
        estimate.append(out.params[knee])
        # Velocity and acceleration never point out of the range while the angle sits on its bound.
        if np.isclose(out.params[knee], model.upper[knee]):
            assert ekf.x[model.n_coords + knee] <= 0.0 and ekf.x[2 * model.n_coords + knee] <= 0.0
    estimate = np.array(estimate)
    assert estimate.max() <= model.upper[knee] + 1e-9
    back = times >= 2.3  # the real knee has been straight for 0.3 s
    assert np.degrees(np.abs(estimate[back] - truth[back, knee])).max() < 3.0


def test_an_estimate_caught_in_a_wrong_configuration_restarts(model: BodyModel) -> None:
    times = np.arange(0, 2.0, 1 / 30)
    ekf = ConstrainedEKF(model, FilterTuning())
    straight = model.neutral()
    # The filter believes the left knee bent 100°, with full confidence, while it is straight.
    ekf.step(0.0, model.positions(straight))
    ekf.x[model.index("knee_angle_l")] = np.radians(100)
    ekf.P *= 1e-6
    reasons = [ekf.step(t, model.positions(straight)).reinitialised for t in times[1:]]
    restarts = [r for r in reasons if r]
    assert restarts and "m off" in restarts[0]
    assert abs(ekf.x[model.index("knee_angle_l")]) < np.radians(3)


def test_the_start_fit_keeps_a_profiles_widened_limit(model: BodyModel) -> None:
    # A clavicle 25° down (UI-PRMD m08 s02's Kinect reads ~-26° with the arm at the side) and a profile whose lower
    # limit is -35°: the one-frame start fit must take the filter's limits, not stop on the model's -15°.
    clavicle = model.index("clavicle_elev_r")
    pose = model.neutral()
    pose[clavicle] = np.radians(-25.0)
    assert pose[clavicle] < model.lower[clavicle] - np.radians(5.0)
    centres = model.positions(pose)
    for lower_deg, expected_deg in ((-35.0, -25.0), (None, np.degrees(model.lower[clavicle]))):
        limits = {} if lower_deg is None else {"clavicle_elev_r": (lower_deg, 45.0)}
        ekf = ConstrainedEKF(model, FilterTuning(joint_limits_deg=limits))
        out = ekf.step(0.0, centres)
        assert out.reinitialised is not None
        assert abs(np.degrees(out.params[clavicle]) - expected_deg) < 1.0, (limits, np.degrees(out.params[clavicle]))
