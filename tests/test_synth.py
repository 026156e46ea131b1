"""Scripted sessions (kinescore.synth): repetitions, ground truth, placement on the floor, sensor errors, CLI."""

from __future__ import annotations

import io
import json
from math import exp

import numpy as np
import pytest

from kinescore.cli import main
from kinescore.sensors import KINECT_INDEX, TrackingState, model_measurement, read_recording
from kinescore.synth import EXERCISES, PARTIAL_FRACTION, RepSpec, Truth, exercise_script, noise_config, synthesize
from kinescore.synth.demo import run_demo
from kinescore.synth.noise import occluded
from kinescore.synth.session import shared_model
from kinescore.synth.trajectory import nominal_rom_deg

K = KINECT_INDEX
DT = 1.0 / 30.0


def _residual(result) -> np.ndarray:
    return result.recording.positions() - result.truth.positions


def test_same_seed_same_session_other_seed_other_session():
    a = synthesize("stepping", reps=4, seed=11)
    b = synthesize("stepping", reps=4, seed=11)
    c = synthesize("stepping", reps=4, seed=12)
    assert np.array_equal(a.recording.positions(), b.recording.positions())
    assert np.array_equal(a.recording.times, b.recording.times)
    assert np.array_equal(
        np.stack([f.tracking for f in a.recording.frames]), np.stack([f.tracking for f in b.recording.frames])
    )
    assert [r.to_json() for r in a.truth.reps] == [r.to_json() for r in b.truth.reps]
    assert a.truth.height_m != c.truth.height_m
    assert [r.t_end for r in a.truth.reps] != [r.t_end for r in c.truth.reps]


@pytest.mark.parametrize("exercise", list(EXERCISES))
def test_every_exercise_gives_the_asked_repetitions_with_the_scripted_rom(exercise):
    n_reps = 4
    result = synthesize(exercise, reps=n_reps, seed=5, noise="none", sway=0.0)
    truth, script = result.truth, exercise_script(exercise)
    assert len(truth.reps) == n_reps
    t_first, t_last = result.recording.frames[0].t, result.recording.frames[-1].t
    previous_end = t_first
    for rep in truth.reps:
        assert previous_end <= rep.t_start < rep.t_peak < rep.t_end <= t_last
        assert 0.5 < rep.duration_s < 6.0
        previous_end = rep.t_end
        # ROM in the truth = the script's ROM at this repetition's scale, for every joint it moves.
        motions = script.motions(rep.side, truth.style)
        assert set(rep.rom_deg) == set(motions)
        for name, rom in rep.rom_deg.items():
            assert rom == pytest.approx(nominal_rom_deg(motions[name], rep.rom_scale), abs=0.05), name
        assert rep.rom_deg[rep.primary] > 10.0
        assert not rep.partial
    if script.default_sides == "alternating":
        assert [r.side for r in truth.reps] == ["right", "left", "right", "left"]
    else:
        assert {r.side for r in truth.reps} == {script.default_sides}
    # Between repetitions the primary joint is back at rest.
    primary = truth.coordinate(truth.reps[0].primary)
    rest = np.radians(script.rest_deg(truth.reps[0].primary))
    gaps = np.array([not any(r.t_start <= t <= r.t_end for r in truth.reps) for t in truth.times])
    assert np.allclose(primary[gaps], rest, atol=1e-9)


def test_repetition_specs_rom_tempo_pause_side_and_partial():
    specs = [
        RepSpec(rom_scale=1.0, duration_s=2.0, pause_s=0.5, side="left"),
        RepSpec(partial=True),
        RepSpec(rom_scale=0.7, duration_s=3.0, hold_s=1.0, pause_s=2.0, side="right"),
    ]
    truth = synthesize("hurdle_step", specs, seed=2, noise="none", sway=0.0).truth
    first, partial, third = truth.reps
    assert (first.side, partial.side, third.side) == ("left", "left", "right")  # the second follows "alternating"
    assert first.duration_s == pytest.approx(2.0)
    assert partial.t_start == pytest.approx(first.t_end + 0.5)
    assert third.t_start - partial.t_end == pytest.approx(0.8)  # a spec without pause: the nominal one
    assert third.duration_s == pytest.approx(3.0)
    assert partial.partial and partial.rom_scale < PARTIAL_FRACTION
    assert not first.partial and not third.partial
    nominal = exercise_script("hurdle_step").motions("left", "default")["hip_flexion_l"]
    assert partial.rom_deg["hip_flexion_l"] == pytest.approx(nominal_rom_deg(nominal, 0.3), abs=0.05)
    assert third.rom_deg["hip_flexion_r"] == pytest.approx(0.7 * first.rom_deg["hip_flexion_l"], abs=0.5)
    with pytest.raises(ValueError, match="partial repetition needs rom_scale"):
        synthesize("hurdle_step", [RepSpec(partial=True, rom_scale=0.6)], seed=1, noise="none")
    with pytest.raises(ValueError, match="side 'both' is not possible"):
        synthesize("stepping", [RepSpec(side="both")], seed=1, noise="none")


def test_noiseless_recording_is_the_model_exactly():
    result = synthesize("squat_lateral_arms", reps=2, seed=4, noise="none")
    model = shared_model(result.truth.variant)
    assert np.array_equal(result.recording.times, result.truth.times)
    for frame, params in zip(result.recording.frames, result.truth.params, strict=True):
        centres, states = model_measurement(frame.positions, frame.tracking)
        assert np.array_equal(centres, model.positions(params))
        assert (states == TrackingState.TRACKED).all()
    positions = result.recording.positions()
    # The 10 joints the model lacks are near their neighbours.
    for joint, neighbour, lo, hi in [
        ("SpineMid", "SpineBase", 0.15, 0.35),
        ("Neck", "SpineShoulder", 0.05, 0.12),
        ("HandTipRight", "WristRight", 0.12, 0.22),
        ("ThumbLeft", "WristLeft", 0.04, 0.12),
        ("FootRight", "AnkleRight", 0.06, 0.16),
    ]:
        distance = np.linalg.norm(positions[:, K[joint]] - positions[:, K[neighbour]], axis=-1)
        assert lo < distance.min() and distance.max() < hi, joint


def test_subject_stands_two_metres_away_on_the_floor_below_the_camera():
    result = synthesize("deep_squat", reps=1, seed=8, noise="none", height_m=1.8)
    first = result.truth.positions[0]
    assert 2.0 <= first[K["SpineBase"], 2] <= 2.6  # camera z: depth
    ankle_height = first[K["AnkleRight"], 1] + 0.8  # the camera is 0.8 m above the floor
    assert ankle_height == pytest.approx(0.039 * 1.8, abs=0.005)
    assert result.truth.height_m == 1.8
    lengths = np.array(list(result.truth.lengths.values()))
    default = shared_model().default_lengths(1.8)
    assert np.all(np.abs(lengths / default - 1.0) <= 0.11) and not np.allclose(lengths, default)


@pytest.mark.parametrize(
    ("exercise", "pelvis_travel_m"),
    [("deep_squat", 0.3), ("squat_lateral_arms", 0.3), ("sit_to_stand", 0.3), ("trunk_tilt_sagittal", 0.0)],
)
def test_feet_stay_on_the_floor(exercise, pelvis_travel_m):
    result = synthesize(exercise, reps=3, seed=6, noise="none")
    for ankle in ("AnkleRight", "AnkleLeft"):
        path = result.truth.positions[:, K[ankle]]
        assert np.ptp(path[:, 1]) < 0.02, ankle
        assert np.ptp(path[:, 2]) < 0.02, ankle  # nor do they slide back and forth
    pelvis_height = result.truth.coordinate("pelvis_ty")
    assert np.ptp(pelvis_height) >= pelvis_travel_m  # the body goes down and up over the feet


def test_one_legged_exercise_keeps_the_stance_foot_down():
    result = synthesize("hurdle_step", reps=2, seed=3, noise="none")
    truth = result.truth
    first, second = truth.reps
    during_first = (truth.times > first.t_start) & (truth.times < first.t_end)
    stance, lifted = truth.positions[during_first, K["AnkleLeft"], 1], truth.positions[during_first, K["AnkleRight"], 1]
    assert np.ptp(stance) < 0.01
    assert lifted.max() - stance.max() > 0.2


def test_mid_and_walk_in_starts():
    mid = synthesize("deep_squat", reps=3, seed=1, start="mid", noise="none")
    assert np.degrees(mid.truth.coordinate("knee_angle_r")[0]) > 90.0
    assert mid.truth.lead["kind"] == "mid" and len(mid.truth.reps) == 3
    assert mid.truth.reps[0].t_start > mid.truth.lead["t_end"]

    walk = synthesize("deep_squat", reps=2, seed=1, start="walk_in", noise="none")
    lateral = walk.truth.positions[:, K["SpineBase"], 0]
    assert abs(lateral[0] - lateral[-1]) > 1.2
    assert abs(np.degrees(walk.truth.coordinate("pelvis_rotation")[0])) > 80.0
    assert walk.truth.lead["kind"] == "walk_in" and walk.truth.reps[0].t_start > walk.truth.lead["t_end"]
    # With the sensor's field of view, the subject is first out of view (no frame), then partly in view.
    seen = synthesize("deep_squat", reps=2, seed=1, start="walk_in", noise=noise_config("none", field_of_view=True))
    assert seen.truth.times[0] > 0.0
    assert (seen.recording.frames[0].tracking == TrackingState.INFERRED).any()
    assert (seen.recording.frames[-1].tracking == TrackingState.TRACKED).all()


def test_sit_to_stand_moves_the_pelvis_forward_and_up():
    truth = synthesize("sit_to_stand", reps=1, seed=2, noise="none", sway=0.0).truth
    rep = truth.reps[0]
    seated = truth.positions[np.argmin(np.abs(truth.times - rep.t_start)), K["SpineBase"]]
    standing = truth.positions[np.argmin(np.abs(truth.times - rep.t_peak)), K["SpineBase"]]
    assert standing[1] - seated[1] > 0.3  # up
    assert seated[2] - standing[2] > 0.2  # forward: toward the camera


def test_temporally_correlated_noise_has_the_configured_variance():
    variance = (0.0019, 0.0050, 0.0009)
    config = noise_config("none", noise_variance_m2=variance, time_constant_s=0.2)
    residual = _residual(synthesize("stepping", reps=20, seed=9, noise=config))
    measured = residual.reshape(-1, 3).var(axis=0)
    assert measured == pytest.approx(variance, rel=0.1)
    lag1 = np.mean(residual[1:] * residual[:-1], axis=(0, 1)) / np.mean(residual**2, axis=(0, 1))
    assert lag1 == pytest.approx([exp(-DT / 0.2)] * 3, abs=0.04)


def test_offsets_are_constant_per_session_and_partly_shared():
    sd = (0.03, 0.05, 0.02)
    config = noise_config("none", offset_sd_m=sd, shared_fraction=0.5)
    pooled = []
    for seed in range(8):
        result = synthesize("arm_raise", reps=1, seed=seed, noise=config)
        residual = _residual(result)
        assert np.allclose(residual, residual[0], atol=1e-12)  # constant over time
        assert np.allclose(residual[0], result.truth.offsets)
        pooled.append(result.truth.offsets)
    pooled = np.stack(pooled)  # (seeds, 25, 3)
    assert pooled.reshape(-1, 3).std(axis=0) == pytest.approx(sd, rel=0.35)
    # Half the variance is common to all joints of a session.
    within = pooled.var(axis=1).mean(axis=0)
    assert (within / np.square(sd)) == pytest.approx([0.5] * 3, abs=0.25)


def test_inferred_joints_are_noisier():
    config = noise_config(
        "none", noise_variance_m2=(0.0004,) * 3, inferred_factor=3.0, inferred_per_min=40.0, time_constant_s=0.1
    )
    result = synthesize("shoulder_abduction", reps=8, seed=4, noise=config)
    residual = _residual(result)
    tracking = np.stack([f.tracking for f in result.recording.frames])
    inferred = tracking == TrackingState.INFERRED
    assert 0.02 < inferred.mean() < 0.5
    ratio = residual[inferred].var() / residual[~inferred].var()
    assert ratio == pytest.approx(9.0, rel=0.35)


def test_joint_behind_the_trunk_is_occluded():
    joints = np.zeros((1, 25, 3))
    joints[0, :, 2] = 2.0
    joints[0, K["SpineBase"]] = [0.0, 0.0, 2.0]
    joints[0, K["SpineShoulder"]] = [0.0, 0.5, 2.0]
    joints[0, K["WristLeft"]] = [0.05, 0.2, 2.2]  # behind the trunk
    joints[0, K["WristRight"]] = [0.05, 0.2, 1.8]  # in front of it
    joints[0, K["HandLeft"]] = [0.5, 0.2, 2.2]  # behind, but beside it
    hidden = occluded(joints)[0]
    assert hidden[K["WristLeft"]] and not hidden[K["WristRight"]] and not hidden[K["HandLeft"]]
    assert not hidden[K["SpineBase"]]


def test_segment_lengths_wobble_only_when_asked():
    def thigh(noise):
        positions = synthesize("trunk_tilt_frontal", reps=4, seed=3, noise=noise).recording.positions()
        return np.linalg.norm(positions[:, K["HipRight"]] - positions[:, K["KneeRight"]], axis=-1)

    steady = thigh("none")
    assert np.ptp(steady) < 1e-9
    wobbly = thigh(noise_config("none", length_wobble=0.03))
    assert wobbly.std() / wobbly.mean() == pytest.approx(0.03, rel=0.5)


def test_sensor_artefacts_are_there_when_enabled_and_absent_when_disabled():
    busy = noise_config("paper", swaps_per_min=20.0, drop_rate=0.03, inferred_per_min=6.0)
    result = synthesize("stepping", reps=12, seed=21, noise=busy)
    truth, frames = result.truth, result.recording.frames
    assert truth.dropped_times.size > 0
    assert truth.times.size + truth.dropped_times.size == int(round(truth.times.max() / DT)) + 1
    jitter = result.recording.times - truth.times
    assert 0.0 < np.abs(jitter).max() <= DT / 3 + 1e-12
    assert np.all(np.diff(result.recording.times) > 0)
    tracking = np.stack([f.tracking for f in frames])
    assert (tracking == TrackingState.INFERRED).any()
    assert truth.swapped.any()
    # In a swapped frame the sensor's left knee is at the true right knee (plus the sensor's noise).
    k = np.flatnonzero(truth.swapped)[0]
    left_to_true_right = np.linalg.norm(frames[k].positions[K["KneeLeft"]] - truth.positions[k, K["KneeRight"]])
    left_to_true_left = np.linalg.norm(frames[k].positions[K["KneeLeft"]] - truth.positions[k, K["KneeLeft"]])
    assert left_to_true_right < left_to_true_left

    quiet = synthesize("stepping", reps=12, seed=21, noise="none")
    assert quiet.truth.dropped_times.size == 0 and not quiet.truth.swapped.any()
    assert np.array_equal(quiet.recording.times, quiet.truth.times)
    assert all((f.tracking == TrackingState.TRACKED).all() for f in quiet.recording.frames)

    # Each part has its own random stream: no swaps, otherwise the same recording.
    no_swaps = synthesize("stepping", reps=12, seed=21, noise=noise_config(busy, swaps_per_min=0.0))
    assert not no_swaps.truth.swapped.any()
    unswapped = ~truth.swapped
    assert np.array_equal(no_swaps.recording.positions()[unswapped], result.recording.positions()[unswapped])


def test_unknown_exercise_names_the_known_ones():
    with pytest.raises(ValueError, match=r"did you mean 'deep_squat'.*known exercises: squat_lateral_arms"):
        synthesize("deep_sqaut", reps=1)
    with pytest.raises(ValueError, match="unknown noise preset 'papr'"):
        synthesize("deep_squat", reps=1, noise="papr")
    with pytest.raises(ValueError, match="no style 'overhead'"):
        synthesize("arm_raise", reps=1, style="overhead")


def test_cli_writes_a_recording_and_truth_that_read_back(tmp_path, capsys):
    out, truth_path = tmp_path / "rec.jsonl", tmp_path / "truth.json"
    args = ["synth", "--exercise", "deep_squat", "--reps", "3", "--seed", "3", "--out", str(out)]
    assert main([*args, "--truth", str(truth_path), "--noise", "paper", "--height", "1.75", "--partial", "2"]) == 0
    recording = read_recording(out)
    obj = json.loads(truth_path.read_text())
    assert len(recording) == obj["frames"]["n"] == len(obj["frames"]["angles_deg"]["knee_angle_r"])
    assert [r["partial"] for r in obj["reps"]] == [False, True, False]
    assert {"t_start", "t_end", "side", "partial", "rom"} <= set(obj["reps"][0])
    assert obj["reps"][0]["rom"]["knee_angle_r"] > 90.0 and obj["reps"][1]["rom"]["knee_angle_r"] < 45.0
    assert set(obj["lengths_m"]) >= {"thigh_r", "shank_l", "trunk"}
    truth = Truth.load(truth_path)
    assert truth.params.shape == (len(recording), truth.n_coords + len(truth.length_names))
    assert truth.reps[1].partial
    # The file holds the session bit-exactly: the same as running the library with the CLI's choices.
    rerun = main([*args[:-1], str(tmp_path / "again.jsonl"), "--height", "1.75", "--partial", "2"])
    assert rerun == 0
    again = read_recording(tmp_path / "again.jsonl")
    assert np.array_equal(again.positions(), recording.positions(), equal_nan=True)
    assert "rep 2" in capsys.readouterr().out

    assert main(["synth", "--exercise", "hurdle_stp", "--out", str(out)]) == 2
    assert "did you mean 'hurdle_step'" in capsys.readouterr().err


def test_demo_prints_true_and_fitted_angles():
    out = io.StringIO()
    rms = run_demo(reps=1, noise="low", out=out)
    text = out.getvalue()
    assert "knee_r true/fit" in text and "RMS error" in text
    assert rms["knee_angle_r"] < 8.0 and rms["knee_angle_l"] < 8.0
