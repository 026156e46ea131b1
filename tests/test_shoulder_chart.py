"""The shoulder without a singularity: exponential coordinates in the filter, OpenSim angles out.

The model's kinematics with `shoulder="exp"` must be the same body as the Z-X-Y one, its Jacobian the
true derivative, and a filter on it must follow a lateral arm raise through 90° abduction, where the
Z-X-Y triple is singular.
"""

from __future__ import annotations

import numpy as np
import pytest

from kinescore.filter import ConstrainedEKF, FilterTuning
from kinescore.filter.tuning import SIGMA2_GROUPS
from kinescore.model import BodyModel
from kinescore.model.derived import DERIVED_ANGLES
from kinescore.reference.angles import derived_series

ARMS = ("arm_flex_r", "arm_add_r", "arm_rot_r", "arm_flex_l", "arm_add_l", "arm_rot_l")


@pytest.fixture(scope="module")
def exp_model() -> BodyModel:
    return BodyModel(shoulder="exp")


def _random_pose(model: BodyModel, rng: np.random.Generator) -> np.ndarray:
    params = model.neutral()
    for name in (*ARMS, "elbow_flex_r", "clavicle_elev_l", "hip_flexion_r", "knee_angle_l", "lumbar_extension"):
        i = model.index(name)
        params[i] = rng.uniform(max(model.lower[i], -2.5), min(model.upper[i], 2.5)) * 0.8
    return params


def test_the_exp_chart_is_the_same_body_with_the_true_jacobian(model: BodyModel, exp_model: BodyModel) -> None:
    rng = np.random.default_rng(3)
    for _ in range(6):
        euler = _random_pose(model, rng)
        exp = exp_model.from_reported(euler)
        np.testing.assert_allclose(exp_model.positions(exp), model.positions(euler), atol=1e-12)
        kin = exp_model.kinematics(exp)
        np.testing.assert_allclose(kin.positions, model.positions(euler), atol=1e-12)
        step = 1e-6
        numeric = np.column_stack(
            [
                (exp_model.positions(exp + step * e) - exp_model.positions(exp - step * e)).ravel() / (2 * step)
                for e in np.eye(exp_model.n_params)
            ]
        )
        np.testing.assert_allclose(kin.jacobian, numeric, atol=1e-6)
        # Back to the same orientation (the branch may differ from the one drawn: compare the arm's body).
        np.testing.assert_allclose(model.positions(exp_model.reported(exp)), model.positions(euler), atol=1e-9)


def test_reported_angles_are_on_the_anatomical_branch(model: BodyModel, exp_model: BodyModel) -> None:
    hanging = model.neutral()
    hanging[model.index("arm_add_r")] = np.radians(-10.0)
    # The far Euler twin of the same arm: (f + 180°, 180° - a, r + 180°), shifted into the limits.
    twin = hanging.copy()
    f, a, r = (model.index(n) for n in ("arm_flex_r", "arm_add_r", "arm_rot_r"))
    twin[f], twin[a], twin[r] = np.pi, np.radians(-170.0), np.pi - 2 * np.pi
    np.testing.assert_allclose(model.positions(twin), model.positions(hanging), atol=1e-12)
    reported = exp_model.reported(exp_model.from_reported(twin))
    np.testing.assert_allclose(reported[[f, a, r]], hanging[[f, a, r]], atol=1e-9)
    np.testing.assert_allclose(model.anatomical_shoulders(twin[None])[0][[f, a, r]], hanging[[f, a, r]], atol=1e-9)


def _lateral_raise(model: BodyModel) -> tuple[np.ndarray, np.ndarray]:
    """The right arm raised sideways to 150° and back in 4 s (through the Z-X-Y singularity at 90°)."""
    times = np.arange(0.0, 5.0, 1.0 / 30.0)
    phase = np.clip((times - 0.5) / 4.0, 0.0, 1.0)
    truth = np.tile(model.neutral(), (times.size, 1))
    truth[:, model.index("arm_add_r")] = -np.radians(5.0 + 145.0 * np.sin(np.pi * phase))
    truth[:, model.index("elbow_flex_r")] = np.radians(10.0)
    return times, truth


def test_a_lateral_raise_through_90_degrees_is_followed(model: BodyModel) -> None:
    times, truth = _lateral_raise(model)
    rng = np.random.default_rng(5)
    centres = np.stack([model.positions(p) for p in truth]) + rng.normal(0.0, 0.005, (times.size, 15, 3))
    sigma2 = {group: 1e3 for group in SIGMA2_GROUPS} | {"shoulder_rotation": 1e-3}
    sources, elevation = DERIVED_ANGLES["shoulder_elevation_r"]
    true_elevation = np.degrees([elevation(*(p[model.index(s)] for s in sources)) for p in truth])
    errors, jumps = {}, {}
    for chart in ("euler", "exp"):
        ekf = ConstrainedEKF(model, FilterTuning(sigma2=sigma2, shoulder=chart))
        params = np.array([ekf.step(t, c).params for t, c in zip(times, centres, strict=True)])
        estimate = np.degrees(derived_series(params, model.coordinate_names, "shoulder_elevation_r"))
        errors[chart] = float(np.sqrt(np.mean((estimate - true_elevation) ** 2)))
        jumps[chart] = float(np.abs(np.diff(estimate)).max())
    assert errors["exp"] < 3.0, errors
    # The elevation never jumps between frames (the arm moves ≤ 2° per frame here).
    assert jumps["exp"] < 6.0, jumps
    assert errors["exp"] <= errors["euler"], errors


def test_smoothed_outputs_of_the_exp_chart_are_reported_angles(model: BodyModel) -> None:
    times, truth = _lateral_raise(model)
    centres = np.stack([model.positions(p) for p in truth])
    ekf = ConstrainedEKF(model, FilterTuning(shoulder="exp"), keep_history=True)
    outputs = [ekf.step(t, c) for t, c in zip(times, centres, strict=True)]
    smoothed = ekf.smoothed(outputs)
    wrist = 5  # WristRight
    # Read as Z-X-Y angles by the caller's model, the smoothed arm is where the person's is (the
    # exponential coordinates themselves, read that way, would put a raised arm far off).
    for k in range(0, times.size, 10):
        assert np.isfinite(smoothed[k].params).all()
        np.testing.assert_allclose(model.positions(smoothed[k].params)[wrist], centres[k, wrist], atol=0.04)


def test_filters_and_sessions_share_one_model_per_variant_and_chart() -> None:
    from kinescore.session import Session

    model = BodyModel.shared("lumbar3")
    filters = [ConstrainedEKF(model, FilterTuning(shoulder="exp")) for _ in range(2)]
    assert filters[0].kin is filters[1].kin is BodyModel.shared("lumbar3", "exp")
    assert ConstrainedEKF(model, FilterTuning()).kin is model
    sessions = [Session("deep_squat") for _ in range(2)]
    variant = sessions[0].profile.tuning.model_variant
    assert sessions[0].model is sessions[1].model is BodyModel.shared(variant)
    assert sessions[0].filter.kin is sessions[1].filter.kin


# --- the shoulder girdle's rhythm prior (kinescore.filter.girdle) ------------------------------------


def test_elevation_and_its_gradient_are_the_same_in_both_charts(model: BodyModel, exp_model: BodyModel) -> None:
    from kinescore.model.shoulder import elevation_and_gradient
    from kinescore.model.tree import arm_triple

    rng = np.random.default_rng(11)
    for _ in range(8):
        euler = _random_pose(model, rng)
        exp = exp_model.from_reported(euler)
        for side in ("r", "l"):
            triple, signs = arm_triple(model, side)
            # The girdle prior's elevation is the glenohumeral one: the reported (humerothoracic)
            # shoulder_elevation with the clavicle at zero.
            girdle_free = euler.copy()
            girdle_free[model.index(f"clavicle_elev_{side}")] = 0.0
            expected = derived_series(girdle_free[None, :], model.coordinate_names, f"shoulder_elevation_{side}")[0]
            for params, spherical in ((euler, False), (exp, True)):  # the same parameter layout
                elevation, gradient = elevation_and_gradient(params[triple], np.asarray(signs, float), spherical)
                assert abs(elevation - expected) < 1e-9
                for k in range(3):  # the gradient is the derivative of the elevation
                    step = np.zeros(3)
                    step[k] = 1e-5
                    ahead, _ = elevation_and_gradient(params[triple] + step, np.asarray(signs, float), spherical)
                    behind, _ = elevation_and_gradient(params[triple] - step, np.asarray(signs, float), spherical)
                    assert abs((ahead - behind) / 2e-5 - gradient[k]) < 1e-5


def test_the_rhythm_update_is_the_kalman_update_of_one_scalar_measurement() -> None:
    from kinescore.filter.kernels import scalar_update

    rng = np.random.default_rng(5)
    n = 12
    a = rng.normal(size=(n, n))
    p = a @ a.T + n * np.eye(n)
    x = rng.normal(size=n)
    index = np.array([2, 5, 6, 7])
    row = np.array([1.0, -0.3, 0.2, 0.0])
    h = np.zeros(n)
    h[index] = row
    residual, variance = 0.4, 0.01
    s = h @ p @ h + variance
    gain = p @ h / s
    x_expected, p_expected = x + gain * residual, p - np.outer(gain, gain) * s
    scalar_update(x, p, index, row, residual, variance)
    np.testing.assert_allclose(x, x_expected, atol=1e-12)
    np.testing.assert_allclose(p, p_expected, atol=1e-12)
    assert np.array_equal(p, p.T)


def test_the_clavicle_no_longer_takes_up_a_real_abduction(model: BodyModel) -> None:
    """UI-PRMD m07_s01_e01 (tests/data/uiprmd), the profile before and after issue 11's girdle prior: without
    it the clavicle runs to 43° (the Vicon clavicle: -15° to -6°) and the elevation peaks at 121° (Vicon 147°);
    with it (docs/filter.md, 'The shoulder girdle') the clavicle peaks at 13° and the elevation at 148°."""
    from pathlib import Path

    from kinescore.exercise import load_profile
    from kinescore.filter.run import filter_measurements
    from kinescore.filter.tuning import MeasurementNoise
    from kinescore.sensors import read_recording
    from kinescore.sensors.mapping import recording_measurement

    path = Path(__file__).parent / "data/uiprmd/Segmented Movements/Kinect/Positions/m07_s01_e01_positions.txt.gz"
    times, centres, states = recording_measurement(read_recording(path, format="uiprmd").frames)
    shipped = load_profile("shoulder_abduction").tuning
    assert shipped.clavicle_rhythm is not None
    clavicle, elevation = model.index("clavicle_elev_r"), "shoulder_elevation_r"
    peaks = {}
    # The profile before issue 11's girdle change: Euler state, no prior, the paper's R, no robust update.
    before = shipped.model_copy(
        update={"clavicle_rhythm": None, "shoulder": "euler", "r": MeasurementNoise(), "robust_joint_threshold": 0.0}
    )
    for name, tuning in (("off", before), ("on", shipped)):
        params = filter_measurements(model, tuning, times, centres, states)
        glenohumeral = params.copy()  # the arm relative to the girdle: the reported elevation less the clavicle's
        glenohumeral[:, clavicle] = 0.0
        arm = derived_series(glenohumeral, model.coordinate_names, elevation)
        peaks[name] = (np.degrees(np.nanmax(params[:, clavicle])), np.degrees(np.nanmax(arm)))
    assert peaks["off"][0] > 30.0  # the failure this prior is for
    assert peaks["on"][0] < 20.0
    assert peaks["on"][1] > peaks["off"][1] + 20.0  # the elevation the clavicle took is the arm's again


def test_the_axial_rotation_error_is_the_turn_about_the_humerus_on_any_euler_split(model: BodyModel) -> None:
    from kinescore.model.shoulder import axial_rotation_error, rotation_from_euler
    from kinescore.model.tree import arm_triple

    for side in ("r", "l"):
        signs = np.asarray(arm_triple(model, side)[1], dtype=float)
        # Arm hanging: the difference of the rotation angles.
        hanging = np.radians([[5.0, 3.0, 10.0]])
        turned = hanging + np.radians([[0.0, 0.0, 25.0]])
        assert np.degrees(axial_rotation_error(turned, hanging, signs))[0] == pytest.approx(25.0, abs=1e-9)
        # Abducted 90° (adduction -90°): flexion and rotation turn the humerus about the same axis. Two
        # splits of one rotation differ by 40° in each angle and by nothing in the rotation.
        abducted = np.radians([[30.0, -90.0, -20.0]])
        found = [
            np.radians([[30.0 + d, -90.0, -20.0 + s * d]])
            for d in (40.0,)
            for s in (-1.0, 1.0)
            if np.allclose(rotation_from_euler(np.radians([30.0 + d, -90.0, -20.0 + s * d]), signs),
                           rotation_from_euler(abducted[0], signs))
        ]  # fmt: skip
        assert len(found) == 1, side
        assert abs(axial_rotation_error(found[0], abducted, signs)[0]) < 1e-9
        # The other Euler branch of the same rotation: no error either; a real 15° turn is 15°.
        twin = np.radians([[30.0 + 180.0, 180.0 - 60.0, -20.0 + 180.0]])
        assert abs(axial_rotation_error(twin, np.radians([[30.0, 60.0, -20.0]]), signs)[0]) < 1e-9
        off = np.radians([[30.0, -90.0, -5.0]])
        assert abs(np.degrees(axial_rotation_error(off, abducted, signs))[0]) == pytest.approx(15.0, abs=1e-6)
    assert np.isnan(axial_rotation_error(np.full((1, 3), np.nan), hanging, signs)[0])


def test_evaluate_scores_arm_rot_by_the_rotation_for_every_method(model: BodyModel) -> None:
    from types import SimpleNamespace

    from kinescore.evaluation.uiprmd import _axially_scored, _one_euro_runs
    from kinescore.model.tree import arm_triple

    triple = arm_triple(model, "r")[0]
    n = 40
    reference = np.tile(model.neutral(), (n, 1))
    reference[:, triple] = np.radians([40.0, -88.0, -30.0])  # abducted: the split is ill-conditioned
    trial = SimpleNamespace(reference_params=reference, times=np.arange(n) / 30.0)
    # The same arm split otherwise (flexion and rotation 25° apart, the same turn about the humerus axis
    # to 0.1°), plus a real 10° axial turn from frame 20 on.
    estimate = reference.copy()
    estimate[:, triple] = np.radians([65.0, -88.0, -5.0])
    estimate[20:, triple[2]] += np.radians(10.0)
    scored = np.degrees(_axially_scored(estimate, trial, model, "arm_rot_r") - reference[:, triple[2]])
    euler = np.degrees(estimate[:, triple[2]] - reference[:, triple[2]])
    assert np.all(np.abs(euler[:20]) > 20.0) and np.all(np.abs(scored[:20]) < 1.5)
    assert np.allclose(scored[20:] - scored[:20].mean(), 10.0, atol=0.5)
    # The One-Euro baseline filters the geometric shoulder's three angles, then is scored the same way.
    geometric = [{"arm_rot_r": estimate[:, triple[2]]}]
    smoothed = _one_euro_runs(
        geometric, [trial], {"min_cutoff_hz": 1.0, "beta": 0.0, "d_cutoff_hz": 1.0}, model, [estimate]
    )
    offset = np.degrees(smoothed[0]["arm_rot_r"] - reference[:, triple[2]])
    assert np.all(np.abs(offset[:20]) < 1.5)
