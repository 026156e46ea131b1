"""The Pinocchio whole-body model: layout, kinematics, Jacobian, geometric angles, one-frame fit."""

from __future__ import annotations

import threading

import numpy as np
import pinocchio as pin
import pytest

from kinescore.model import COORDINATE_NAMES, LENGTH_NAMES, BodyModel, Workspace
from kinescore.model.geometric import geometric_parameters
from kinescore.model.ik import Solver, fit_frame
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

from conftest import random_feasible_pose


def test_paper_layout_and_aliases(paper_model: BodyModel) -> None:
    # 3 pelvis translations + θ1..θ22, in the paper's order.
    assert paper_model.n_coords == 25
    assert len(LENGTH_NAMES) == paper_model.n_lengths == 12
    thetas = [c.theta for c in paper_model.coordinates if c.theta is not None]
    assert thetas == list(range(1, 23))
    assert paper_model.index("theta7") == paper_model.index("knee_angle_r")
    assert paper_model.index("theta12") == paper_model.index("lumbar_extension")
    assert paper_model.index("theta17") == paper_model.index("elbow_flex_r")
    assert paper_model.index("theta22") == paper_model.index("elbow_flex_l")
    with pytest.raises(KeyError, match="not in model variant"):
        paper_model.index("lumbar_bending")
    with pytest.raises(KeyError, match="unknown coordinate"):
        paper_model.index("knee_angel_r")
    assert set(BodyModel("lumbar3").coordinate_names) == set(COORDINATE_NAMES)


def test_neutral_pose_is_a_standing_person(model: BodyModel) -> None:
    p = dict(zip(MODEL_JOINT_CENTRES, model.positions(model.neutral(1.75)), strict=True))
    assert p["Head"][1] > p["SpineShoulder"][1] > p["SpineBase"][1] > p["KneeRight"][1] > p["AnkleRight"][1]
    assert p["ShoulderRight"][2] > 0 > p["ShoulderLeft"][2]  # +Z is the subject's right
    assert p["HipRight"][0] > p["SpineBase"][0]  # hips in front of the sacrum
    assert p["Head"][1] - p["AnkleRight"][1] == pytest.approx(1.75 * (0.26 + 0.118 + 0.245 + 0.246), abs=1e-9)


def test_signs_follow_the_anatomy(model: BodyModel) -> None:
    base = model.neutral()

    def moved(name: str, deg: float, centre: str) -> np.ndarray:
        params = base.copy()
        params[model.index(name)] = np.deg2rad(deg)
        k = MODEL_JOINT_CENTRES.index(centre)
        return model.positions(params)[k] - model.positions(base)[k]

    assert moved("hip_flexion_r", 30, "KneeRight")[0] > 0  # knee goes forward
    assert moved("hip_flexion_l", 30, "KneeLeft")[0] > 0
    assert moved("knee_angle_r", 30, "AnkleRight")[0] < 0  # ankle goes backward
    assert moved("hip_adduction_r", 20, "KneeRight")[2] < 0  # right knee goes medially (left)
    assert moved("hip_adduction_l", 20, "KneeLeft")[2] > 0
    assert moved("arm_add_r", -60, "ElbowRight")[2] > 0  # abduction lifts the arm outward
    assert moved("arm_add_l", -60, "ElbowLeft")[2] < 0
    assert moved("arm_flex_l", 60, "ElbowLeft")[0] > 0
    assert moved("clavicle_elev_r", 20, "ShoulderRight")[1] > 0
    assert moved("clavicle_elev_l", 20, "ShoulderLeft")[1] > 0
    assert moved("lumbar_extension", -30, "SpineShoulder")[0] > 0  # bending forward
    assert moved("lumbar_bending", 20, "SpineShoulder")[2] > 0  # bending to the right


@pytest.mark.parametrize("variant", ["paper22", "lumbar3"])
def test_jacobian_matches_finite_differences(variant: str) -> None:
    model = BodyModel(variant)
    rng = np.random.default_rng(7)
    step = 1e-6
    for _ in range(10):
        x = random_feasible_pose(model, rng)
        kin = model.kinematics(x)
        numeric = np.empty_like(kin.jacobian)
        for i in range(model.n_params):
            up, down = x.copy(), x.copy()
            up[i] += step
            down[i] -= step
            numeric[:, i] = (model.positions(up) - model.positions(down)).ravel() / (2 * step)
        assert np.abs(numeric - kin.jacobian).max() < 1e-6
        np.testing.assert_allclose(kin.positions, model.positions(x), atol=1e-12)


def test_vectorised_kinematics_equal_pinocchio_frame_jacobians(model: BodyModel) -> None:
    x = random_feasible_pose(model, np.random.default_rng(3))
    kin = model.kinematics(x)
    pm, pd = model.pin_model, model.pin_data
    pin.computeJointJacobians(pm, pd, model.pin_configuration(x))
    pin.updateFramePlacements(pm, pd)
    frames = np.vstack(
        [pin.getFrameJacobian(pm, pd, f, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3] for f in model.frame_ids]
    )
    np.testing.assert_allclose(kin.jacobian, frames @ model.tree.pin_to_params, atol=1e-12)
    np.testing.assert_allclose(kin.positions, [pd.oMf[f].translation for f in model.frame_ids], atol=1e-12)


@pytest.mark.parametrize("variant", ["paper22", "lumbar3"])
def test_geometric_angles_invert_the_model(variant: str) -> None:
    model = BodyModel(variant)
    rng = np.random.default_rng(11)
    for _ in range(20):
        x = random_feasible_pose(model, rng)
        np.testing.assert_allclose(geometric_parameters(model, model.positions(x)), x, atol=1e-9)


def test_geometric_angles_are_nan_where_centres_are_missing(model: BodyModel) -> None:
    centres = model.positions(model.neutral())
    centres[MODEL_JOINT_CENTRES.index("WristLeft")] = np.nan
    g = geometric_parameters(model, centres)
    assert np.isnan(g[model.index("elbow_flex_l")])
    assert np.isfinite(g[model.index("elbow_flex_r")])


@pytest.mark.parametrize("solver", ["trf", "lm"])
@pytest.mark.parametrize("variant", ["paper22", "lumbar3"])
def test_one_frame_fit_recovers_angles_and_lengths(variant: str, solver: Solver) -> None:
    model = BodyModel(variant)
    rng = np.random.default_rng(2024)
    for _ in range(8):
        truth = random_feasible_pose(model, rng)
        fit = fit_frame(model, model.positions(truth), solver=solver)
        angles = model.rotation_mask
        assert np.rad2deg(np.abs(fit.params[: model.n_coords] - truth[: model.n_coords])[angles]).max() < 0.5
        assert np.abs(fit.params[model.n_coords :] - truth[model.n_coords :]).max() < 1e-3
        assert fit.rms_m < 1e-6
        assert np.all(fit.params[: model.n_coords] >= model.lower)
        assert np.all(fit.params[: model.n_coords] <= model.upper)


def test_one_frame_fit_converges_from_a_perturbed_start(model: BodyModel) -> None:
    rng = np.random.default_rng(99)
    for _ in range(5):
        truth = random_feasible_pose(model, rng)
        start = truth.copy()
        start[: model.n_coords] += np.deg2rad(10.0) * rng.uniform(-1, 1, model.n_coords) * model.rotation_mask
        start[model.n_coords :] *= 1.1
        fit = fit_frame(model, model.positions(truth), start=start)
        assert np.rad2deg(np.abs(fit.params - truth)[: model.n_coords][model.rotation_mask]).max() < 0.5


def test_one_frame_fit_keeps_inside_limits_and_skips_missing_centres(model: BodyModel) -> None:
    truth = random_feasible_pose(model, np.random.default_rng(5))
    centres = model.positions(truth)
    centres[MODEL_JOINT_CENTRES.index("Head")] = np.nan
    fit = fit_frame(model, centres)
    assert fit.n_centres == 14
    assert np.rad2deg(np.abs(fit.params[: model.n_coords] - truth[: model.n_coords])[model.rotation_mask]).max() < 0.5
    # An impossible pose (knee bent backwards 40°) is fitted at the limit, not beyond it.
    bent = model.neutral()
    bent[model.index("knee_angle_r")] = np.deg2rad(-40)
    fit = fit_frame(model, model.positions(bent))
    assert fit.params[model.index("knee_angle_r")] >= model.lower[model.index("knee_angle_r")]
    with pytest.raises(ValueError, match="usable joint centres"):
        fit_frame(model, np.full((15, 3), np.nan))
    with pytest.raises(ValueError, match="body height must be in metres"):
        model.default_lengths(175.0)


@pytest.mark.parametrize("shoulder", ["euler", "exp"])
def test_a_fit_without_a_limbs_end_converges_and_leaves_what_it_cannot_see_at_the_start(shoulder: str) -> None:
    # Without the left elbow and wrist, the left arm's angles, elbow and segment lengths move no centre the
    # fit sees: fitted anyway they kept trf from ever meeting its tolerances (500 evaluations, 0.5 s).
    model = BodyModel.shared("lumbar3", shoulder)
    truth = random_feasible_pose(model, np.random.default_rng(11))
    centres = model.positions(truth)
    hidden = [MODEL_JOINT_CENTRES.index(n) for n in ("ElbowLeft", "WristLeft")]
    centres[hidden] = np.nan
    seen = np.isfinite(centres).all(axis=1)
    start = model.neutral()
    fit = fit_frame(model, centres, start=start)
    assert fit.success, fit.message
    assert fit.rms_m < 1e-6
    unseen = ~model.moved_parameters(seen)
    names = {*model.coordinate_names, *model.length_names}
    arm = {"arm_flex_l", "arm_add_l", "arm_rot_l", "elbow_flex_l", "upper_arm_l", "forearm_l"} & names
    assert {[*model.coordinate_names, *model.length_names][i] for i in np.flatnonzero(unseen)} == arm
    np.testing.assert_array_equal(fit.params[unseen], start[unseen])
    # The structure agrees with the Jacobian: a parameter it calls unseen has a zero column for the seen centres.
    jacobian = model.kinematics(fit.params).jacobian[np.repeat(seen, 3)]
    assert not np.abs(jacobian[:, unseen]).any()


def test_shoulder_elevation_is_the_same_on_both_euler_branches(model: BodyModel) -> None:
    from kinescore.model import derived_angles

    rng = np.random.default_rng(4)
    for _ in range(20):
        for side, suffix in (("Right", "r"), ("Left", "l")):
            f, a, c = rng.uniform(-1.0, 3.0), rng.uniform(-3.0, 0.9), rng.uniform(-0.25, 0.75)
            names = (f"arm_flex_{suffix}", f"arm_add_{suffix}", f"clavicle_elev_{suffix}")
            name = f"shoulder_elevation_{suffix}"
            principal = derived_angles(dict(zip(names, (f, a, c), strict=True)))[name]
            other = derived_angles(dict(zip(names, (f + np.pi, np.pi - a, c), strict=True)))[name]
            assert principal == pytest.approx(other, abs=1e-9)
            # It is the angle between the upper arm and the thorax's downward axis (humerothoracic: the
            # clavicle's elevation included), here the world's, the trunk being upright.
            params = model.neutral()
            for coordinate, value in zip(names, (f, a, c), strict=True):
                params[model.index(coordinate)] = value
            p = model.positions(params)
            arm = p[MODEL_JOINT_CENTRES.index(f"Elbow{side}")] - p[MODEL_JOINT_CENTRES.index(f"Shoulder{side}")]
            expected = np.degrees(np.arccos(-arm[1] / np.linalg.norm(arm)))
            assert np.degrees(principal) == pytest.approx(expected, abs=1e-6)


def test_shoulder_elevation_of_an_unestimated_frame_is_nan() -> None:
    # Tuning and evaluation series carry NaN before the filter starts: those frames must not read 0°.
    from kinescore.model import derived_angles
    from kinescore.tuning.optimal import angle_columns

    nan_frame = {"arm_flex_r": np.nan, "arm_add_r": 0.3, "clavicle_elev_r": 0.0}
    assert np.isnan(derived_angles(nan_frame)["shoulder_elevation_r"])
    names = ("arm_flex_r", "arm_add_r", "clavicle_elev_r")
    coords = np.array([[np.nan, np.nan, np.nan], [0.5, 0.2, 0.0]])
    values = angle_columns(names, ("shoulder_elevation_r", "arm_flex_r"))(coords)
    assert np.isnan(values[0]).all()
    assert values[1] == pytest.approx([np.arccos(np.cos(0.5) * np.cos(0.2)), 0.5])


def test_derived_angles_of_a_coordinate_list_are_derived_angles(model: BodyModel) -> None:
    """A live session computes the derived angles from the filter's values in the model's order: the same
    numbers, in the same order, as from the angles by name; none whose source coordinates are not listed."""
    from kinescore.model.derived import derived_angles, derived_angles_of

    names = model.coordinate_names
    derived = derived_angles_of(names)
    rng = np.random.default_rng(7)
    for _ in range(50):
        values = rng.uniform(-3.0, 3.0, len(names)).tolist()
        by_name = derived_angles(dict(zip(names, values, strict=True)))
        got = derived(values)
        assert list(got.items()) == list(by_name.items()) and set(got) == {
            "shoulder_elevation_r",
            "shoulder_elevation_l",
        }
    without = [n for n in names if n != "clavicle_elev_l"]
    assert set(derived_angles_of(without)(values[: len(without)])) == {"shoulder_elevation_r"}


# --- model and workspace: one immutable model shared by every thread, a Pinocchio Data per thread ------


def test_shared_model_is_one_per_variant_and_chart() -> None:
    assert BodyModel.shared("lumbar3") is BodyModel.shared("lumbar3", "euler")
    assert BodyModel.shared("lumbar3", "exp") is not BodyModel.shared("lumbar3")
    assert BodyModel.shared("lumbar3", "exp").shoulder == "exp"
    assert BodyModel.shared("paper22").variant == "paper22"
    with pytest.raises(ValueError, match="unknown model variant 'lumbar9'"):
        BodyModel.shared("lumbar9")
    with pytest.raises(ValueError, match="unknown shoulder chart 'quaternion'"):
        BodyModel.shared(shoulder="quaternion")


def test_a_model_cannot_be_written(model: BodyModel) -> None:
    with pytest.raises(AttributeError, match="immutable"):
        model.variant = "paper22"
    for array in (model.lower, model.upper, model.rotation_mask, model.pin_source, model.tree.support):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = array[0]
    # What callers get back is theirs to write.
    params = model.neutral()
    params[0] = 1.0
    model.kinematics(params).jacobian[0, 0] = 5.0


def test_threads_compute_in_their_own_workspaces(model: BodyModel) -> None:
    rng = np.random.default_rng(5)
    poses = [random_feasible_pose(model, rng) for _ in range(8)]
    expected = [model.kinematics(x) for x in poses]
    barrier = threading.Barrier(4)
    results: dict[int, list] = {}
    workspaces: dict[int, object] = {}

    def run(worker: int) -> None:
        barrier.wait()  # all four threads compute at once, many times over
        workspaces[worker] = model.workspace()
        results[worker] = [model.kinematics(x) for _ in range(25) for x in poses][-len(poses) :]

    threads = [threading.Thread(target=run, args=(w,)) for w in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len({id(w) for w in workspaces.values()} | {id(model.workspace())}) == 5
    for got in results.values():
        for kin, want in zip(got, expected, strict=True):
            np.testing.assert_array_equal(kin.positions, want.positions)
            np.testing.assert_array_equal(kin.jacobian, want.jacobian)


def test_an_own_workspace_keeps_its_placements(model: BodyModel) -> None:
    rng = np.random.default_rng(9)
    x, y = random_feasible_pose(model, rng), random_feasible_pose(model, rng)
    mine = Workspace(model)
    centres = mine.positions(x)
    model.positions(y)  # the thread's own workspace, not `mine`
    np.testing.assert_array_equal([mine.data.oMf[f].translation for f in model.frame_ids], centres)
    np.testing.assert_array_equal(mine.kinematics(y).positions, model.kinematics(y).positions)
