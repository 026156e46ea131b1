"""Every filtered frame satisfies every constraint, whatever the input (property test, seeded)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from threadpoolctl import threadpool_limits

from kinescore.filter import ConstrainedEKF, FilterTuning
from kinescore.model import BodyModel
from kinescore.sensors import TrackingState

from conftest import random_feasible_pose

TOLERANCE = 1e-9
LEFT_RIGHT = [(3, 6), (4, 7), (5, 8), (9, 12), (10, 13), (11, 14)]  # model joint-centre pairs


@pytest.fixture(autouse=True, scope="module")
def single_threaded_blas():
    # The filter's matrices are small: BLAS threads only fight over the CI's two cores.
    with threadpool_limits(1):
        yield


def adversarial_frames(model: BodyModel, seed: int, noise_m: float, attack: str, n_frames: int = 12):
    rng = np.random.default_rng(seed)
    pose = random_feasible_pose(model, rng)
    t = 0.0
    for k in range(n_frames):
        t += rng.uniform(0.005, 0.08)
        pose[3 : model.n_coords] += rng.normal(0.0, 0.05, model.n_coords - 3)
        pose[3 : model.n_coords] = np.clip(pose[3 : model.n_coords], model.lower[3:], model.upper[3:])
        centres = model.positions(pose) + rng.normal(0.0, noise_m, (15, 3))
        states = np.full(15, TrackingState.TRACKED, dtype=np.int8)
        if k >= 3:
            if attack == "swap_left_right":
                for a, b in LEFT_RIGHT:
                    centres[[a, b]] = centres[[b, a]]
            elif attack == "teleport":
                centres[rng.integers(15)] += rng.choice([-1.0, 1.0], 3)
            elif attack == "nan_rows":
                centres[rng.choice(15, rng.integers(1, 15), replace=False)] = np.nan
            elif attack == "huge":
                centres += rng.normal(0.0, 50.0, (15, 3))
            elif attack == "inferred":
                states[rng.choice(15, 6, replace=False)] = TrackingState.INFERRED
            elif attack == "blank":
                centres[:] = np.nan
        yield t, centres, states


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    seed=st.integers(0, 2**16),
    noise_m=st.sampled_from([0.0, 0.02, 0.1, 0.5]),
    attack=st.sampled_from(["none", "swap_left_right", "teleport", "nan_rows", "huge", "inferred", "blank"]),
    projection=st.sampled_from(["euclidean", "covariance"]),
)
def test_every_output_satisfies_every_constraint(model: BodyModel, seed, noise_m, attack, projection) -> None:
    cekf = ConstrainedEKF(model, FilterTuning(projection=projection, divergence_frames=4))
    seen = 0
    for t, centres, states in adversarial_frames(model, seed, noise_m, attack):
        out = cekf.step(t, centres, states)
        if out is None:
            continue
        seen += 1
        assert np.isfinite(out.params).all() and np.isfinite(out.velocities).all()
        assert out.nis is None or np.isfinite(out.nis)
        assert cekf.bounds.satisfied(cekf.x, TOLERANCE), cekf.bounds.project(cekf.x).active
        lengths = out.params[model.n_coords :]
        coords = out.params[: model.n_coords]
        assert np.all(coords >= model.lower - TOLERANCE) and np.all(coords <= model.upper + TOLERANCE)
        initial = cekf.bounds.lower[model.n_coords :] / 0.8
        assert np.all(np.abs(lengths / initial - 1.0) <= 0.2 + 1e-9)
        np.testing.assert_allclose(cekf.P, cekf.P.T, atol=1e-12 * np.abs(cekf.P).max())
    assert seen > 0


def test_active_constraints_sit_exactly_on_their_bound(model: BodyModel) -> None:
    rng = np.random.default_rng(5)
    pose = model.neutral()
    knee = model.index("knee_angle_r")
    cekf = ConstrainedEKF(model)
    hits = 0
    for k in range(40):
        pose[knee] = np.deg2rad(-40.0) if k > 5 else 0.3  # hyper-extended knee: beyond the -10° limit
        out = cekf.step(k / 30, model.positions(pose) + rng.normal(0, 0.005, (15, 3)))
        if "knee_angle_r:lower" in out.active_constraints:
            hits += 1
            assert out.params[knee] == model.lower[knee]
    assert hits > 20


def test_joint_limit_overrides_apply(model: BodyModel) -> None:
    limit = (np.deg2rad(-5.0), np.deg2rad(20.0))
    cekf = ConstrainedEKF(model, FilterTuning(joint_limits_deg={"elbow_flex_r": (-5.0, 20.0)}))
    pose = model.neutral()
    pose[model.index("elbow_flex_r")] = np.deg2rad(90.0)
    for k in range(10):
        out = cekf.step(k / 30, model.positions(pose))
    assert out.params[model.index("elbow_flex_r")] <= limit[1] + TOLERANCE
    assert "elbow_flex_r:upper" in out.active_constraints
