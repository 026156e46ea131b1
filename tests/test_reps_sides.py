"""Which side a repetition belongs to in alternating exercises, on scripted joint-angle traces shaped after
UI-PRMD sessions that the detector got wrong (kinescore bench real, s02 mixed sessions of m04 and m06)."""

from __future__ import annotations

import math

import numpy as np

from kinescore.exercise import RepCompleted, RepetitionDetector, load_profile
from kinescore.model import COORDINATE_NAMES

RATE = 30.0


def _samples(duration: float, keys: dict[str, list[tuple[float, float]]], noise: float, seed: int):
    """Times and angle dicts (rad): each named coordinate piecewise linear through its (t, deg) key points,
    the others 0, plus seeded noise (deg)."""
    t = np.arange(int(round(duration * RATE))) / RATE
    rng = np.random.default_rng(seed)
    degrees = {c: np.zeros(t.size) for c in COORDINATE_NAMES}
    for name, points in keys.items():
        times, values = zip(*points, strict=True)
        degrees[name] = np.interp(t, times, values)
    radians = {c: np.radians(v + noise * rng.standard_normal(t.size)) for c, v in degrees.items()}
    return t, [{c: float(radians[c][i]) for c in COORDINATE_NAMES} for i in range(t.size)]


def _reps(profile_id: str, t: np.ndarray, samples: list[dict[str, float]]) -> list[RepCompleted]:
    detector = RepetitionDetector(load_profile(profile_id))
    events = [e for ti, sample in zip(t, samples, strict=True) for e in detector.update(float(ti), sample)]
    events += detector.finish(float(t[-1]))
    return [e for e in events if isinstance(e, RepCompleted)]


def test_a_side_must_come_back_to_rest_after_the_other_sides_lunge():
    """A person standing with the right knee 15 deg more bent than the left lunges right; on the way back
    the left knee stays bent (the knee difference swings toward the left's side), comes back part of the way
    (within the end level of the left's rest, not to rest: 9 deg of difference against 15) and then the left
    knee reads 6 deg more bent than the right for a second (UI-PRMD m04 s02: the Kinect's folded left leg
    between two right lunges). Not a left lunge: the left side has not been back at rest since the right's
    return. A real left lunge after a rest is counted."""
    knee_r = [(0, 15), (1.5, 15), (2.75, 100), (4.0, 15), (8.0, 15), (9.25, 40), (10.5, 15), (12.0, 15)]
    knee_l = [(0, 0), (1.5, 0), (2.75, 30), (4.0, 20), (4.3, 6), (4.6, 6), (5.2, 21), (5.8, 21), (6.3, 0)]
    knee_l += [(8.0, 0), (9.25, 100), (10.5, 0), (12.0, 0)]
    t, samples = _samples(12.0, {"knee_angle_r": knee_r, "knee_angle_l": knee_l}, noise=0.5, seed=1)
    reps = _reps("side_lunge", t, samples)
    assert [(r.side, r.partial) for r in reps] == [("right", False), ("left", False)]


def test_a_raise_is_counted_on_the_leg_that_moved():
    """A straight leg raise where the right leg's angles lag (UI-PRMD m06 s02: the Kinect's raised thigh lost
    and held by the filter for half a second, then restarted): the pelvis tilts back and the left hip reads
    a little flexion first, so the left leg's signal (hip flexion + pelvis tilt) starts the repetition, but
    the right leg's rose more than twice as far over it. It is the right leg's raise; then a left raise."""
    hip_r = [(0, 0), (1.5, 0), (2.2, 0), (2.9, 100), (3.6, 0), (8.0, 0)]
    hip_l = [(0, 0), (1.5, 0), (2.2, 30), (2.9, 30), (3.6, 0), (5.0, 0), (6.25, 80), (7.5, 0), (8.0, 0)]
    tilt = [(0, 0), (1.5, 0), (2.2, 20), (3.6, 0), (8.0, 0)]
    keys = {"hip_flexion_r": hip_r, "hip_flexion_l": hip_l, "pelvis_tilt": tilt}
    t, samples = _samples(8.0, keys, noise=0.5, seed=2)
    reps = _reps("straight_leg_raise", t, samples)
    assert [(r.side, r.partial) for r in reps] == [("right", False), ("left", False)]
    assert [r.count for r in reps] == [1, 1]  # one raise of each leg counted
    # Judged on the right leg's rise (hip 100 + tilt 10 at its peak, a little less once smoothed), not the
    # left's 50.
    assert math.isclose(reps[0].amplitude, 105.0, abs_tol=8.0)


def test_a_rest_guessed_from_a_rising_opening_follows_the_arm_down():
    """A stream opening as the right arm starts back (elevation 14 -> 24 deg in its first 0.2 s: a short opening
    taken for rest, but rising), then extensions back to back, never still between them, the arm back at 5 deg
    each time (UI-PRMD m08 s01 on the Vicon marker geometry: rest 15.8 deg from an opening 13 -> 25, the arm
    back at 5-7). Once the arm has come clearly lower, that is the rest: the small extensions (to 25 deg, 20
    above it, over the 13.5 deg start level, under the 22.5 deg partial level) are found, as partials, and the
    whole ones measure from below the opening. From the opening's 17.7 deg the small ones rose 8 deg only and
    were not seen."""
    flex_r = [(0, -14), (0.2, -24), (0.9, -50), (1.8, -5), (2.0, -5), (2.8, -25), (3.6, -5), (3.8, -5), (4.8, -50)]
    flex_r += [(5.8, -5), (6.0, -5), (6.8, -26), (7.6, -5), (7.8, -5), (8.8, -48), (9.8, -5), (11.0, -5)]
    keys = {"arm_flex_r": flex_r, "arm_flex_l": [(0, -5), (11.0, -5)]}
    t, samples = _samples(11.0, keys, noise=0.5, seed=3)
    reps = _reps("shoulder_extension", t, samples)
    assert [(r.side, r.partial) for r in reps] == [("right", p) for p in (False, True, False, True, False)]
    # From at least the end level (6.75 deg) under the opening's 17.7: the floor as the arm came down.
    assert [r.amplitude > peak - 17.7 + 6.75 for r, peak in zip(reps[2::2], (50, 48), strict=True)] == [True, True]
