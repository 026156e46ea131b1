"""Exercise profiles: the built-ins load and validate, overrides work, mistakes get one named error."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from kinescore.cli import main
from kinescore.exercise import ProfileError, builtin_ids, load_profile, parse_assignments
from kinescore.exercise.derived import ALL_DERIVED
from kinescore.exercise.schema import PENDING_TUNING, SIDES_OF_MODE
from kinescore.filter import SIGMA2_GROUPS
from kinescore.model import COORDINATE_NAMES
from kinescore.resources import exercises_dir, tuning_profiles_dir

BUILT_IN = [
    "squat_lateral_arms",
    "stepping",
    "trunk_tilt_sagittal",
    "trunk_tilt_frontal",
    "torso_rotation",
    "deep_squat",
    "shoulder_abduction",
    "arm_raise",
    "sit_to_stand",
    "hurdle_step",
    "inline_lunge",
    "side_lunge",
    "straight_leg_raise",
    "shoulder_extension",
    "shoulder_rotation",
    "shoulder_scaption",
]


def test_every_built_in_has_an_exercise_and_a_tuning_file():
    assert sorted(builtin_ids()) == sorted(BUILT_IN)
    for profile_id in BUILT_IN:
        assert (tuning_profiles_dir() / f"{profile_id}.json").is_file()


@pytest.mark.parametrize("profile_id", BUILT_IN)
def test_built_in_profile_loads_and_is_consistent(profile_id):
    profile = load_profile(profile_id)
    exercise, tuning = profile.exercise, profile.tuning
    assert profile.id == exercise.id == tuning.id == profile_id
    assert len(exercise.description.split()) > 25  # written out for therapists
    assert exercise.coordinates_used() <= set(COORDINATE_NAMES) | set(ALL_DERIVED)
    for side in SIDES_OF_MODE[exercise.sides]:
        assert exercise.signal_target_deg(side) > 0
    # Each built-in tuning says how it was made: untuned defaults, or tuned (on scripted sessions until
    # the exercise is tuned on motion capture).
    provenance = tuning.provenance
    tuned_on_uiprmd = provenance.method.startswith("optimal") and provenance.data.startswith("UI-PRMD")
    assert (
        provenance.notes.startswith(PENDING_TUNING)
        or (provenance.method.startswith("optimal") and "scripted sessions" in provenance.data)
        or (tuned_on_uiprmd and "subject 1," in provenance.data)  # tuned on s01 only: s02 evaluates
    )
    # R from the Kinect - Vicon pairs: in a profile tuned on UI-PRMD, or one whose notes say it was measured
    # so (shoulder_abduction: sigma2 from scripted sessions, R from s01's centres since f6139b4).
    if tuned_on_uiprmd or "R from data" in provenance.notes:
        assert min(tuning.r.variance.model_dump().values()) > 0
    else:
        assert tuning.r.variance.model_dump() == {"x": 0.0009, "y": 0.0050, "z": 0.0019}  # the paper's, model axes
    assert set(tuning.sigma2) == set(SIGMA2_GROUPS)


def test_q_groups_cover_every_coordinate_once():
    covered = [c for names in SIGMA2_GROUPS.values() for c in names]
    assert len(SIGMA2_GROUPS) == 11
    assert sorted(covered) == sorted(COORDINATE_NAMES)


def test_set_overrides_yield_a_new_validated_profile():
    base = load_profile("deep_squat")
    custom = load_profile(
        "deep_squat",
        {"target_rom.knee_angle_r": 90, "reps": 12, "compensations.side_shift.penalty": 7, "tuning.sigma2.knee": 3},
    )
    assert custom.exercise.target_rom["knee_angle_r"] == 90.0
    assert custom.exercise.target_rom["knee_angle_l"] == base.exercise.target_rom["knee_angle_l"]
    assert custom.exercise.reps == 12 and base.exercise.reps == 10
    assert custom.exercise.compensations[-1].penalty == 7.0
    assert custom.tuning.sigma2["knee"] == 3.0
    # The signal's target follows the joints' targets, and so do the thresholds built on it.
    assert custom.exercise.signal_target_deg("both") == pytest.approx(100.0)


def test_override_file_with_set_or_nested_fields(tmp_path):
    flat = tmp_path / "gentle.yaml"
    flat.write_text("base: deep_squat\nset:\n  target_rom.knee_angle_r: 70\n  reps: 6\n  tempo: 5\n")
    nested = tmp_path / "gentle_nested.yaml"
    nested.write_text("base: deep_squat\nid: gentle_squat\nreps: 6\ntarget_rom:\n  knee_angle_r: 70\n")
    for path in (flat, nested):
        profile = load_profile(path)
        assert profile.exercise.reps == 6
        assert profile.exercise.target_rom["knee_angle_r"] == 70.0
        assert profile.exercise.target_rom["hip_flexion_r"] == 100.0  # untouched fields stay
    assert load_profile(nested).id == "gentle_squat"
    # An override file applied to an id, then --set on top.
    profile = load_profile("deep_squat", {"reps": 8}, override_file=flat)
    assert profile.exercise.reps == 8 and profile.exercise.tempo == 5.0


def test_override_file_can_chain_on_another(tmp_path):
    (tmp_path / "a.yaml").write_text("base: shoulder_abduction\nsides: left\n")
    (tmp_path / "b.yaml").write_text("base: a.yaml\nset: {target_rom.shoulder_elevation_l: 120}\n")
    profile = load_profile(tmp_path / "b.yaml")
    assert profile.exercise.sides == "left"
    assert profile.exercise.signal_target_deg("left") == 120.0


def test_a_file_edited_between_loads_is_read_again_and_loads_do_not_share_data(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("base: deep_squat\nreps: 6\n")
    first = load_profile(path, {"reps": 9})
    assert (first.exercise.reps, load_profile(path).exercise.reps) == (9, 6)  # an override changes one load only
    path.write_text("base: deep_squat\nreps: 12\n")
    assert load_profile(path).exercise.reps == 12


@pytest.mark.parametrize(
    ("overrides", "source", "field", "reason"),
    [
        (["target_rom.knee_angel_r=90"], "--set", "target_rom.knee_angel_r", "did you mean 'knee_angle_r'"),
        (["reps=-1"], "--set", "reps", "greater than 0"),
        (["reps=many"], "--set", "reps", "valid integer"),
        (["repss=3"], "--set", "repss", "unknown field (did you mean 'reps'?)"),
        (["tuning.sigma2.knees=1"], "--set", "tuning.sigma2.knees", "did you mean 'knee'"),
        (["repetition.signals.both.coordinates=[knee_angle_r, kne_angle_l]"], "--set", "", "kne_angle_l"),
        (["tuning.model_variant=paper22"], "--set", "tuning.model_variant", "lumbar_bending"),
        (["compensations.side_shfit.penalty=3"], "--set", "compensations.side_shfit", "did you mean 'side_shift'"),
        (["repetition.start.fraction=0.1"], "deep_squat.yaml", "repetition", "must be below the start level"),
    ],
)
def test_bad_overrides_give_one_named_error(overrides, source, field, reason):
    with pytest.raises(ProfileError) as caught:
        load_profile("deep_squat", parse_assignments(overrides))
    error = caught.value
    assert source in error.file
    assert error.field.startswith(field)
    assert reason in error.reason
    assert "\n" not in str(error)


def test_bad_file_names_file_line_and_field(tmp_path):
    path = tmp_path / "squat.yaml"
    # the first compensation's threshold made negative, whatever it is
    text = re.sub(
        r"threshold_deg: (\d)", r"threshold_deg: -\1", (exercises_dir() / "deep_squat.yaml").read_text(), count=1
    )
    path.write_text(text)
    with pytest.raises(ProfileError) as caught:
        load_profile(path)
    error = caught.value
    assert error.file == str(path)
    assert error.field == "compensations.0.threshold_deg"
    assert text.splitlines()[error.line - 1].strip().startswith("threshold_deg: -")

    path.write_text("base: deep_squat\nset:\n  target_rom.hip_flexion_x: 90\n")
    with pytest.raises(ProfileError, match=r"squat.yaml:3: target_rom.hip_flexion_x: .*did you mean"):
        load_profile(path)

    path.write_text("id: [unclosed\n")
    with pytest.raises(ProfileError, match="not valid YAML"):
        load_profile(path)

    with pytest.raises(ProfileError, match="did you mean 'deep_squat'"):
        load_profile("deep_sqat")


def test_bad_tuning_value_names_the_tuning_file(tmp_path):
    data = json.loads((tuning_profiles_dir() / "stepping.json").read_text())
    data["length_bound_fraction"] = 2
    (tmp_path / "stepping.json").write_text(json.dumps(data, indent=2))
    exercise = (exercises_dir() / "stepping.yaml").read_text() + "tuning_profile: stepping.json\n"
    (tmp_path / "stepping.yaml").write_text(exercise)
    with pytest.raises(ProfileError) as caught:
        load_profile(tmp_path / "stepping.yaml")
    assert caught.value.file.endswith("stepping.json")
    assert caught.value.field == "tuning.length_bound_fraction"


def test_cli_list_show_validate(tmp_path, capsys):
    assert main(["profiles", "list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert sorted(row["id"] for row in rows) == sorted(BUILT_IN)

    assert main(["profiles", "show", "stepping", "--json", "--set", "reps=7"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["exercise"]["reps"] == 7 and shown["tuning"]["id"] == "stepping"

    good = tmp_path / "mine.yaml"
    good.write_text("base: hurdle_step\nset: {sides: right}\n")
    assert main(["profiles", "validate", str(good)]) == 0
    assert "valid profile 'hurdle_step'" in capsys.readouterr().out
    assert main(["profiles", "validate", str(tuning_profiles_dir() / "arm_raise.json")]) == 0
    capsys.readouterr()

    bad = tmp_path / "bad.yaml"
    bad.write_text("base: hurdle_step\nset: {sides: sideways}\n")
    assert main(["profiles", "validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml:2: sides:" in err and "Traceback" not in err


def test_forearm_elevation_is_the_angle_of_the_forearm_to_the_trunk_on_either_shoulder_branch():
    """90/90 position (arm abducted 90°, elbow 90°): the forearm points forward, up or down with the rotation,
    and the other Euler branch of the same arm gives the same angle."""
    import math

    from kinescore.exercise.derived import all_derived_angles

    def forearm(f, a, r, h=math.pi / 2, e=0.0):
        angles = {"arm_flex_r": f, "arm_add_r": a, "arm_rot_r": r, "elbow_flex_r": h, "clavicle_elev_r": e}
        return math.degrees(all_derived_angles(angles, ("forearm_elevation_r",))["forearm_elevation_r"])

    assert forearm(0.0, 0.0, 0.0) == pytest.approx(90.0)  # arm hanging, forearm forward
    assert forearm(0.0, 0.0, 0.0, h=0.0) == pytest.approx(0.0)  # straight arm hanging: forearm down
    for rotation_deg in (-60.0, 0.0, 45.0):
        r = math.radians(rotation_deg)
        value = forearm(0.0, -math.pi / 2, r)
        assert value == pytest.approx(90.0 - rotation_deg, abs=1e-6)
        assert forearm(math.pi, math.pi + math.pi / 2, r + math.pi) == pytest.approx(value, abs=1e-6)


def _thorax_line_and_derived(derived_name: str, **angles_deg: float) -> tuple[np.ndarray, float]:
    """The head-over-neck line of the lumbar3 model's thorax (Pinocchio's kinematics) at these coordinates
    (deg, the rest neutral), and the derived angle `derived_name` of them (deg)."""
    from kinescore.exercise.derived import all_derived_angles
    from kinescore.model import BodyModel
    from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

    model = BodyModel("lumbar3")
    head, neck = MODEL_JOINT_CENTRES.index("Head"), MODEL_JOINT_CENTRES.index("SpineShoulder")
    params = model.neutral()
    for name, value in angles_deg.items():
        params[model.index(name)] = np.radians(value)
    line = model.positions(params)[head] - model.positions(params)[neck]
    coordinates = dict(zip(model.coordinate_names, params[: len(model.coordinate_names)], strict=True))
    return line, float(np.degrees(all_derived_angles(coordinates, (derived_name,))[derived_name]))


def test_trunk_tilt_is_the_thorax_sagittal_tilt_in_the_room_through_the_models_kinematics():
    """trunk_tilt = pelvis_tilt + lumbar_extension (+ backward): the head-over-neck line of the model's
    thorax (Pinocchio's kinematics) tilts by exactly that in the sagittal plane, so a pelvis tilted back
    under a flexed lumbar (a raised leg) leaves the trunk upright; to first order with list and bending."""

    def thorax_tilt_deg(**angles_deg: float) -> tuple[float, float]:
        line, derived = _thorax_line_and_derived("trunk_tilt", **angles_deg)
        return float(np.degrees(-np.arctan2(line[0], line[1]))), derived

    for tilt, extension in ((18.0, -18.0), (0.0, -20.0), (10.0, 5.0), (-25.0, 10.0)):
        room, derived = thorax_tilt_deg(pelvis_tilt=tilt, lumbar_extension=extension)
        assert derived == pytest.approx(tilt + extension)
        assert room == pytest.approx(derived, abs=1e-9)
    room, derived = thorax_tilt_deg(pelvis_tilt=10.0, lumbar_extension=-30.0, pelvis_list=5.0, lumbar_bending=5.0)
    assert room == pytest.approx(derived, abs=0.5)


def test_trunk_side_tilt_is_the_thorax_sideways_tilt_in_the_room_through_the_models_kinematics():
    """trunk_side_tilt = pelvis_list + lumbar_bending (+ to the right): the head-over-neck line of the model's
    thorax (Pinocchio's kinematics) leaves the room's sagittal plane by exactly that with the lumbar not
    flexed, whatever the pelvis tilt, so a pelvis listing under a lumbar bending the other way leaves the
    trunk upright; to first order with a flexed lumbar and a turned pelvis (a side lunge's trunk: 20° of
    lumbar flexion over a pelvis turned 3° make 10° read 8.7°)."""

    def side_tilt_deg(**angles_deg: float) -> tuple[float, float]:
        line, derived = _thorax_line_and_derived("trunk_side_tilt", **angles_deg)
        return float(np.degrees(np.arcsin(line[2] / np.linalg.norm(line)))), derived

    for tilt, listed, bending in ((0.0, 8.0, 0.0), (0.0, 0.0, -12.0), (-30.0, 10.0, -10.0), (-20.0, -6.0, 15.0)):
        room, derived = side_tilt_deg(pelvis_tilt=tilt, pelvis_list=listed, lumbar_bending=bending)
        assert derived == pytest.approx(listed + bending)
        assert room == pytest.approx(derived, abs=1e-9)
    room, derived = side_tilt_deg(
        pelvis_tilt=-20.0, lumbar_extension=-20.0, pelvis_list=5.0, lumbar_bending=5.0, pelvis_rotation=3.0
    )
    assert room == pytest.approx(derived, abs=1.5)


def test_overrides_are_data_and_text_is_read_only_by_parse_assignments():
    texts = ["reps=12", " target_rom.knee_angle_r =90.5", "repetition.signals.both.coordinates=[knee_angle_r]"]
    assert parse_assignments(texts) == {
        "reps": 12,
        "target_rom.knee_angle_r": 90.5,
        "repetition.signals.both.coordinates": ["knee_angle_r"],
    }
    profile = load_profile("deep_squat", {" reps ": 7})  # a key is read once, the same way everywhere
    assert profile.exercise.reps == 7
    with pytest.raises(TypeError, match="parse_assignments"):
        load_profile("deep_squat", ["reps=7"])  # type: ignore[arg-type]
    with pytest.raises(ProfileError, match="expected FIELD=VALUE"):
        parse_assignments(["reps"])
    with pytest.raises(ProfileError, match="dotted field path"):
        load_profile("deep_squat", {"target_rom..knee_angle_r": 90})
