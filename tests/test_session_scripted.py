"""Scripted sessions (kinescore.synth, paper-level Kinect noise) through the real Session: CEKF + detector.

Each built-in exercise runs a session with varied tempi, pauses and ROMs, a partial repetition, its own
subject height and noise seed; counted repetitions must equal the scripted ones, partials be flagged
and each repetition's event come at most 0.5 s after its scripted end. Where the filter's angles are
not yet good enough the test is marked xfail with what was measured (see the reasons).
"""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from kinescore.exercise import RepCompleted
from kinescore.session import RepSummary, Session
from kinescore.synth import RepSpec, synthesize

EXERCISES = {
    # id: (seed, height, reps); each list holds one partial repetition
    "squat_lateral_arms": (2, 1.62, [RepSpec(), RepSpec(duration_s=5.0), RepSpec(partial=True), RepSpec(pause_s=0.0)]),
    "stepping": (2, 1.80, [RepSpec(), RepSpec(), RepSpec(partial=True), RepSpec(), RepSpec()]),
    "trunk_tilt_sagittal": (1, 1.70, [RepSpec(), RepSpec(partial=True), RepSpec(rom_scale=0.9), RepSpec()]),
    "trunk_tilt_frontal": (2, 1.75, [RepSpec(), RepSpec(), RepSpec(partial=True), RepSpec(), RepSpec()]),
    "deep_squat": (2, 1.58, [RepSpec(), RepSpec(duration_s=3.0), RepSpec(partial=True), RepSpec(pause_s=2.5)]),
    "shoulder_abduction": (1, 1.85, [RepSpec(), RepSpec(), RepSpec(partial=True), RepSpec(duration_s=4.5)]),
    "arm_raise": (2, 1.66, [RepSpec(), RepSpec(partial=True), RepSpec(), RepSpec()]),
    "sit_to_stand": (1, 1.72, [RepSpec(), RepSpec(), RepSpec(partial=True), RepSpec(pause_s=0.5)]),
    "hurdle_step": (2, 1.68, [RepSpec(), RepSpec(), RepSpec(partial=True), RepSpec(), RepSpec()]),
}
# Measured with the CEKF and tuning_profiles/*.json of 2026-12-13 (axial-rotation σ² of deep_squat,
# sit_to_stand and shoulder_abduction by eq. 7; see docs/accuracy.md). What fails here fails on the angles
# that the Kinect-like joint centres allow: with noise="none" the same sessions count exactly.
# Empty: trunk_tilt_frontal's partial side bend (read 18.1° above rest against the partial level 18° with the
# mean-smoothed signal) is partial with the detector's median smoothing (issue 12).
FILTER_LIMITED: dict[str, str] = {}
ROM_ERROR = {
    "deep_squat": "CEKF knee_angle_r ROM −18/+2/−4° off the truth (rep 0 reads ~15° low over the whole 1 s at the "
    "bottom); the raw Kinect hip-knee-ankle angle over that repetition is itself −8° off (ROM 108.6° vs 117°): "
    "per-joint camera-fixed offsets change the angle with the pose; noise='none' gives +2.7°",
    "sit_to_stand": "CEKF knee_angle_r ROM +9/+18/+16° off the truth; the raw Kinect hip-knee-ankle angle is "
    "+14/+15/+15° off (the camera-fixed offsets make the seated knee read ~97°), and with noise='none' the filter "
    "still overshoots both ends of the stand-up: +5.0/+4.9/+5.0°",
}


@dataclass
class Ran:
    truth: list
    reps: list[RepSummary]  # the session summary's repetitions, partial ones included
    event_time: dict[int, float]  # repetition index -> time of the frame that brought its rep_completed


def run_session(exercise: str, reps, seed: int, height: float, **synth) -> Ran:
    result = synthesize(exercise, reps, seed=seed, height_m=height, **synth)
    session = Session(exercise, height_m=height)
    event_time: dict[int, float] = {}
    for frame in result.recording.frames:
        for event in session.push(frame).events:
            if isinstance(event, RepCompleted):
                event_time[event.index] = frame.t
    return Ran(result.truth.reps, list(session.finish().reps), event_time)


# Measured failures with the current CEKF (strict xfails: one that starts passing fails the suite, so that
# its mark and its measured reason are removed rather than left to go stale).
# Empty today. stepping passes with the filter of commit 95eaa47 (the partial step's event 0.14 s after its end)
# but hangs on the filter's numerics: with that of 32b2e1c the event came 0.63 s after (limit 0.5 s).
COUNT_FAILS: dict[str, str] = {}
STILL_FAILS: dict[str, str] = {}
START_FAILS: dict[tuple[str, str], str] = {}


def _marks(key, fails: dict, limited: bool = True) -> list:
    exercise = key[0] if isinstance(key, tuple) else key
    reason = fails.get(key) or (FILTER_LIMITED.get(exercise) if limited else None)
    return [pytest.mark.xfail(reason=reason, strict=True)] if reason else []


@pytest.fixture(scope="module")
def sessions() -> dict[str, Ran]:
    return {}


def ran(sessions: dict[str, Ran], exercise: str) -> Ran:
    if exercise not in sessions:
        seed, height, reps = EXERCISES[exercise]
        sessions[exercise] = run_session(exercise, reps, seed, height)
    return sessions[exercise]


@pytest.mark.parametrize("exercise", [pytest.param(e, marks=_marks(e, COUNT_FAILS)) for e in EXERCISES])
def test_counts_partials_and_event_delay(sessions, exercise) -> None:
    got = ran(sessions, exercise)
    assert [(r.side, r.partial) for r in got.reps] == [(t.side, t.partial) for t in got.truth]
    for rep, truth in zip(got.reps, got.truth, strict=True):
        assert got.event_time[rep.index] - truth.t_end <= 0.5, (rep.index, truth.t_end)
        assert abs(rep.t_start - truth.t_start) < 1.0  # a minimum-jerk start leaves rest slowly


@pytest.mark.parametrize(
    "exercise",
    [
        pytest.param(e, marks=_marks(e, ROM_ERROR, limited=False))
        for e in ("deep_squat", "sit_to_stand", "trunk_tilt_sagittal")
    ],
)
def test_rom_of_the_primary_joint_within_5_degrees(sessions, exercise) -> None:
    got = ran(sessions, exercise)
    for rep, truth in zip(got.reps, got.truth, strict=True):
        if not truth.partial:
            assert rep.rom[truth.primary] == pytest.approx(truth.rom_deg[truth.primary], abs=5.0)


@pytest.mark.parametrize("exercise", [pytest.param(e, marks=_marks(e, STILL_FAILS, limited=False)) for e in EXERCISES])
def test_standing_still_for_10_s_gives_no_repetition(exercise) -> None:
    got = run_session(exercise, [], seed=7, height=1.7, lead_in_s=10.0)
    assert got.reps == []


@pytest.mark.parametrize(
    ("exercise", "start"),
    [
        pytest.param(e, s, marks=_marks((e, s), START_FAILS))
        for e in ("deep_squat", "stepping", "sit_to_stand")
        for s in ("mid", "walk_in")
    ],
)
def test_mid_movement_and_walk_in_starts_are_not_counted(exercise, start) -> None:
    got = run_session(exercise, 3, seed=4, height=1.75, start=start)
    assert [(r.side, r.partial) for r in got.reps] == [(t.side, t.partial) for t in got.truth]
