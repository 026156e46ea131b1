"""Repetition detection, ROM and scores on scripted joint-angle signals (no filter involved).

Each scenario scripts repetitions as raised-cosine excursions (optionally with a plateau for holds) of
the exercise's joints, with varied tempi, pauses, amplitudes, partial repetitions and seeded noise, and
checks what the streaming detector reports against the script.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from kinescore.exercise import (
    HoldAchieved,
    OwnHistory,
    RepCompleted,
    RepetitionDetector,
    RepStarted,
    SetCompleted,
    load_profile,
)
from kinescore.exercise.events import SidesMismatch
from kinescore.exercise.feedback import Feedback
from kinescore.model import COORDINATE_NAMES

RATE = 30.0
Pose = Callable[[str, np.ndarray], dict[str, np.ndarray]]


@dataclass
class Scripted:
    side: str
    t_start: float
    t_end: float
    amplitude: float  # deg, of the primary joint


@dataclass
class Run:
    events: list
    reps: list[RepCompleted]
    truth: list[Scripted]
    detector: RepetitionDetector
    times: np.ndarray


def _bump(phase: np.ndarray, hold: float) -> np.ndarray:
    """0 -> 1 -> 0 over phase in [0, 1); a plateau over the middle `hold` fraction."""
    rise = (1.0 - hold) / 2.0
    out = np.ones_like(phase)
    up, down = phase < rise, phase > 1.0 - rise
    out[up] = (1 - np.cos(np.pi * phase[up] / rise)) / 2
    out[down] = (1 + np.cos(np.pi * (phase[down] - (1 - rise)) / rise)) / 2
    return out


def script(plan, pose: Pose, rest: dict[str, float] | None = None, noise: float = 0.0, seed: int = 0):
    """plan: ("rest", seconds) or ("rep", seconds, side, amplitude_deg[, hold_fraction]) entries.

    Returns the sample times, the angle dicts (rad) and the scripted repetitions."""
    n = int(round(sum(step[1] for step in plan) * RATE))
    t = np.arange(n) / RATE
    level = {side: np.zeros(n) for side in ("left", "right", "both")}
    truth, start = [], 0.0
    for step in plan:
        duration = step[1]
        if step[0] == "rep":
            side, amplitude = step[2], step[3]
            hold = step[4] if len(step) > 4 else 0.0
            inside = (t >= start) & (t < start + duration)
            level[side][inside] += amplitude * _bump((t[inside] - start) / duration, hold)
            truth.append(Scripted(side, start, start + duration, amplitude))
        start += duration
    rng = np.random.default_rng(seed)
    angles = {c: np.full(n, (rest or {}).get(c, 0.0)) for c in COORDINATE_NAMES}
    for side, values in level.items():
        for name, contribution in pose(side, values).items():
            angles[name] = angles[name] + contribution
    radians = {c: np.radians(v + noise * rng.standard_normal(n)) for c, v in angles.items()}
    samples = [{c: float(radians[c][i]) for c in COORDINATE_NAMES} for i in range(n)]
    return t, samples, truth


def run(profile_id: str, plan, pose: Pose, overrides=(), **kwargs) -> Run:
    t, samples, truth = script(plan, pose, **kwargs)
    detector = RepetitionDetector(load_profile(profile_id, dict(overrides)))
    events = []
    for ti, sample in zip(t, samples, strict=True):
        for event in detector.update(float(ti), sample):
            assert event.t == pytest.approx(float(ti))
            events.append(event)
    events += detector.finish(float(t[-1]))
    return Run(events, [e for e in events if isinstance(e, RepCompleted)], truth, detector, t)


def squat_pose(side: str, level: np.ndarray) -> dict[str, np.ndarray]:
    return {"knee_angle_r": level, "knee_angle_l": level, "hip_flexion_r": 0.9 * level, "hip_flexion_l": 0.9 * level}


def stepping_pose(side: str, level: np.ndarray) -> dict[str, np.ndarray]:
    s = "r" if side == "right" else "l"
    return {f"hip_flexion_{s}": level, f"knee_angle_{s}": 1.2 * level}


def frontal_tilt_pose(side: str, level: np.ndarray) -> dict[str, np.ndarray]:
    sign = 1.0 if side == "right" else -1.0
    return {"lumbar_bending": sign * level, "pelvis_list": sign * 0.1 * level}


def abduction_pose(side: str, level: np.ndarray) -> dict[str, np.ndarray]:
    return {"arm_add_r": -level, "arm_add_l": -level}


def sit_to_stand_pose(side: str, level: np.ndarray) -> dict[str, np.ndarray]:
    return {"knee_angle_r": -level, "knee_angle_l": -level, "hip_flexion_r": -level, "hip_flexion_l": -level}


def varied_plan(rng: np.random.Generator, n: int, sides, amplitudes, tempo, partial_every: int = 0):
    """A resting start, then n repetitions with random tempo, pauses (including none) and amplitude."""
    plan: list = [("rest", 1.5)]
    for i in range(n):
        side = sides[i % len(sides)]
        partial = partial_every and i % partial_every == partial_every - 1
        amplitude = amplitudes[2] if partial else rng.uniform(amplitudes[0], amplitudes[1])
        plan.append(("rep", rng.uniform(*tempo), side, amplitude))
        plan.append(("rest", float(rng.choice([0.0, 0.3, 1.0, 2.0]))))
    plan.append(("rest", 1.0))
    return plan


def check_counts(result: Run, partial_below: float, rom_joint: Callable[[str], str], rom_tolerance: float):
    assert len(result.reps) == len(result.truth), [(r.t_start, r.t_end) for r in result.reps]
    for rep, truth in zip(result.reps, result.truth, strict=True):
        assert rep.side == truth.side
        assert rep.partial == (truth.amplitude < partial_below), (rep, truth)
        assert rep.rom[rom_joint(rep.side)] == pytest.approx(truth.amplitude, abs=rom_tolerance)
        assert rep.t_start == pytest.approx(truth.t_start, abs=0.45)
        assert rep.t_start < rep.t_peak < rep.t_end
        # The event comes at most 0.5 s after the scripted end of the movement.
        assert rep.t - truth.t_end <= 0.5
    full = [t for t in result.truth if t.amplitude >= partial_below]
    for side in {t.side for t in result.truth}:
        assert result.detector.counts[side] == sum(1 for t in full if t.side == side)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_deep_squat_clean_counts_partials_and_rom_within_1_degree(seed):
    rng = np.random.default_rng(seed)
    plan = varied_plan(rng, 6 + seed * 3, ["both"], (85, 125, 45), (1.6, 5.0), partial_every=4)
    result = run("deep_squat", plan, squat_pose, rest={"knee_angle_r": 4, "knee_angle_l": 2})
    check_counts(result, partial_below=0.6 * 110, rom_joint=lambda side: "knee_angle_r", rom_tolerance=1.0)
    hip = [rep.rom["hip_flexion_l"] for rep in result.reps]
    assert hip == pytest.approx([0.9 * t.amplitude for t in result.truth], abs=1.0)


@pytest.mark.parametrize("seed", [3, 4])
def test_deep_squat_counts_exactly_with_noise_and_smaller_amplitude(seed):
    """3° of noise on every angle, repetitions 15% smaller than the target (as the filter shrinks them)."""
    rng = np.random.default_rng(seed)
    plan = varied_plan(rng, 8, ["both"], (0.85 * 100, 0.85 * 120, 40), (1.6, 5.0), partial_every=3)
    result = run("deep_squat", plan, squat_pose, noise=3.0, seed=seed)
    check_counts(result, partial_below=0.6 * 110, rom_joint=lambda side: "knee_angle_r", rom_tolerance=7.0)
    errors = [rep.rom["knee_angle_r"] - t.amplitude for rep, t in zip(result.reps, result.truth, strict=True)]
    assert abs(float(np.mean(errors))) < 3.0


@pytest.mark.parametrize("profile_id", ["deep_squat", "stepping", "trunk_tilt_frontal", "shoulder_abduction"])
def test_standing_still_for_10_s_gives_no_repetition(profile_id):
    t, samples, _ = script([("rest", 10.0)], squat_pose, noise=4.0, seed=7)
    detector = RepetitionDetector(load_profile(profile_id))
    events = [e for ti, s in zip(t, samples, strict=True) for e in detector.update(float(ti), s)]
    assert all(detector.baseline_deg(d.side) is not None for d in detector.sides)  # rest was seen
    assert events + detector.finish(float(t[-1])) == []


def test_start_mid_movement_is_not_counted():
    # The recording opens halfway down a squat and rises to rest: that partial movement must not count.
    plan = [("rep", 3.0, "both", 100.0), ("rest", 1.5), ("rep", 3.0, "both", 100.0), ("rest", 1.0)]
    t, samples, truth = script(plan, squat_pose)
    start = int(1.2 * RATE)
    detector = RepetitionDetector(load_profile("deep_squat"))
    events = [e for ti, s in zip(t[start:], samples[start:], strict=True) for e in detector.update(float(ti), s)]
    events += detector.finish(float(t[-1]))
    reps = [e for e in events if isinstance(e, RepCompleted)]
    assert len(reps) == 1 and reps[0].t_start == pytest.approx(truth[1].t_start, abs=0.2)
    assert detector.counts == {"both": 1}


def test_walking_into_view_is_not_counted():
    """Steps (alternating hip and knee swings) before the person stands still: only later squats count."""

    def pose(side, level):
        return squat_pose(side, level) if side == "both" else stepping_pose(side, level)

    walk = [("rep", 0.55, "right" if i % 2 else "left", 30.0) for i in range(8)]
    plan = walk + [("rest", 1.5), ("rep", 3.0, "both", 100.0), ("rest", 0.5), ("rep", 2.5, "both", 95.0), ("rest", 1)]
    result = run("deep_squat", plan, pose, noise=2.0, seed=3)
    assert [r.partial for r in result.reps] == [False, False]
    assert result.reps[0].t_start > 4.0


def test_end_mid_movement_reports_an_interrupted_partial():
    plan = [("rest", 1.5), ("rep", 3.0, "both", 100.0), ("rest", 0.5), ("rep", 3.0, "both", 100.0)]
    t, samples, truth = script(plan, squat_pose)
    stop = int((truth[1].t_start + 1.5) * RATE)  # at the bottom of the second squat
    detector = RepetitionDetector(load_profile("deep_squat"))
    events = [e for ti, s in zip(t[:stop], samples[:stop], strict=True) for e in detector.update(float(ti), s)]
    events += detector.finish(float(t[stop - 1]))
    reps = [e for e in events if isinstance(e, RepCompleted)]
    assert [(r.partial, r.interrupted) for r in reps] == [(False, False), (True, True)]
    assert detector.counts == {"both": 1}


def test_stepping_counts_each_side_with_noise():
    rng = np.random.default_rng(11)
    plan = varied_plan(rng, 10, ["right", "left"], (42, 60, 22), (0.9, 2.0), partial_every=5)
    result = run("stepping", plan, stepping_pose, noise=3.0, seed=11)
    check_counts(result, partial_below=0.6 * 50, rom_joint=lambda side: f"hip_flexion_{side[0]}", rom_tolerance=6.0)
    assert all(r.side in ("left", "right") for r in result.reps)
    # A right step is judged on the right leg only: its left hip barely moves.
    right = next(r for r in result.reps if r.side == "right" and not r.partial)
    assert right.rom["hip_flexion_l"] < 12.0


def test_trunk_tilt_frontal_mirror_sides_and_symmetry_part():
    plan = [("rest", 1.5)]
    for amplitude in (30, 30, 32, 12, 28, 29):  # right/left alternating; the left one of 12° is half-hearted
        plan += [("rep", 3.0, "right" if len(plan) % 4 == 1 else "left", amplitude), ("rest", 0.8)]
    result = run("trunk_tilt_frontal", plan, frontal_tilt_pose)
    check_counts(result, partial_below=0.6 * 30, rom_joint=lambda side: "lumbar_bending", rom_tolerance=1.0)
    sides = [r.side for r in result.reps]
    assert sides == ["right", "left", "right", "left", "right", "left"]
    assert result.reps[0].score.symmetry is None  # nothing on the other side yet
    assert result.reps[1].score.symmetry == pytest.approx(100.0, abs=1.0)


def torso_rotation_pose(side: str, level: np.ndarray) -> dict[str, np.ndarray]:
    sign = 1.0 if side == "left" else -1.0  # lumbar_rotation and pelvis_rotation are positive to the left
    return {"lumbar_rotation": sign * level, "pelvis_rotation": sign * 0.2 * level}


@pytest.mark.parametrize("rest_between_sides", [False, True])
def test_torso_rotation_turns_from_one_side_straight_into_the_other(rest_between_sides):
    # KERAAL's torso rotation (RTK): a turn to the left, then through the middle straight into the right,
    # which begins 0.3 s before the left one is over (a negative rest: the two overlap), as that trial does.
    plan = [("rest", 1.5), ("rep", 2.0, "left", 45.0), ("rest", -0.3), ("rep", 2.0, "right", 45.0), ("rest", 1.0)]
    plan += [("rep", 2.0, "left", 40.0), ("rest", 0.8), ("rep", 2.0, "right", 40.0), ("rest", 1.0)]
    overrides = {"repetition.rest_between_sides": rest_between_sides}
    result = run("torso_rotation", plan, torso_rotation_pose, overrides=overrides)
    if not rest_between_sides:  # the profile as shipped
        assert [(r.side, r.partial) for r in result.reps] == [(t.side, False) for t in result.truth]
        assert result.detector.counts == {"left": 2, "right": 2}
        for rep, truth in zip(result.reps, result.truth, strict=True):
            assert rep.t_start == pytest.approx(truth.t_start, abs=0.45) and rep.t - truth.t_end <= 0.5
        # Apart, each turn's ROM is its own; the overlapping left one also spans the right's first degrees.
        assert [round(r.rom["lumbar_rotation"]) for r in result.reps[2:]] == [40, 40]
    else:  # a side lunge's rule: the right turn that follows the left at once is taken for the left's return
        assert [r.side for r in result.reps] == ["left", "left", "right"]


def test_shoulder_abduction_signal_is_the_arm_elevation_and_compensation_costs_points():
    plan = [("rest", 1.5), ("rep", 3.0, "both", 90.0), ("rest", 1.0), ("rep", 3.0, "both", 90.0), ("rest", 1.0)]

    def leaning(side, level):
        pose = abduction_pose(side, level)
        pose["lumbar_bending"] = np.where(np.arange(level.size) / RATE > 5.0, 0.25 * level, 0.0)
        return pose

    result = run("shoulder_abduction", plan, leaning, rest={"arm_add_r": -8, "arm_add_l": -6})
    assert [r.partial for r in result.reps] == [False, False]
    clean, leant = result.reps
    assert clean.rom["arm_add_r"] == pytest.approx(90.0, abs=1.0)
    # The signal is the arm's elevation: a pure abduction from 8° to 98° raises it by the same 90°.
    assert clean.rom["shoulder_elevation_r"] == pytest.approx(90.0, abs=1.0)
    assert clean.score.penalties == []
    assert [p.name for p in leant.score.penalties] == ["trunk_side_bend"]
    assert leant.score.penalties[0].excursion == pytest.approx(22.5, abs=1.0)
    assert leant.score.total == pytest.approx(clean.score.total - 10.0, abs=0.5)


def test_sit_to_stand_rests_seated():
    rng = np.random.default_rng(5)
    plan = varied_plan(rng, 5, ["both"], (80, 95, 35), (2.0, 4.0), partial_every=4)
    seated = {"knee_angle_r": 95, "knee_angle_l": 90, "hip_flexion_r": 90, "hip_flexion_l": 90}
    result = run("sit_to_stand", plan, sit_to_stand_pose, rest=seated, noise=2.0, seed=5)
    check_counts(result, partial_below=0.6 * 80, rom_joint=lambda side: "knee_angle_l", rom_tolerance=5.0)


def test_sit_to_stand_from_standing_counts_sit_down_and_stand_up():
    """UI-PRMD's sit-to-stands start and end standing: the far end of the movement is a rest too."""
    rng = np.random.default_rng(6)
    plan = varied_plan(rng, 5, ["both"], (80, 95, 35), (2.0, 4.0), partial_every=4)
    standing = {"knee_angle_r": 4, "knee_angle_l": 2}
    result = run("sit_to_stand", plan, squat_pose, rest=standing, noise=2.0, seed=6)
    check_counts(result, partial_below=0.6 * 80, rom_joint=lambda side: "knee_angle_l", rom_tolerance=5.0)


def test_one_arm_in_a_both_arms_exercise_is_counted_and_reported():
    """shoulder_abduction counts both arms; a person raising the right arm alone does a full raise of that
    arm, not half of a two-arm one (the mean of both arms), and is told the sides do not match."""

    def right_arm(side, level):
        return {"arm_add_r": -level}

    # (The mean of both arms starts a repetition: a one-arm raise is seen from 2 x 30 % of the target, about
    # the partial level, so a one-arm partial raise is not seen at all.)
    plan = [("rest", 1.5), ("rep", 3.0, "both", 90.0), ("rest", 1.0), ("rep", 3.0, "both", 70.0), ("rest", 1.0)]
    result = run("shoulder_abduction", plan, right_arm, rest={"arm_add_r": -8, "arm_add_l": -6}, noise=1.0)
    assert [r.partial for r in result.reps] == [False, False]
    assert result.reps[0].amplitude == pytest.approx(90.0, abs=3.0)
    assert result.reps[0].score.rom == pytest.approx(100.0, abs=3.0)  # judged on the arm that moved
    mismatches = [e for e in result.events if isinstance(e, SidesMismatch)]
    assert [(e.index, e.expected, e.seen) for e in mismatches] == [(1, "both", "right"), (2, "both", "right")]
    # Both arms raised: no mismatch.
    both = run("shoulder_abduction", plan[:3], abduction_pose, noise=1.0)
    assert [r.partial for r in both.reps] == [False]
    assert not any(isinstance(e, SidesMismatch) for e in both.events)


def test_both_arms_in_an_alternating_exercise_are_reported():
    plan = [("rest", 1.5), ("rep", 3.0, "right", 90.0), ("rest", 1.0), ("rep", 3.0, "both", 90.0), ("rest", 1.0)]

    def pose(side, level):
        arms = ("r", "l") if side == "both" else (side[0],)
        return {f"arm_add_{a}": -level for a in arms}

    t, samples, _ = script(plan, pose, noise=1.0)
    alternating = load_profile("shoulder_abduction").exercise.model_copy(update={"sides": "alternating"})
    detector = RepetitionDetector(alternating)
    events = [e for ti, sample in zip(t, samples, strict=True) for e in detector.update(float(ti), sample)]
    events += detector.finish(float(t[-1]))
    reps = [e for e in events if isinstance(e, RepCompleted)]
    assert [(r.side, r.partial) for r in reps][0] == ("right", False) and not reps[1].partial
    assert [(e.index, e.seen) for e in events if isinstance(e, SidesMismatch)] == [(reps[1].index, "both")]


def test_return_of_one_side_is_not_a_start_of_the_other():
    """A side lunge pushes back with the other knee still bent: the knee difference swings past rest to the
    other side's direction. That swing is the return of this repetition, not a repetition of the other side."""

    def lunge(side, level):
        # The right knee bends 100°, the left 40°; on the way back the right straightens first.
        return {"knee_angle_r": level, "knee_angle_l": 0.4 * level}

    rng = np.random.default_rng(2)
    plan: list = [("rest", 1.5)]
    for _ in range(4):
        plan += [("rep", float(rng.uniform(2.0, 3.0)), "right", 100.0), ("rest", 0.5)]
    t, samples, truth = script(plan, lunge, noise=1.0, seed=2)
    for i, ti in enumerate(t):  # the return: 0.6 s after each repetition's end the left knee is still bent
        for rep in truth:
            if rep.t_end - 0.3 <= ti < rep.t_end + 0.3:
                samples[i]["knee_angle_l"] += math.radians(35.0 * math.cos(math.pi * (ti - rep.t_end) / 0.6))
    detector = RepetitionDetector(load_profile("side_lunge"))
    events = [e for ti, sample in zip(t, samples, strict=True) for e in detector.update(float(ti), sample)]
    events += detector.finish(float(t[-1]))
    assert [(r.side, r.partial) for r in events if isinstance(r, RepCompleted)] == [("right", False)] * 4


def test_first_side_lunge_without_rest_counts_though_the_pelvis_travels():
    """No rest before the first repetition: a side lunge takes the pelvis 30 cm sideways and back, which is
    not walking in (the first repetition is believed once the pelvis is back where it started)."""

    def lunge(side, level):
        # knee difference rises by `level`; the pelvis goes out 0.3 m and back (script() reads degrees)
        return {"knee_angle_r": level, "pelvis_tz": math.degrees(0.3) * level / 100.0}

    plan = [("rep", 2.5, "right", 100.0)] * 3 + [("rest", 1.0)]
    t, samples, truth = script(plan, lunge, noise=1.0, seed=4)
    start = int(1.25 * RATE)  # at the peak of the first: only the next two are whole
    detector = RepetitionDetector(load_profile("side_lunge"))
    events = [e for ti, s in zip(t[start:], samples[start:], strict=True) for e in detector.update(float(ti), s)]
    events += detector.finish(float(t[-1]))
    reps = [e for e in events if isinstance(e, RepCompleted)]
    assert [(r.side, r.partial) for r in reps] == [("right", False)] * 2
    assert reps[0].t_start == pytest.approx(truth[1].t_start, abs=0.3)
    started = [e for e in events if isinstance(e, RepStarted)]
    assert [e.index for e in started] == [r.index for r in reps]  # the first one announced at its end

    # Walking away during a movement (the pelvis does not come back): not a repetition.
    def walk_off(side, level):
        return {"knee_angle_r": level, "pelvis_tz": math.degrees(0.3) * np.minimum(level, 50.0) / 50.0}

    t, samples, _ = script([("rep", 2.5, "right", 100.0)] * 2 + [("rest", 1.0)], walk_off, noise=1.0, seed=4)
    shifted = [{**sample, "pelvis_tz": sample["pelvis_tz"] + 0.01 * i} for i, sample in enumerate(samples)]
    detector = RepetitionDetector(load_profile("side_lunge"))
    events = [e for ti, s in zip(t[start:], shifted[start:], strict=True) for e in detector.update(float(ti), s)]
    events += detector.finish(float(t[-1]))
    assert [e for e in events if isinstance(e, RepCompleted)] == []


def test_arm_raise_front_or_side_with_hold():
    def pose(side, level):
        # Odd seconds of the script raise the arms in front, the others to the side.
        n = level.size
        front = (np.arange(n) // int(6 * RATE)) % 2 == 0
        return {
            "arm_flex_r": np.where(front, level, 0.0),
            "arm_flex_l": np.where(front, level, 0.0),
            "arm_add_r": np.where(front, 0.0, -level),
            "arm_add_l": np.where(front, 0.0, -level),
        }

    plan = [("rest", 1.5)]
    for _ in range(4):
        plan += [("rep", 4.5, "both", 150.0, 0.4), ("rest", 1.5)]
    result = run("arm_raise", plan, pose)
    assert [r.partial for r in result.reps] == [False] * 4
    holds = [e for e in result.events if isinstance(e, HoldAchieved)]
    assert len(holds) == 4 and all(h.hold_time >= 1.0 for h in holds)
    assert all(r.held >= 1.0 and r.score.hold == 100.0 for r in result.reps)
    # The amplitude comes from a wider peak-preserving smoothing than ROM: within about 1 % of the truth.
    assert [r.amplitude for r in result.reps] == pytest.approx([150.0] * 4, abs=2.0)


def test_events_started_completed_and_set():
    plan = [("rest", 1.5)] + [("rep", 2.5, "both", 100.0), ("rest", 0.5)] * 4
    result = run("deep_squat", plan, squat_pose, overrides={"reps": 3})
    kinds = [e.type for e in result.events]
    assert kinds.count("rep_started") == 4 and kinds.count("rep_completed") == 4
    started = [e for e in result.events if isinstance(e, RepStarted)]
    assert [e.index for e in started] == [r.index for r in result.reps] == [1, 2, 3, 4]
    sets = [e for e in result.events if isinstance(e, SetCompleted)]
    assert len(sets) == 1 and sets[0].reps == 3
    third = [i for i, kind in enumerate(kinds) if kind == "rep_completed"][2]
    assert kinds.index("set_completed") == third + 1
    # Every rep_started comes before its rep_completed, and the events serialise to JSON.
    for rep in result.reps:
        assert kinds.index("rep_started") <= result.events.index(rep)
        assert RepCompleted.model_validate_json(rep.model_dump_json()) == rep


def test_tempo_part_of_the_score():
    plan = [("rest", 1.5), ("rep", 4.0, "both", 110.0), ("rest", 1.0), ("rep", 1.6, "both", 110.0), ("rest", 1.0)]
    on_time, rushed = run("deep_squat", plan, squat_pose).reps
    assert on_time.score.tempo == 100.0
    assert rushed.score.tempo < 50.0
    assert on_time.score.total > rushed.score.total


def test_tempo_against_the_persons_own_first_repetitions():
    """tempo_own_reps = 3: the first three repetitions are scored against the profile's 4 s, the ones after
    against the median of theirs (2 s): a 2 s squat is then on time and a 3 s one too slow. Durations
    given as earlier ones (a calibration before the stream) set the target from the first repetition."""
    reps_2s = [step for _ in range(4) for step in (("rep", 2.0, "both", 110.0), ("rest", 1.0))]
    plan = [("rest", 1.5), *reps_2s, ("rep", 3.0, "both", 110.0), ("rest", 1.0)]
    overrides = {"tempo": 4.0, "tempo_own_reps": 3, "tempo_tolerance": 0.15}
    result = run("deep_squat", plan, squat_pose, overrides=overrides.items())
    tempo = [rep.score.tempo for rep in result.reps]
    assert len(tempo) == 5 and max(tempo[:3]) < 25.0
    assert tempo[3] == 100.0 and tempo[4] < 70.0
    earlier = [rep.duration for rep in result.reps[:3]]
    t, samples, _ = script(plan[:3], squat_pose)
    detector = RepetitionDetector(load_profile("deep_squat", overrides), OwnHistory(durations=earlier))
    events = [e for ti, sample in zip(t, samples, strict=True) for e in detector.update(float(ti), sample)]
    first = [e for e in events + detector.finish(float(t[-1])) if isinstance(e, RepCompleted)]
    assert first[0].score.tempo == 100.0


def test_compensations_against_the_persons_own_first_repetitions():
    """compensation_own_reps = 3: a person whose trunk reads 10 deg of forward lean in every squat is not
    judged on the first three (their own is not known yet), nor flagged on the fourth (the median of theirs
    is 10: 14 allowed), and the fifth, at 20 deg, is flagged against that own threshold."""
    plan = [("rest", 1.5)] + [step for _ in range(5) for step in (("rep", 2.5, "both", 110.0), ("rest", 1.0))]
    fifth = 1.5 + 4 * 3.5

    def leaning(side, level):
        pose = squat_pose(side, level)
        t = np.arange(level.size) / RATE
        pose["lumbar_extension"] = -np.where(t > fifth, 20.0, 10.0) * level / 110.0
        return pose

    overrides = {"compensation_own_reps": 3, "compensations.trunk_forward_lean.threshold_deg": 4.0}
    result = run("deep_squat", plan, leaning, overrides=overrides.items())
    flagged = [[p for p in rep.score.penalties if p.name == "trunk_forward_lean"] for rep in result.reps]
    assert len(flagged) == 5 and not any(flagged[:4])
    assert flagged[4] and flagged[4][0].threshold == pytest.approx(14.0, abs=0.5)


def leg_raise_pose(side: str, level: np.ndarray) -> dict[str, np.ndarray]:
    s = "r" if side == "right" else "l"
    return {f"hip_flexion_{s}": 0.8 * level, "pelvis_tilt": 0.2 * level}


def test_rom_against_the_persons_own_first_raises():
    """rom_own_reps = 3 (straight_leg_raise): three right raises of 120 deg, all over the 70 deg target, score
    100 on ROM; then a right raise of 90 deg scores 90/120 of the person's own reach, one of 120 again 100,
    and a left raise of 60 deg (hip flexion 48), a side without its own three yet, is judged on the target ROM:
    48/70."""
    plan = [("rest", 1.5)]
    for side, peak in [("right", 120.0)] * 3 + [("right", 90.0), ("right", 120.0), ("left", 60.0)]:
        plan += [("rep", 2.5, side, peak), ("rest", 1.5)]
    result = run("straight_leg_raise", plan, leg_raise_pose)
    assert [r.side for r in result.reps] == ["right"] * 5 + ["left"] and not any(r.partial for r in result.reps)
    roms = [r.score.rom for r in result.reps]
    assert roms[:3] == [100.0] * 3 and roms[4] == 100.0
    assert roms[3] == pytest.approx(100.0 * 90.0 / 120.0, abs=3.0)
    assert roms[5] == pytest.approx(100.0 * 48.0 / 70.0, abs=3.0)
    assert result.detector.history.amplitudes["right"][3] == pytest.approx(90.0, abs=3.0)


def test_tracking_gap_drops_the_repetition_and_waits_for_rest():
    plan = [("rest", 1.5), ("rep", 3.0, "both", 100.0), ("rest", 1.5), ("rep", 3.0, "both", 100.0), ("rest", 1.0)]
    t, samples, truth = script(plan, squat_pose)
    detector = RepetitionDetector(load_profile("deep_squat"))
    events = []
    for ti, sample in zip(t, samples, strict=True):
        lost = truth[0].t_start + 1.0 < ti < truth[0].t_start + 2.5
        events += detector.update(float(ti), sample, valid=not lost)
    events += detector.finish(float(t[-1]))
    reps = [e for e in events if isinstance(e, RepCompleted)]
    assert [(r.partial, r.interrupted) for r in reps] == [(True, True), (False, False)]


def test_bad_samples_are_named():
    detector = RepetitionDetector(load_profile("deep_squat"))
    angles = {c: 0.0 for c in COORDINATE_NAMES}
    detector.update(0.0, angles)
    with pytest.raises(ValueError, match="not after the previous sample"):
        detector.update(0.0, angles)
    with pytest.raises(ValueError, match="knee_angle_r"):
        detector.update(0.1, {c: v for c, v in angles.items() if c != "knee_angle_r"})
    # A NaN angle is a gap, not an error.
    assert detector.update(0.2, {**angles, "knee_angle_l": math.nan}) == []


def test_one_arm_raises_without_rest_and_a_stream_opening_on_the_way_up():
    """shoulder_abduction (both arms) done with the right arm alone, never still between raises (UI-PRMD m07
    played back to back), the stream opening with the arm already half up (UI-PRMD's Vicon m07 s01 files):
    each raise is judged on the arm that moved, also the first ones begun without rest, and once the arm has
    come down the rest is where it came down to, not the half-raised opening."""

    def right_arm(side, level):
        return {"arm_add_r": -level}

    plan = [("rest", 0.5)] + [("rep", 2.0, "both", 90.0)] * 4 + [("rest", 1.0)]
    t, samples, _ = script(plan, right_arm, rest={"arm_add_r": -25, "arm_add_l": -25}, noise=0.5)
    opening = int(round(1.1 * RATE))  # the arm at ~45° of its 90° raise, rising
    detector = RepetitionDetector(load_profile("shoulder_abduction"))
    events = []
    for ti, sample in zip(t[opening:], samples[opening:], strict=True):
        events += detector.update(float(ti), sample)
    events += detector.finish(float(t[-1]))
    reps = [e for e in events if isinstance(e, RepCompleted)]
    whole = [r for r in reps if r.t_start > 2.0]  # the three raises after the one the stream opened in
    assert [r.partial for r in whole] == [False, False, False]
    assert [r.amplitude for r in whole] == pytest.approx([90.0] * 3, abs=6.0)  # from the arm's rest, 25°
    seen = {e.index: e.seen for e in events if isinstance(e, SidesMismatch)}
    assert all(seen.get(r.index) == "right" for r in whole)


def test_sit_to_stand_opening_on_the_way_down_rests_standing_though_seated_still_first():
    """A recording that opens as the person sits down (UI-PRMD's Vicon m05 files) and sits still for over a
    second before standing up: that seated stretch is the far end of the repetition under way, not the rest;
    the person rests standing and each stand-sit-stand is one repetition."""
    plan = [("rep", 3.5, "both", 90.0, 0.4), ("rest", 1.5), ("rep", 3.0, "both", 90.0, 0.3), ("rest", 1.5)]
    plan += [("rep", 3.0, "both", 90.0, 0.3), ("rest", 1.0)]
    t, samples, truth = script(plan, squat_pose, rest={"knee_angle_r": 4, "knee_angle_l": 2}, noise=1.0)
    opening = int(round(0.4 * RATE))  # already on the way down (knees at 20°, falling fast): not a rest
    detector = RepetitionDetector(load_profile("sit_to_stand"))
    events = []
    for ti, sample in zip(t[opening:], samples[opening:], strict=True):
        events += detector.update(float(ti), sample)
    events += detector.finish(float(t[-1]))
    reps = [e for e in events if isinstance(e, RepCompleted)]
    assert [r.partial for r in reps] == [False, False, False]
    for rep, scripted in zip(reps, truth, strict=True):
        assert abs(rep.t_end - scripted.t_end) < 0.5
        assert abs(rep.t_start - max(scripted.t_start, t[opening])) < 0.5
    started = [e.index for e in events if isinstance(e, RepStarted)]
    assert started == [r.index for r in reps]  # every rep_started has its rep_completed


@pytest.mark.parametrize("length", [5, 9, 31, 61])
def test_the_rom_smoothing_is_scipys_savitzky_golay(length):
    from scipy.signal import savgol_filter

    from kinescore.exercise.smoothing import savgol_smooth

    rng = np.random.default_rng(length)
    for n in (length, length + 1, 4 * length + 3):
        angles = 40.0 + 60.0 * rng.standard_normal((n, 7))
        expected = savgol_filter(angles, length, 2, axis=0, mode="interp")
        np.testing.assert_allclose(savgol_smooth(angles, length), expected, rtol=0, atol=1e-10)
    with pytest.raises(ValueError, match="must be odd"):
        savgol_smooth(angles, length + 1)


@pytest.mark.parametrize("amplitude", [100.0, 115.0])
def test_sit_to_stand_back_to_back_from_standing_counts_each_movement_once(amplitude):
    """Back-to-back sit-to-stands from standing, never still (UI-PRMD m05 s02 back to back, its first sit read
    at 120-130 deg of knee): the seated state machine takes the first sit's bottom for a floor and rises from it
    while the standing one counts the first repetition. Its repetition, from that bottom to the next sit, is the
    same movement half a repetition later, not another one: each movement is counted once, in step with it."""
    plan = [("rest", 0.1)] + [("rep", 1.8, "both", amplitude, 0.2)] * 6 + [("rest", 1.0)]
    result = run("sit_to_stand", plan, squat_pose, rest={"knee_angle_r": 20, "knee_angle_l": 20}, noise=1.0, seed=3)
    assert [r.partial for r in result.reps] == [False] * 6, [(r.t_start, r.t_end) for r in result.reps]
    for rep, scripted in zip(result.reps, result.truth, strict=True):
        assert abs(rep.t_start - scripted.t_start) < 0.3 and abs(rep.t_end - scripted.t_end) < 0.3
    started = [e.index for e in result.events if isinstance(e, RepStarted)]
    assert started == [r.index for r in result.reps]  # every rep_started has its rep_completed


def test_a_stream_ending_on_the_way_back_closes_the_other_ends_repetition_too():
    """UI-PRMD m05 s02 e07 through the CEKF (tests/data/uiprmd_m05_s02_e07_cekf.json): the person stands, sits
    and is back up 0.2 s before the file ends, the standing end's repetition still settling, while the seated
    state machine is in a first repetition begun at the sit (the knee dips on the way down). The stream's end
    closes both; the whole stand-sit-stand is the one repetition."""
    import json
    from pathlib import Path

    data = json.loads((Path(__file__).parent / "data" / "uiprmd_m05_s02_e07_cekf.json").read_text())
    detector = RepetitionDetector(load_profile("sit_to_stand"))
    events = []
    for k, t in enumerate(data["times"]):
        events += detector.update(t, {c: values[k] for c, values in data["angles"].items()})
    events += detector.finish(data["times"][-1])
    reps = [e for e in events if isinstance(e, RepCompleted)]
    assert [(r.partial, round(r.t_start, 1)) for r in reps] == [(False, 0.0)]
    assert reps[0].t_end == pytest.approx(1.8, abs=0.1)


def test_a_tracking_gap_on_the_way_back_closes_the_other_ends_repetition_too():
    """The same recording as above, but tracking is lost (1.5 s without a sample) where the file ends, then
    the person stands still: the gap cuts off every state machine still in play, as the stream's end does,
    not only the first (the seated one, in a first repetition begun at the sit, which is dropped): the
    standing end's repetition on its way back is whole and counted."""
    import json
    from pathlib import Path

    data = json.loads((Path(__file__).parent / "data" / "uiprmd_m05_s02_e07_cekf.json").read_text())
    detector = RepetitionDetector(load_profile("sit_to_stand"))
    times = data["times"]
    events = []
    for k, t in enumerate(times):
        events += detector.update(t, {c: values[k] for c, values in data["angles"].items()})
    standing = {c: values[-1] for c, values in data["angles"].items()}
    for j in range(30):
        events += detector.update(times[-1] + 1.5 + j / RATE, standing)
    events += detector.finish()
    reps = [e for e in events if isinstance(e, RepCompleted)]
    assert [(r.partial, round(r.t_start, 1)) for r in reps] == [(False, 0.0)]
    assert reps[0].t_end == pytest.approx(1.8, abs=0.1)


def scaption_pose(side: str, level: np.ndarray) -> dict[str, np.ndarray]:
    """One arm raised (abduction), its elbow read bending 20 deg at the top as the Kinect reads a raised
    elbow (UI-PRMD m10: CEKF 12-38 deg where the Vicon says 2-9)."""
    s = "r" if side == "right" else "l"
    return {f"arm_add_{s}": -level, f"elbow_flex_{s}": 20.0 * level / 90.0}


def test_alternating_compensations_judged_on_the_limb_of_the_repetition():
    """shoulder_scaption, arms in turn: the raised arm's elbow (limb: still, not judged) bends 20 deg in every
    raise and is never flagged; each arm's height (limb: moving, measure: level) is judged against that arm's
    own first 3 raises, not against a median of both arms' (the other arm's height stays down); the hanging
    arm's elbow bending 12 deg in a right raise is flagged as the left elbow's."""
    plan: list = [("rest", 1.5)]
    heights = [90.0] * 8 + [110.0, 90.0]  # right, left, right, ...: the 9th (right) 20 deg over its own
    for i, height in enumerate(heights):
        plan += [("rep", 3.0, "right" if i % 2 == 0 else "left", height), ("rest", 1.2)]
    hanging_bend_at = 1.5 + 6 * 4.2  # the 7th raise (right)

    def pose(side: str, level: np.ndarray) -> dict[str, np.ndarray]:
        out = scaption_pose(side, level)
        if side == "right":
            t = np.arange(level.size) / RATE
            window = (t > hanging_bend_at) & (t < hanging_bend_at + 3.0)
            out["elbow_flex_l"] = np.where(window, 12.0 * level / 90.0, 0.0)
        return out

    result = run("shoulder_scaption", plan, pose, rest={"arm_add_r": -10.0, "arm_add_l": -10.0})
    reps = result.reps
    assert [r.side for r in reps] == ["right", "left"] * 5 and not any(r.partial for r in reps)
    flags = [sorted(p.name for p in r.score.penalties) for r in reps]
    assert flags[:6] == [[]] * 6  # the first 3 of each arm set its own (nothing judged before)
    assert flags[6] == ["elbow_bend_left"]
    assert flags[7] == [] and flags[9] == []
    assert flags[8] == ["arm_high_right"]
    high = next(p for p in reps[8].score.penalties if p.name == "arm_high_right")
    assert high.excursion == pytest.approx(20.0, abs=2.0) and high.threshold == pytest.approx(6.8)
    history = result.detector.history.excursions
    assert "elbow_bend_right" not in history[0] and "arm_high_left" not in history[0]  # a right raise


def rotation_pose(side: str, level: np.ndarray) -> dict[str, np.ndarray]:
    """The right forearm turned forward and down from upright, the upper arm out at shoulder height."""
    return {"arm_rot_r": level}


def test_upper_arm_drop_is_judged_by_its_level_against_the_persons_own():
    """shoulder_rotation's upper_arm_drop (measure: level): a rotation started with the upper arm 8 deg higher
    than usual that comes back down to the usual height is not a drop (UI-PRMD m09 s02 e08: its Vicon falls
    8.1 deg from a high start to the person's usual level, and the fall from the start was flagged); one that
    goes 8 deg below the usual height is."""
    n_reps, high_start, low = 6, 4, 5
    plan: list = [("rest", 1.5)]
    for _ in range(n_reps):
        plan += [("rep", 2.5, "right", 70.0), ("rest", 1.5)]
    starts = [1.5 + i * 4.0 for i in range(n_reps)]

    def pose(side: str, level: np.ndarray) -> dict[str, np.ndarray]:
        t = np.arange(level.size) / RATE
        out = rotation_pose(side, level)
        lift = np.zeros(level.size)
        up = (t > starts[high_start] - 1.0) & (t < starts[high_start] + 2.5)
        lift[up] = 8.0 * np.clip((starts[high_start] + 1.25 - t[up]) / 1.25, 0.0, 1.0)  # high at the start only
        drop = (t > starts[low]) & (t < starts[low] + 2.5)
        lift[drop] = -8.0 * level[drop] / 70.0
        out["arm_add_r"] = -lift
        return out

    t, samples, _ = script(plan, pose, rest={"arm_add_r": -90.0, "arm_rot_r": -75.0, "elbow_flex_r": 90.0})
    detector = RepetitionDetector(load_profile("shoulder_rotation"))
    feedback = Feedback(detector)
    events, cued = [], []
    for ti, sample in zip(t, samples, strict=True):
        events += detector.update(float(ti), sample)
        cued += [float(ti) for c in feedback.cues(float(ti)) if c.code == "compensation.upper_arm_drop_right"]
    reps = [e for e in events + detector.finish(float(t[-1])) if isinstance(e, RepCompleted)]
    assert len(reps) == n_reps and all(r.side == "right" for r in reps)
    flags = [[p.name for p in r.score.penalties] for r in reps]
    assert flags[high_start] == [] and flags[low] == ["upper_arm_drop_right"]
    drop = reps[low].score.penalties[0]
    assert drop.excursion == pytest.approx(8.0, abs=1.5) and drop.threshold == pytest.approx(4.0)
    # The live cue judges the same level: said once, during the low rotation, not in the one begun high.
    assert len(cued) == 1 and reps[low].t_start <= cued[0] <= reps[low].t_end


@pytest.mark.parametrize(
    ("overrides", "reason"),
    [
        ({"compensations.trunk_side_lean.limb": "moving"}, "needs a one-side coordinate"),
        ({"compensations.trunk_side_lean.measure": "level"}, "needs a direction"),
        ({"compensation_own_reps": 0}, "set compensation_own_reps"),
    ],
)
def test_a_limb_or_level_compensation_that_cannot_be_judged_is_refused(overrides, reason):
    with pytest.raises(ValueError, match=reason):
        load_profile("shoulder_rotation", overrides)
