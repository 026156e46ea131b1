"""The CEKF's core: filterpy oracle, the restricted gain, measurements as they come, re-initialisation."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter
from scipy.linalg import cho_factor
from threadpoolctl import threadpool_limits

from kinescore.filter import Bounds, ConstrainedEKF, FilterTuning, FrameOrderError, restricted_gain
from kinescore.model import BodyModel
from kinescore.sensors import TrackingState

from conftest import synthetic_session

WIDE = 1e3


@pytest.fixture(autouse=True, scope="module")
def single_threaded_blas():
    # The filter's matrices are small: BLAS threads only fight over the CI's two cores.
    with threadpool_limits(1):
        yield


def wide_tuning(model: BodyModel) -> FilterTuning:
    """Bounds so wide that no constraint is ever active: the CEKF is then a plain EKF."""
    return FilterTuning(
        joint_limits_deg={  # the joint angles' (the pelvis position keeps its ±10 m, never reached)
            name: (-np.degrees(WIDE), np.degrees(WIDE))
            for name, rotation in zip(model.coordinate_names, model.rotation_mask, strict=True)
            if rotation
        },
        length_bound_fraction=0.99,
        divergence_frames=10**6,
    )


def crossed_limits_tuning(model: BodyModel, session) -> FilterTuning:
    """The knees' and the right elbow's upper limits at the middle of the session's own range of them: the
    restricted gain is then active on most frames whatever the start fit (the default limits were reached
    only through a start whose lengths sat on their bounds)."""
    _, truth, _ = session
    joints = ("knee_angle_r", "knee_angle_l", "elbow_flex_r")
    return FilterTuning(
        joint_limits_deg={name: (-10.0, float(np.degrees(np.median(truth[:, model.index(name)])))) for name in joints}
    )


def assert_spd(p: np.ndarray) -> None:
    assert np.allclose(p, p.T, rtol=0.0, atol=1e-12 * np.abs(p).max())
    cho_factor(0.5 * (p + p.T))  # raises if not positive definite


@pytest.fixture(scope="module")
def session(model: BodyModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return synthetic_session(model, 120, seed=3, noise_m=0.01)


@pytest.mark.parametrize("missing", [(), (4, 11)])
def test_one_step_equals_filterpy_when_no_constraint_is_active(model: BodyModel, session, missing) -> None:
    times, _, centres = session
    cekf = ConstrainedEKF(model, wide_tuning(model))
    for t, z in zip(times[:20], centres[:20], strict=True):
        cekf.step(t, z)
    x0, p0 = cekf.x.copy(), cekf.P.copy()
    z = centres[20].copy()
    z[list(missing)] = np.nan
    usable = np.isfinite(z).all(axis=1)
    dt = times[20] - times[19]

    out = cekf.step(times[20], z)
    assert out.active_constraints == ()

    ekf = ExtendedKalmanFilter(dim_x=cekf.n_state, dim_z=3 * int(usable.sum()))
    ekf.x, ekf.P = x0, p0
    ekf.F, ekf.Q = cekf.transition_matrix(dt), cekf.process_noise_matrix(dt)
    ekf.predict()
    r = cekf.measurement_covariance(usable, np.zeros(15, dtype=bool))
    ekf.update(
        z[usable].ravel(),
        lambda x: cekf.measurement_jacobian(x, usable),
        lambda x: cekf.measurement_function(x, usable),
        R=r,
    )
    np.testing.assert_allclose(cekf.x, ekf.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cekf.P, ekf.P, rtol=0, atol=1e-9)
    assert out.n_used == int(usable.sum())


def frames_with_gaps(session, seed: int = 5):
    """The session's frames with two centres missing and two inferred at random in each: (t, centres, states)."""
    times, _, centres = session
    rng = np.random.default_rng(seed)
    for t, z in zip(times, centres, strict=True):
        z = z.copy()
        z[rng.choice(15, 2, replace=False)] = np.nan
        states = np.full(15, int(TrackingState.TRACKED))
        states[rng.choice(15, 2, replace=False)] = int(TrackingState.INFERRED)
        yield t, z, states


def test_covariance_stays_exactly_symmetric_through_constraints_and_missing_joints(model: BodyModel, session) -> None:
    # The prediction reads P's upper blocks and mirrors them (kernels.predict): every other writer of P,
    # the update and the restricted-gain term included, must hand it on exactly symmetric.
    cekf = ConstrainedEKF(model, crossed_limits_tuning(model, session))
    active = 0
    for t, z, states in frames_with_gaps(session):
        out = cekf.step(t, z, states)
        active += bool(out and out.active_constraints)
        assert np.array_equal(cekf.P, cekf.P.T)
    assert active > 10  # the restricted gain was exercised


def test_clamps_in_the_prediction_and_update_calls_equal_the_calls_one_by_one(model: BodyModel, session) -> None:
    # kernels.predict_clamped / update_clamped (no prior in between) against predict, update, clamp and the
    # restricted-gain term called one by one (the path of a profile with priors): the same bits.
    tuning = crossed_limits_tuning(model, session)
    fused, separate = ConstrainedEKF(model, tuning), ConstrainedEKF(model, tuning)
    separate._clamp_with_predict = separate._clamp_with_update = False
    active = 0
    for t, z, states in frames_with_gaps(session):
        a, b = fused.step(t, z, states), separate.step(t, z, states)
        assert (a is None) == (b is None)
        if a is not None and b is not None:
            assert a.active_constraints == b.active_constraints and a.nis == b.nis
            active += bool(a.active_constraints)
        assert np.array_equal(fused.x, separate.x) and np.array_equal(fused.P, separate.P)
    assert active > 10  # both clamps and the restricted gain were exercised


def test_the_update_factors_s_and_solves_with_its_factor_as_numpy_does() -> None:
    # kernels.cholesky_upper leaves Lᵀ in the upper triangle (LAPACK's 'L' factor read column-major) and
    # solve_lower solves with that L: the update's W = L⁻¹ J and its forward substitution rely on both.
    from kinescore.filter import kernels

    rng = np.random.default_rng(3)
    j = rng.standard_normal((45, 39))
    factor = rng.standard_normal((45, 60))
    s = factor @ factor.T / 60 + 0.01 * np.eye(45)
    work = s.copy()
    assert kernels.cholesky_upper(work)
    lower = np.triu(work).T
    np.testing.assert_allclose(lower, np.linalg.cholesky(s), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.tril(work, -1), np.tril(s, -1))  # the other triangle untouched
    w = j.copy()
    kernels.solve_lower(work, w)
    np.testing.assert_allclose(lower @ w, j, rtol=0, atol=1e-10)
    indefinite = s - 2.0 * np.eye(45) * np.linalg.eigvalsh(s).max()
    assert not kernels.cholesky_upper(indefinite.copy())


def test_innovation_covariance_not_positive_definite_resets_the_uncertainty_only(model: BodyModel, session) -> None:
    times, _, centres = session
    cekf = ConstrainedEKF(model)
    for t, z in zip(times[:5], centres[:5], strict=True):
        cekf.step(t, z)
    x_before = cekf.x.copy()
    cekf.P = -np.eye(cekf.n_state)  # S = H P Hᵀ + R is then indefinite: LAPACK's Cholesky must refuse it
    out = cekf.step(times[5], centres[5])
    assert out.reinitialised == "covariance reset (not positive definite)"
    np.testing.assert_array_equal(cekf.P, np.eye(cekf.n_state) * cekf.tuning.p0_scale)
    assert np.isfinite(cekf.x).all() and not np.array_equal(cekf.x, x_before)  # the prediction stands


def test_restricted_gain_lands_on_the_constraint_and_the_printed_eq5_does_not() -> None:
    rng = np.random.default_rng(7)
    n, m = 6, 4
    b = rng.normal(size=(n, n))
    p_prior = b @ b.T + np.eye(n)
    h = rng.normal(size=(m, n))
    s = h @ p_prior @ h.T + 0.1 * np.eye(m)
    factor = cho_factor(s)
    gain = np.linalg.solve(s, h @ p_prior).T
    x_prior = np.zeros(n)
    v = rng.normal(size=m)
    x_tilde = x_prior + gain @ v
    # Bound component 0 just inside the prior and well inside the unconstrained update's reach.
    bound = 0.5 * x_tilde[0]
    lower, upper = (-10.0, bound) if x_tilde[0] > 0 else (bound, 10.0)
    bounds = Bounds(np.array([0]), np.array([lower]), np.array([upper]), ("q0",), n)
    projection = bounds.project(x_tilde)
    assert projection.active == (("q0:upper",) if x_tilde[0] > 0 else ("q0:lower",))

    k_r = restricted_gain(gain, v, factor, projection.correction)
    x_hat = x_prior + k_r @ v
    np.testing.assert_allclose(x_hat, projection.state, atol=1e-12)
    assert x_hat[0] == pytest.approx(bound, abs=1e-12)
    np.testing.assert_allclose(x_hat[1:], x_tilde[1:], atol=1e-12)  # W = I: only the bounded component moves

    # Eq. 5 as printed uses C X̂⁻ − d: it misses the C K v term and does not reach the bound.
    c = np.zeros((1, n))
    c[0, 0] = 1.0
    s_inv_v = np.linalg.solve(s, v)
    printed = gain - c.T @ (c @ x_prior - bound)[:, None] @ s_inv_v[None, :] / (v @ s_inv_v)
    assert abs((x_prior + printed @ v)[0] - bound) > 1e-3

    # Joseph form of K^R = optimal posterior + δδᵀ / (vᵀS⁻¹v): what the filter uses.
    r = 0.1 * np.eye(m)
    i_kh = np.eye(n) - k_r @ h
    joseph = i_kh @ p_prior @ i_kh.T + k_r @ r @ k_r.T
    p_opt = p_prior - gain @ s @ gain.T
    delta = projection.correction
    np.testing.assert_allclose(joseph, p_opt + np.outer(delta, delta) / (v @ s_inv_v), atol=1e-10)


def test_frames_out_of_order_are_rejected_and_leave_the_state_alone(model: BodyModel, session) -> None:
    times, _, centres = session
    cekf = ConstrainedEKF(model)
    for t, z in zip(times[:5], centres[:5], strict=True):
        cekf.step(t, z)
    x, p, t_last = cekf.x.copy(), cekf.P.copy(), cekf.t
    for bad_t in (times[4], times[4] - 0.01):  # zero and negative Δt
        with pytest.raises(FrameOrderError, match="not after the previous frame"):
            cekf.step(bad_t, centres[5])
    np.testing.assert_array_equal(cekf.x, x)
    np.testing.assert_array_equal(cekf.P, p)
    assert cekf.t == t_last
    assert cekf.step(times[5], centres[5]) is not None


def test_missing_rows_pure_prediction_and_inferred_joints(model: BodyModel, session) -> None:
    times, _, centres = session
    cekf = ConstrainedEKF(model)
    assert cekf.step(times[0], np.full((15, 3), np.nan)) is None  # nothing to start from
    for t, z in zip(times[1:10], centres[1:10], strict=True):
        cekf.step(t, z)
    z = centres[10].copy()
    z[[2, 5, 8]] = np.nan
    out = cekf.step(times[10], z)
    assert out.n_used == 12 and not out.predicted_only and out.nis is not None

    p_before = cekf.P.copy()
    out = cekf.step(times[11], np.full((15, 3), np.nan))
    assert out.predicted_only and out.n_used == 0 and out.nis is None
    assert np.isfinite(out.params).all() and np.isfinite(out.velocities).all()
    assert np.trace(cekf.P) > np.trace(p_before)  # uncertainty grows without a measurement

    states = np.full(15, TrackingState.TRACKED)
    states[3] = TrackingState.NOT_TRACKED
    states[4] = TrackingState.INFERRED
    out = cekf.step(times[12], centres[12], states)
    assert out.n_used == 14
    usable = states != TrackingState.NOT_TRACKED
    r = cekf.measurement_noise(usable, states == TrackingState.INFERRED).reshape(-1, 3)
    np.testing.assert_allclose(r[3], 4.0 * r[0])  # row 3 of the used rows is centre 4, inferred
    assert out.n_inferred == 1

    z = centres[13].copy()
    z[6, 1] = np.nan  # one coordinate missing: the whole centre is unusable, tracked or not
    out = cekf.step(times[13], z, np.full(15, TrackingState.INFERRED))
    assert (out.n_used, out.n_inferred) == (14, 14)
    with pytest.raises(ValueError, match="15 tracking states"):
        cekf.step(times[14], centres[14], np.full(14, TrackingState.TRACKED))
    assert cekf.t == times[13]  # the bad frame left the state alone


def test_dropout_reinitialises_keeping_lengths_and_their_bounds(model: BodyModel, session) -> None:
    times, _, centres = session
    cekf = ConstrainedEKF(model)
    for t, z in zip(times[:30], centres[:30], strict=True):
        cekf.step(t, z)
    lengths, bounds = cekf.params[model.n_coords :], cekf.bounds
    out = cekf.step(times[29] + 2.5, centres[30])
    assert out.reinitialised is not None and out.reinitialised.startswith("dropout of 2.50 s")
    np.testing.assert_allclose(out.params[model.n_coords :], lengths)
    np.testing.assert_array_equal(cekf.bounds.lower, bounds.lower)
    assert np.all(out.velocities == 0.0)


def test_a_person_swap_is_detected_by_nis_and_reinitialises(model: BodyModel, session) -> None:
    times, _, centres = session
    tuning = FilterTuning(divergence_frames=3)
    cekf = ConstrainedEKF(model, tuning)
    for t, z in zip(times[:40], centres[:40], strict=True):
        assert cekf.step(t, z).reinitialised in (None, "initial one-frame fit")
    other = BodyModel().neutral(1.55)
    other[model.index("pelvis_tz")] = 0.6
    other[model.index("arm_add_r")] = -1.2
    reasons = [cekf.step(t, model.positions(other)).reinitialised for t in times[40:50]]
    hits = [r for r in reasons if r]
    assert len(hits) >= 1 and hits[0].startswith("divergence: NIS")
    assert reasons.index(hits[0]) <= 5


def test_covariance_stays_symmetric_positive_definite_over_a_long_run(model: BodyModel) -> None:
    times, _, centres = synthetic_session(model, 400, seed=11, noise_m=0.02)
    cekf = ConstrainedEKF(model)
    for k, (t, z) in enumerate(zip(times, centres, strict=True)):
        out = cekf.step(t, z)
        assert np.isfinite(out.params).all()
        if k % 50 == 49:
            assert_spd(cekf.P)
    # Lengths have no process noise: their variance only shrinks.
    length_var = np.diagonal(cekf.P)[3 * model.n_coords :]
    assert np.all(length_var < 1e-2)


def test_a_ball_joint_on_its_far_euler_branch_is_moved_to_the_anatomical_one(model: BodyModel) -> None:
    rng = np.random.default_rng(12)
    pose = model.neutral()
    pose[model.index("elbow_flex_r")] = 0.8
    cekf = ConstrainedEKF(model)
    cekf.step(0.0, model.positions(pose))
    a, b, c = (model.index(n) for n in ("arm_flex_r", "arm_add_r", "arm_rot_r"))
    near = cekf.x.copy()
    far = near.copy()
    far[a], far[b], far[c] = near[a] + np.pi, np.pi - near[b], near[c] + np.pi  # the same joint centres
    far[model.n_coords + b] = 0.3  # a velocity on the middle angle
    b_cov = rng.normal(size=(cekf.n_state, cekf.n_state))
    cov = b_cov @ b_cov.T / cekf.n_state + np.eye(cekf.n_state)
    cekf.set_state(0.0, far, cov)
    positions = model.positions(cekf.params)
    assert cekf._prefer_anatomical_branches()
    np.testing.assert_allclose(cekf.x[[a, b, c]], near[[a, b, c]], atol=1e-9)
    assert cekf.x[model.n_coords + b] == -0.3  # θ_b -> π − θ_b flips its velocity
    np.testing.assert_allclose(model.positions(cekf.params), positions, atol=1e-12)
    assert_spd(cekf.P)
    assert not cekf._prefer_anatomical_branches()  # already anatomical: nothing moves


def _numpy_anatomical_branches(x: np.ndarray, p: np.ndarray, ball_joints: np.ndarray, bounds: Bounds, n: int) -> bool:
    """The numpy formulation that kernels.anatomical_branches replaced (the reference)."""
    current = x[ball_joints]
    if np.abs(current).max() <= 0.5 * np.pi:
        return False
    twin = current + np.array([np.pi, 0.0, np.pi])
    twin[:, 1] = np.pi - current[:, 1]
    lo, hi = bounds.lower_full[ball_joints], bounds.upper_full[ball_joints]
    shifted = twin[None] + 2.0 * np.pi * np.array([-1.0, 0.0, 1.0])[:, None, None]
    inside = (shifted >= lo) & (shifted <= hi)
    best = np.where(inside, np.abs(shifted), np.inf).argmin(axis=0)[None]
    twin = np.take_along_axis(shifted, best, axis=0)[0]
    feasible = np.take_along_axis(inside, best, axis=0)[0].all(axis=1)
    better = feasible & ((twin**2).sum(axis=1) + 0.25 < (current**2).sum(axis=1))
    if not better.any():
        return False
    joints = ball_joints[better]
    x[joints] = twin[better]
    middle = joints[:, 1]
    x[n + middle] *= -1.0
    x[2 * n + middle] *= -1.0
    signs = np.concatenate([middle, n + middle, 2 * n + middle])
    p[signs, :] *= -1.0
    p[:, signs] *= -1.0
    return True


def test_the_compiled_branch_choice_equals_the_numpy_formulation_bit_for_bit(model: BodyModel) -> None:
    from kinescore.filter.restarts import prefer_anatomical_branches

    rng = np.random.default_rng(5)
    cekf = ConstrainedEKF(model)
    joints, moved = cekf._ball_joints, 0
    for _ in range(300):
        x = rng.normal(scale=0.3, size=cekf.n_state)
        x[joints] = rng.uniform(-1.2 * np.pi, 1.2 * np.pi, size=joints.shape)  # some far, some outside the limits
        b_cov = rng.normal(size=(cekf.n_state, cekf.n_state))
        p = b_cov @ b_cov.T
        x_ref, p_ref = x.copy(), p.copy()
        expected = _numpy_anatomical_branches(x_ref, p_ref, joints, cekf.bounds, model.n_coords)
        assert prefer_anatomical_branches(x, p, joints, cekf.bounds, model.n_coords) == expected
        assert np.array_equal(x, x_ref) and np.array_equal(p, p_ref)
        moved += expected
    assert 30 < moved < 270  # both outcomes exercised


def test_a_real_kinect_recording_is_filtered_without_spurious_restarts(model: BodyModel) -> None:
    from pathlib import Path

    from kinescore.filter.run import filter_frames
    from kinescore.sensors import model_measurement, read_recording

    # KERAAL sample (tests/data/SOURCE.md): 6 s of a real Kinect v2 skeleton.
    recording = read_recording(Path(__file__).parent / "data" / "sensors" / "G3-Kinect-ELK-P1T1-Unknown-C-0.txt")
    run = filter_frames(recording.frames, model)
    assert len(run.outputs) == len(recording.frames)
    # The arms go overhead fast here and the estimate loses the right wrist twice (tens of cm for a
    # quarter of a second): it restarts then, and only then — never on the Kinect's ordinary errors.
    restarts = [o.reinitialised for o in run.outputs if o.reinitialised]
    assert restarts[0] == "initial one-frame fit" and len(restarts) <= 3
    assert all(reason.startswith("divergence") for reason in restarts[1:])
    residual = np.array(
        [
            np.linalg.norm(model.positions(o.params) - model_measurement(f.positions, f.tracking)[0], axis=1)
            for o, f in zip(run.outputs, recording.frames, strict=True)
        ]
    )
    assert np.median(residual) < 0.03 and np.percentile(residual, 95) < 0.12
    assert all(np.isfinite(o.params).all() and np.isfinite(o.nis) for o in run.outputs[1:])
    lengths = run.outputs[-1].params[model.n_coords :]
    assert np.all((lengths > 0.03) & (lengths < 0.7))


# In a fresh process: warm_up, then sessions of every shipped profile; no compiled function may gain a
# signature afterwards (a kernel compiled or loaded from numba's cache on a live worker's frame thread).
WARM_UP_COVERS = """
import numba
from kinescore.filter.cekf import warm_up
warm_up()
from kinescore.exercise import builtin_ids
from kinescore.filter import girdle, hinges, kernels, legs, occlusion
from kinescore.model import body, shoulder
from kinescore.session import Session
from kinescore.transport.sensor import scripted_frames
def compiled():
    return {f"{m.__name__}.{n}": len(d.signatures) for m in (kernels, occlusion, hinges, legs, girdle, shoulder, body)
            for n, d in vars(m).items() if isinstance(d, numba.core.registry.CPUDispatcher)}
before = compiled()
scripts = [scripted_frames(s, reps=1, seed=0)[:45] for s in ("deep_squat", "shoulder_abduction")]
for profile in builtin_ids():
    for frames in scripts:
        session = Session(profile)
        for frame in frames:
            session.push(frame)
print(sorted(name for name, n in compiled().items() if n != before.get(name)))
"""


def test_warm_up_compiles_every_kernel_a_shipped_profile_steps_with() -> None:
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", WARM_UP_COVERS], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "[]"  # the functions first compiled (or loaded) only after warm_up
