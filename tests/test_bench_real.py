"""`kinescore bench real` on a few UI-PRMD files (tests/data/uiprmd_bench): the sessions it builds, and that
the detector counts a real back-to-back session exactly, with nothing in a rest and events in time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kinescore.bench import real, real_files, real_judge, real_sessions
from kinescore.exercise import load_profile
from kinescore.model import BodyModel

DATA = Path(__file__).parent / "data" / "uiprmd_bench"


@pytest.fixture(scope="module")
def files():
    profile = load_profile("shoulder_scaption")
    model = BodyModel(profile.tuning.model_variant)
    reps = [
        real_files.load_file(DATA, "m10", 1, r, False, profile, model)
        for r in real_files.available(DATA, "m10", 1, False)
    ]
    return profile, model, reps


def test_leading_still_counts_frames_before_any_centre_moves():
    centres = np.zeros((10, 15, 3))
    centres[6:, 3, 1] = 0.05  # one centre moves 5 cm at frame 6
    assert real_files.leading_still(centres) == 6
    assert real_files.leading_still(np.zeros((4, 15, 3))) == 4


def test_ping_pong_plays_frames_forwards_and_back_without_a_jump():
    out = real_sessions._ping_pong(np.arange(3), 8)
    assert out.tolist() == [0, 1, 2, 1, 0, 1, 2, 1]
    assert np.all(np.abs(np.diff(out)) <= 1)


def test_roc_auc_counts_ties_half():
    assert real_judge.roc_auc([3, 4], [1, 2]) == 1.0
    assert real_judge.roc_auc([1], [1]) == 0.5
    assert real_judge.roc_auc([1, 2], [3]) == 0.0
    assert real_judge.roc_auc([], [1]) is None


def test_the_files_say_which_arm_moved_and_have_a_still_opening(files):
    _, _, reps = files
    assert len(reps) == 3
    assert all(f.side == "right" for f in reps)  # UI-PRMD's scaption raises the right arm
    assert all(f.vicon_rom["shoulder_elevation_r"] > 60 for f in reps)


def test_sessions_keep_the_recorded_frames_and_truth_spans(files):
    _, _, reps = files
    rng = np.random.default_rng(0)
    plain = real_sessions.build("back_to_back", reps, real_sessions.plan("back_to_back", reps, rng), "kinect")
    assert len(plain.times) == sum(f.kinect.n for f in reps)
    assert np.allclose(np.diff(plain.times), 1 / 30)
    assert np.array_equal(plain.centres[: reps[0].kinect.n], reps[0].kinect.centres, equal_nan=True)
    held = real_sessions.build("hold", reps, real_sessions.plan("hold", reps, rng), "kinect")
    extra = [(b.t_end - b.t_start) - (a.t_end - a.t_start) for a, b in zip(plain.truth, held.truth, strict=True)]
    assert all(real_sessions.HOLD_S[0] - 0.1 <= e <= real_sessions.HOLD_S[1] + 0.1 for e in extra)
    cut = real_sessions.build("mid_start", reps, real_sessions.plan("mid_start", reps, rng), "kinect")
    assert [t.counts for t in cut.truth] == [False, True, True]


def test_back_to_back_real_session_is_counted_exactly_and_in_time():
    result = real.bench_movement(DATA, "shoulder_scaption", (1,), kinds=("back_to_back", "rests"), devices=("kinect",))
    kinect = result["kinect"]
    assert kinect["sessions"] == 2
    assert kinect["exact_rate"] == 1.0, kinect["failed_sessions"]
    assert kinect["sides_right_on_exact"] == 1.0
    assert kinect["counted_in_rest"] == 0
    assert kinect["segmented_one_rate"] == 1.0, kinect["failed_segmented"]
    assert kinect["event_delay_s"]["max"] <= 0.5
    assert kinect["rom_error"]["n"] == 6


@pytest.mark.parametrize(
    ("option", "value", "named"),
    [
        ("--devices", "cekf", "kinect, vicon"),
        ("--kinds", "backtoback", "back_to_back"),
        ("--subjects", "one", "subject numbers"),
    ],
)
def test_a_mistyped_option_is_one_clear_line(tmp_path: Path, capsys, option: str, value: str, named: str) -> None:
    from kinescore.cli import main

    code = main(["bench", "real", "--data", str(tmp_path), option, value])
    err = capsys.readouterr().err
    assert code != 0 and named in err and "Traceback" not in err


def test_the_peak_of_a_stand_sit_stand_file_is_the_seated_bottom():
    """sit_to_stand rests at either end: its signal (minus the knee flexion) is largest standing, maybe at
    the file's very end; the peak is the frame farthest from the file's opening (the seated bottom)."""
    rate = 30.0
    phase = np.linspace(0.0, 1.0, 120)
    signal = -5.0 - 85.0 * np.sin(np.pi * phase) ** 2  # standing (-5), seated (-90) at frame ~60, standing
    signal[100:] += 4.0  # the person ends a little straighter than they began
    signal = np.concatenate([np.full(10, -5.0), signal])
    assert real_files.peak_frame(signal, rate, still=10) >= 110  # the largest value: the standing end
    bottom = real_files.peak_frame(signal, rate, still=10, either_end=True)
    assert abs(bottom - (10 + 60)) <= 3


def test_the_peak_of_a_negative_signal_is_its_top_not_the_file_ends():
    """shoulder_rotation's signal is minus the forearm elevation: -150 deg upright at rest, -75 at the
    peak. Smoothing with zero padding pulled both ends towards 0 and made frame 0 the 'peak' of every m09
    file (the mid_start sessions then were whole repetitions that must not count)."""
    phase = np.linspace(0.0, 1.0, 80)
    signal = -150.0 + 75.0 * np.sin(np.pi * phase) ** 2
    assert abs(real_files.peak_frame(signal, 30.0, still=4) - 40) <= 2


def test_the_peak_is_taken_on_the_signal_of_the_limb_that_moved():
    """A one-arm file's signal is that arm's (an upright forearm at rest reads -150 deg on
    shoulder_rotation's signal, a hanging one -25: the larger value frame by frame is the still arm's);
    a file where both moved, or a profile without that side's signal, keeps the frame-by-frame maximum."""
    from kinescore.exercise.signal import Signal

    profile = load_profile("shoulder_rotation")
    model = BodyModel(profile.tuning.model_variant)
    names = sorted(profile.exercise.coordinates_used())
    params = np.random.default_rng(4).normal(0.0, 0.6, (50, model.n_params))
    angles = real_files.angle_series(model, params, names)
    right, left = (np.asarray(Signal(profile.exercise.signal(s))(angles)) for s in ("right", "left"))
    assert np.allclose(real_files._signal_function(profile, model, names, "right")(params), right)
    assert np.allclose(real_files._signal_function(profile, model, names, "left")(params), left)
    assert np.allclose(real_files._signal_function(profile, model, names, "both")(params), np.maximum(right, left))


def test_an_incorrect_file_that_hardly_moved_need_not_be_found(files):
    """An incorrect repetition whose Vicon ROM stays under the profile's start level (UI-PRMD m03 s02
    e10_inc: the knees bend 15 deg against a 24 deg start) is judged right whether found or not."""
    import dataclasses

    profile, _, reps = files
    still = dataclasses.replace(reps[0], incorrect=True, vicon_rom=dict.fromkeys(reps[0].vicon_rom, 5.0))
    assert real_judge.reached_start(profile, reps[0]) and not real_judge.reached_start(profile, still)
    built = real_sessions.Built("rep", *([np.zeros(0)] * 4), [real_sessions.Truth(0.0, 2.0, still, True)], [])
    assert real_judge.judge(profile, built, []).exact


def _one_arm_raise_events():
    """The detector's events on a right-arm abduction alone (shoulder_abduction, sides: both)."""
    from kinescore.model import COORDINATE_NAMES

    profile = load_profile("shoulder_abduction")
    t = np.arange(int(5.5 * 30)) / 30
    raise_ = np.where((t >= 1.5) & (t < 4.5), 90.0 * np.sin(np.pi * (t - 1.5) / 3.0) ** 2, 0.0)
    detector = real_judge.RepetitionDetector(profile)
    events = []
    for i, ti in enumerate(t):
        angles = dict.fromkeys(COORDINATE_NAMES, 0.0) | {"arm_add_r": np.radians(-8.0 - raise_[i])}
        events += detector.update(float(ti), angles)
    events += detector.finish(float(t[-1]))
    return profile, events


@pytest.mark.parametrize(("truth_side", "right"), [("right", True), ("both", False), ("left", False)])
def test_a_one_arm_file_of_a_both_arms_exercise_is_judged_on_the_arm(truth_side: str, right: bool):
    profile, events = _one_arm_raise_events()
    assert real_judge.limbs_compared(profile) and not real_judge.limbs_compared(load_profile("deep_squat"))
    assert list(real_judge.seen_sides(events).values()) == ["right"]
    file = real_files.RepFile("m07_s01_e01", False, None, None, {}, {}, truth_side)  # type: ignore[arg-type]
    built = real_sessions.Built(
        "back_to_back",
        np.empty((0, 15, 3)),
        np.empty((0, 15)),
        np.empty((0, 0)),
        np.arange(5),
        [real_sessions.Truth(1.5, 4.5, file, True)],
        [],
    )
    judged = real_judge.judge(profile, built, events)
    assert judged.exact and judged.sides_seen == ["right"]
    assert judged.sides_right is right
