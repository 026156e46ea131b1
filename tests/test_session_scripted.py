"""Scripted sessions (kinescore.synth, the calibrated `kinect` noise preset) through the real Session: CEKF +
detector.

Each built-in exercise runs a session with varied tempi, pauses and ROMs, a partial repetition, its own
subject height and noise seed (kinescore.bench.accuracy.SCRIPTED_SESSIONS); counted repetitions must equal
the scripted ones, partials be flagged and each repetition's event come at most 0.5 s after its scripted
end. The `kinect` preset is the error model measured on UI-PRMD Kinect/Vicon pairs (docs/synth.md), the
target of issue 12; the ROM of the primary joint on these sessions is a benchmark (`kinescore bench
accuracy`, "Scripted sessions: ROM"), not a test. Where the filter's angles are not yet good enough the test
is marked xfail with what was measured (see the reasons).
"""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from kinescore.bench.accuracy import SCRIPTED_SESSIONS
from kinescore.exercise import RepCompleted
from kinescore.session import RepSummary, Session
from kinescore.synth import synthesize

NOISE = "kinect"
EXERCISES = SCRIPTED_SESSIONS


@dataclass
class Ran:
    truth: list
    reps: list[RepSummary]  # the session summary's repetitions, partial ones included
    event_time: dict[int, float]  # repetition index -> time of the frame that brought its rep_completed


def run_session(exercise: str, reps, seed: int, height: float, **synth) -> Ran:
    result = synthesize(exercise, reps, seed=seed, height_m=height, noise=NOISE, **synth)
    session = Session(exercise, height_m=height)
    event_time: dict[int, float] = {}
    for frame in result.recording.frames:
        for event in session.push(frame).events:
            if isinstance(event, RepCompleted):
                event_time[event.index] = frame.t
    return Ran(result.truth.reps, list(session.finish().reps), event_time)


# Measured failures with the current CEKF (strict xfails: one that starts passing fails the suite, so that
# its mark and its measured reason are removed rather than left to go stale). Each was checked against the
# detector run on the session's scripted (true) angles, which counts every one of them exactly: they are the
# filter's (measured with the filter of 4a7efaf, after the legs change 53c908e; hurdle_step's partial step,
# read as two humps by the filter of c2368d2, passes since).
# arm_raise's partial raise is counted since a restart fits by Levenberg-Marquardt (filter.restarts.restart_fit).
COUNT_FAILS: dict[str, str] = {
    "sit_to_stand": "filter: seated, the CEKF's knee flexion jumps between 105° and 148° (scripted 90°) for the "
    "first 2.6 s: no rest is seen and the first stand-up is not counted",
}
STILL_FAILS: dict[str, str] = {}
# Measured with the SpineBase shift on deep_squat and sit_to_stand (the Kinect's offset, which the kinect preset's
# session offsets carry too: the scripted pelvis tilt RMS error fell 29 -> 21° in deep_squat's counted session,
# which now passes, and 25 -> 15° in sit_to_stand's; sitting still for 10 s is no longer counted). sit_to_stand's
# mid start, lost with the shift alone (one long partial), is counted again with the neutral-lumbar prior
# (pelvis tilt RMS error 20 -> 6°, lumbar 23 -> 8°, knees 17 / 25°).
START_FAILS: dict[tuple[str, str], str] = {
    ("deep_squat", "walk_in"): "filter: standing, the CEKF's knee flexion reads 20–30° (scripted 3°; this session's "
    "drawn Kinect offsets put its raw standing knees at 20–40°), so the first squat's end level is not reached and "
    "2 of 3 are counted; without the shift one frame at 1.4° closed it",
}


def _marks(key, fails: dict) -> list:
    reason = fails.get(key)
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


@pytest.mark.parametrize("exercise", [pytest.param(e, marks=_marks(e, STILL_FAILS)) for e in EXERCISES])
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
