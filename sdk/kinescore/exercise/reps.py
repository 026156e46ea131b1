"""Streaming repetition detection: joint angles in, one sample at a time; repetition events out.

How a repetition is found, per side (see docs/exercises.md for the therapist's version):

- The profile's signal is lightly smoothed (centred moving average over `DETECTION_WINDOW`, so the detector
  runs half that window behind its input) to keep filter noise from crossing thresholds.
- Nothing is counted until the signal has been still (within a band) near the profile's usual resting level
  for `rest_time` seconds: this ignores a person walking into view and a recording that starts mid-movement.
  The median of that still stretch is this person's resting level (baseline); it is re-estimated at each
  later rest below the end level, so it follows a person whose rest differs from the profile's.
- Opening rest: a stream (or a stream resumed after a tracking gap) that *begins* at rest may show it for
  less than rest_time (segmented recordings such as UI-PRMD open 0.1–0.5 s before the movement). Its
  first `OPENING_REST_TIME` seconds count as rest when their first half stays within the rest band,
  nothing falls below it (a rise is allowed: the movement may begin at once), it lies within the
  profile's rest tolerance, and the pelvis does not travel more than `OPENING_MAX_TRAVEL` horizontally;
  the baseline is then the median of that first half (where the movement started from). The protections hold: a
  stream opening mid-movement starts far from the rest level (at or near a peak) or falls (on the way
  back); a person walking in travels (and swings the legs); the opening is judged once, so after a
  failed one only the long rest can start counting.
- A repetition starts when the signal rises above baseline + start level (after the refractory time) and
  ends when it falls back below baseline + end level (hysteresis). Its true start is found by walking back
  to where the signal left rest; its end is the lowest point within `SETTLE_TIME` after the end crossing,
  so the event comes at most DETECTION_WINDOW / 2 + SETTLE_TIME (< 0.5 s) after the repetition ends.
- Movements shorter than `min_duration` are ignored; `rep_started` is only sent once a movement has lasted
  that long, so every `rep_started` is followed by exactly one `rep_completed` for the same index.
- A repetition whose signal peak stays below `partial_fraction` of the target is reported as partial and
  not counted; so is one cut off by the end of the recording or a tracking gap longer than `MAX_GAP`.
- With alternating sides each side has its own detector; a side cannot start, nor learn its rest, while
  the other side is mid-repetition (trunk tilts use one signal and its mirror image).

ROM is max − min of each joint of interest over [t_start, t_end], on angles smoothed by a Savitzky–Golay
filter (peak-preserving) so that noise does not inflate it.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from statistics import median

import numpy as np
from scipy.signal import savgol_filter

from kinescore.exercise.derived import ALL_DERIVED, all_derived_angles
from kinescore.exercise.events import Event, HoldAchieved, RepCompleted, RepStarted, SetCompleted, Side
from kinescore.exercise.profile import SIDES_OF_MODE, Exercise, Profile
from kinescore.exercise.scoring import (
    bilateral_symmetry,
    compensation_penalties,
    ratio_symmetry,
    score_repetition,
)
from kinescore.exercise.signal import Signal

DETECTION_WINDOW = 0.2  # s, centred moving average of the signal before thresholds
SETTLE_TIME = 0.28  # s after the end crossing to find the lowest point
MAX_GAP = 1.0  # s without a valid sample: the repetition in progress is dropped and rest must be seen again
MAX_WALKBACK = 4.0  # s, how far back a repetition's start may be looked for
ROM_SMOOTH_WINDOW = 0.25  # s, shortest Savitzky–Golay window for ROM ...
ROM_SMOOTH_FRACTION = 0.12  # ... or this fraction of the repetition's duration (peaks stay within 1°)
PEAK_SMOOTH_FRACTION = 0.25  # the same for the signal's amplitude
KEEP_HISTORY = 6.0  # s of samples kept while no repetition is in progress
REST_BAND_FRACTION = 0.1  # the signal counts as still when it stays within this fraction of the target ...
REST_BAND_FLOOR_FACTOR = 2.5  # ... or within this many noise floors, whichever is larger
OPENING_REST_TIME = 0.2  # s of stillness at the very start of a stream that count as rest
OPENING_MAX_TRAVEL = 0.1  # m of horizontal pelvis travel allowed over that opening (walking covers more)
FIRST_MOVEMENT_TOLERANCE_FACTOR = 2.0  # a first movement's floor may be this many rest tolerances off rest
PELVIS_HORIZONTAL = ("pelvis_tx", "pelvis_tz")  # model frame: X forward, Y up, Z right


@dataclass
class _Rep:
    start: int  # absolute sample index
    t_start: float
    peak: float
    t_peak: float
    announced: bool = False
    index: int = 0
    hold_since: float | None = None
    held: float = 0.0
    hold_reported: bool = False
    trough: float = math.inf
    trough_at: int = -1
    settle_until: float = math.inf
    provisional: bool = False  # begun from a floor, no rest seen: a partial one is not believed


class _SideDetector:
    """The state machine of one side's signal."""

    def __init__(self, owner: RepetitionDetector, side: Side, exercise: Exercise):
        self.owner, self.side = owner, side
        self.signal = Signal(exercise.signal(side))
        spec = exercise.repetition
        target = exercise.signal_target_deg(side)
        self.target_deg = target
        floor = spec.noise_floor_deg
        start = max(spec.start.degrees(target), 2.0 * floor)
        end = min(max(spec.end.degrees(target), floor), 0.75 * start)
        self.start_level = math.radians(start)
        self.end_level = math.radians(end)
        self.rest_delta = self.end_level / 2.0
        self.trough_tolerance = max(math.radians(1.0), 0.2 * self.end_level)
        self.partial_level = math.radians(exercise.partial_fraction * target)
        self.rest_band = math.radians(max(REST_BAND_FRACTION * target, REST_BAND_FLOOR_FACTOR * floor))
        self.rest_level = math.radians(spec.rest_level_deg)
        self.rest_tolerance = math.radians(spec.rest_tolerance_deg)
        self.rest_time = spec.rest_time
        self.min_duration = spec.min_duration
        self.refractory = spec.refractory
        self.hold_time = exercise.hold_time
        self.peer: _SideDetector | None = None
        self.reset()
        self.count = 0
        self.last_amplitude: float | None = None

    def reset(self) -> None:
        self.baseline: float | None = None
        self.still: deque[tuple[float, float]] = deque()
        self.still_since: float | None = None
        self.last_value = math.inf
        self.rep: _Rep | None = None
        self.settling = False
        self.refractory_until = -math.inf
        self.last_end = -1
        self.opening = True  # the stream's first samples may still be taken for rest
        self.floor: deque[tuple[float, float]] = deque()  # (t, s), increasing s: the running minimum

    @property
    def active(self) -> bool:
        """Mid-repetition and not yet on the way back to rest."""
        return self.rep is not None and not self.settling

    def _peer_active(self) -> bool:
        return self.peer is not None and self.peer.active

    def _peer_at_rest(self) -> bool:
        """The other side is not moving: its signal is back near its rest (or its rest is not known yet).

        A side learns its rest only then: with mirrored signals (trunk tilts) a bend to the left holds the
        right signal still but below its rest, and that must not be taken for rest."""
        peer = self.peer
        if peer is None:
            return True
        if peer.rep is not None:
            return False
        if peer.baseline is None:
            return True
        recent = max((v for _, v in peer.still), default=peer.last_value)
        return recent < peer.baseline + peer.end_level

    def _still_level(self, t: float, s: float) -> float | None:
        """The median of the last rest_time seconds if the signal stayed still, else None.

        Still: within the rest band and without a trend (a slow movement through the band is not rest)."""
        self.still.append((t, s))
        while self.still and self.still[0][0] < t - self.rest_time:
            self.still.popleft()
        if t - self.still[0][0] < 0.9 * self.rest_time:
            self.still_since = None
            return self._opening_level(t)
        self.opening = False
        level = self._median_if_still()
        if level is None:
            self.still_since = None
        elif self.still_since is None:
            self.still_since = t
        return level

    def _median_if_still(self) -> float | None:
        # A few dozen floats every frame: plain Python (statistics.median) beats numpy's per-call overhead.
        values = [v for _, v in self.still]
        if max(values) - min(values) > self.rest_band:  # the cheap test first: it rules out every moving sample
            return None
        half = len(values) // 2
        if abs(median(values[half:]) - median(values[:half])) > self.rest_band / 3:
            return None
        return float(median(values))

    def _opening_level(self, t: float) -> float | None:
        """At the start of a stream: the median of its first samples if they are a (short) rest, else None.

        Judged once OPENING_REST_TIME has passed; an opening that is not rest is never judged again."""
        t_first = self.still[0][0]
        if not self.opening or self.baseline is not None or t - t_first < OPENING_REST_TIME:
            return None
        self.opening = False  # judged once
        values = np.fromiter((v for _, v in self.still), dtype=float, count=len(self.still))
        first_half = values[: len(values) // 2 + 1]
        level = float(np.median(first_half))
        if (
            float(np.ptp(first_half)) > self.rest_band
            or float(np.min(values)) < level - self.rest_band / 3  # on the way down: a movement's end, not rest
            or abs(level - self.rest_level) > self.rest_tolerance
            or self.owner.pelvis_travel(t_first, t) > OPENING_MAX_TRAVEL
        ):
            return None
        return level

    def step(self, k: int, t: float, s: float) -> None:
        self.last_value = s
        still = self._still_level(t, s)
        if self.rep is None:
            self._at_rest(k, t, s, still)
        elif not self.settling:
            self._rising_or_holding(k, t, s)
        else:
            self._settling(k, t, s)

    def _at_rest(self, k: int, t: float, s: float, still: float | None) -> None:
        if still is not None and self._peer_at_rest() and abs(still - self.rest_level) <= self.rest_tolerance:
            # Rest is the lowest still level: a little lower is believed at once; a higher one, or one much
            # lower (the first rest seen was not rest), only after a long quiet stretch.
            long_quiet = self.still_since is not None and t - self.still_since >= self.rest_time
            slightly_lower = self.baseline is not None and self.baseline - self.end_level <= still < self.baseline
            # ... and not while the signal is already leaving that level: a slow start from rest would
            # otherwise lift the baseline under the repetition it begins (a partial one then never starts).
            believable_after_quiet = (
                self.baseline is not None
                and long_quiet
                and still < self.baseline + self.end_level
                and s <= still + self.rest_band / 3
            )
            if self.baseline is None or slightly_lower or believable_after_quiet:
                self.baseline = still
        if self.baseline is None:
            self._first_movement(k, t, s)
            return
        if s > self.baseline + self.start_level and t >= self.refractory_until and not self._peer_active():
            self._begin(k, t, s)

    def _first_movement(self, k: int, t: float, s: float) -> None:
        """Not seen still at rest yet: a clear rise from the lowest level of the last seconds starts the first
        repetition, that level taken for rest (a person who starts moving at once, or never stands still
        between repetitions). A stream opening mid-movement falls first, and its floor follows it down, so
        the movement it opens on is not counted; a floor far from the usual rest is not believed."""
        floor = self.floor
        while floor and floor[0][0] < t - MAX_WALKBACK:
            floor.popleft()
        while floor and floor[-1][1] >= s:
            floor.pop()
        floor.append((t, s))
        lowest = floor[0][1]
        if (
            s > lowest + self.start_level
            and abs(lowest - self.rest_level) <= FIRST_MOVEMENT_TOLERANCE_FACTOR * self.rest_tolerance
            and t >= self.refractory_until
            and not self._peer_active()
            and self._peer_at_rest()
            and self.owner.pelvis_travel(floor[0][0], t) <= OPENING_MAX_TRAVEL  # not walking in
        ):
            self.baseline = lowest
            self._begin(k, t, s)
            assert self.rep is not None
            self.rep.provisional = True

    def _begin(self, k: int, t: float, s: float) -> None:
        assert self.baseline is not None
        owner = self.owner
        smooth = owner.smoothed[self.side]
        # Not before this side's or (mirrored signals) the other side's last repetition ended.
        peer_end = self.peer.last_end if self.peer is not None else -1
        earliest = max(self.last_end, peer_end, owner.first, owner.index_at(t - MAX_WALKBACK))
        i = k
        while i > earliest and (
            smooth[i - owner.first] > self.baseline + self.rest_delta
            or smooth[i - 1 - owner.first] < smooth[i - owner.first]
        ):
            i -= 1
        self.rep = _Rep(start=i, t_start=owner.time(i), peak=s, t_peak=t)
        self._announce_if_due(t)

    def _announce_if_due(self, t: float, rep: _Rep | None = None) -> None:
        rep = rep or self.rep
        assert rep is not None
        provisional = rep.provisional and self.baseline is not None and rep.peak < self.baseline + self.partial_level
        if not rep.announced and not provisional and t - rep.t_start >= self.min_duration:
            rep.announced = True
            rep.index = self.owner.next_index()
            self.owner.emit(RepStarted(t=self.owner.now, index=rep.index, side=self.side, t_start=rep.t_start))

    def _rising_or_holding(self, k: int, t: float, s: float) -> None:
        rep = self.rep
        assert rep is not None and self.baseline is not None
        if s > rep.peak:
            rep.peak, rep.t_peak = s, t
        self._announce_if_due(t)
        if s >= self.baseline + self.partial_level:
            rep.hold_since = t if rep.hold_since is None else rep.hold_since
            rep.held = max(rep.held, t - rep.hold_since)
            if self.hold_time > 0 and not rep.hold_reported and rep.held >= self.hold_time and rep.announced:
                rep.hold_reported = True
                self.owner.emit(
                    HoldAchieved(t=self.owner.now, index=rep.index, side=self.side, hold_time=round(rep.held, 3))
                )
        else:
            rep.hold_since = None
        if s < self.baseline + self.end_level:
            self.settling = True
            rep.trough, rep.trough_at, rep.settle_until = s, k, t + SETTLE_TIME

    def _settling(self, k: int, t: float, s: float) -> None:
        rep = self.rep
        assert rep is not None and self.baseline is not None
        if s < rep.trough:
            rep.trough, rep.trough_at = s, k
        near_rest = rep.trough <= self.baseline + self.rest_delta
        if s > self.baseline + self.start_level:
            self.close(rep.trough_at)
            self._at_rest(k, t, s, None)
        elif s > self.baseline + self.end_level and not near_rest:
            self.settling = False  # noise dipped below the end level: the repetition goes on
        elif (near_rest and s > rep.trough + self.trough_tolerance) or t >= rep.settle_until:
            self.close(rep.trough_at)

    def close(self, end: int, interrupted: bool = False) -> None:
        """End the repetition in progress at sample `end` and report it (if it lasted long enough)."""
        rep = self.rep
        assert rep is not None and self.baseline is not None
        self.rep, self.settling = None, False
        owner = self.owner
        t_end = owner.time(end)
        self.last_end = end
        self.refractory_until = t_end + self.refractory
        if rep.provisional and (interrupted or rep.peak < self.baseline + self.partial_level):
            # No rest was seen and the movement did not reach the target: a drift or a fidget, not a
            # repetition; its floor was not rest either.
            self.baseline = None
            self.floor.clear()
            return
        if t_end - rep.t_start < self.min_duration:
            return  # a twitch, not a repetition
        self._announce_if_due(t_end, rep)
        columns = owner.window(rep.start, end, ROM_SMOOTH_FRACTION)
        times = columns.pop("__t__")
        # The peak of a whole movement is broad: a wider window keeps noise from inflating the amplitude
        # that decides "partial".
        signal = np.atleast_1d(self.signal(owner.window(rep.start, end, PEAK_SMOOTH_FRACTION)))
        at_peak = int(np.argmax(signal))
        amplitude = math.degrees(float(signal[at_peak]) - self.baseline)
        degrees = {name: np.degrees(values) for name, values in columns.items()}
        exercise = owner.exercise
        rom = {c: round(float(np.ptp(degrees[c])), 2) for c in exercise.joints_of_interest}
        partial = interrupted or amplitude < math.degrees(self.partial_level)
        if exercise.sides == "both":
            symmetry = bilateral_symmetry(rom, exercise)
        elif self.peer is not None and self.peer.last_amplitude is not None:
            symmetry = ratio_symmetry(amplitude, self.peer.last_amplitude)
        else:
            symmetry = None
        penalties = compensation_penalties(exercise, degrees, {c: float(v[0]) for c, v in degrees.items()})
        duration = t_end - rep.t_start
        score = score_repetition(exercise, self.side, rom, duration, rep.held, symmetry, penalties, amplitude)
        if not partial:
            self.count += 1
            self.last_amplitude = amplitude
        owner.emit(
            RepCompleted(
                t=owner.now,
                index=rep.index,
                side=self.side,
                count=self.count,
                t_start=rep.t_start,
                t_end=t_end,
                t_peak=float(times[at_peak]),
                duration=round(duration, 4),
                rom=rom,
                amplitude=round(amplitude, 2),
                held=round(rep.held, 3),
                partial=partial,
                interrupted=interrupted,
                score=score,
            )
        )
        if not partial:
            owner.counted(self)

    def finish(self, last: int) -> None:
        """Close the repetition in progress at the end of the stream."""
        rep = self.rep
        if rep is None or self.baseline is None:
            return
        if self.settling:
            self.close(rep.trough_at)
            return
        # Back below the start level: the return was nearly complete, so the repetition is whole.
        s_last = self.owner.smoothed[self.side][last - self.owner.first]
        self.close(last, interrupted=s_last > self.baseline + self.start_level)


class RepetitionDetector:
    """Finds repetitions of one exercise in a stream of joint angles and scores them.

    Feed it `update(t, angles, valid)` once per sample (angles in radians by coordinate name) and
    `finish(t)` at the end of the recording; both return the events that became known at time t.
    """

    def __init__(self, profile: Profile | Exercise):
        self.exercise: Exercise = profile.exercise if isinstance(profile, Profile) else profile
        self.coordinates: tuple[str, ...] = tuple(sorted(self.exercise.coordinates_used()))
        self._derived_needed = tuple(c for c in self.coordinates if c in ALL_DERIVED)
        self.sides = [_SideDetector(self, side, self.exercise) for side in SIDES_OF_MODE[self.exercise.sides]]
        if self.exercise.sides == "alternating":
            self.sides[0].peer, self.sides[1].peer = self.sides[1], self.sides[0]
        self.reps: list[RepCompleted] = []
        self.now = -math.inf
        self._events: list[Event] = []
        self._last_index = 0
        self._sets_done = 0
        self._clear_history()

    # --- history -------------------------------------------------------------------------------------

    def _clear_history(self) -> None:
        self.first = 0  # absolute index of the oldest sample kept
        self._times: list[float] = []
        self._values: list[np.ndarray] = []
        self._raw: dict[Side, list[float]] = {d.side: [] for d in self.sides}
        self.smoothed: dict[Side, list[float]] = {d.side: [] for d in self.sides}
        self._last_valid: float | None = None
        self._opening_pelvis: list[tuple[float, float, float]] = []  # (t, x, z) over the stream's first seconds

    @property
    def _end(self) -> int:
        return self.first + len(self._times)

    def time(self, index: int) -> float:
        return self._times[index - self.first]

    def index_at(self, t: float) -> int:
        """The absolute index of the first sample at or after time t."""
        return self.first + bisect_left(self._times, t)

    def pelvis_travel(self, t_from: float, t_to: float) -> float:
        """Largest horizontal pelvis distance (m) from its position at t_from, over samples up to t_to
        (plus the half smoothing window those samples were smoothed over). 0 when no pelvis position is fed."""
        points = [(x, z) for t, x, z in self._opening_pelvis if t_from <= t <= t_to + DETECTION_WINDOW / 2]
        if len(points) < 2:
            return 0.0
        xz = np.asarray(points)
        return float(np.max(np.hypot(*(xz - xz[0]).T)))

    def window(self, start: int, end: int, fraction: float) -> dict[str, np.ndarray]:
        """Smoothed coordinate series (rad) over samples start..end inclusive, plus their times as '__t__'.

        The smoothing runs over a slice widened by half its window on each side (where samples exist) so
        that the window's edges, at rest, are not polynomial extrapolations of noise."""
        lo, hi = start - self.first, end - self.first + 1
        times = np.asarray(self._times[lo:hi])
        values = np.asarray(self._values[lo:hi])
        if len(times) < 3:
            return self._series(times, values)
        step = float(np.median(np.diff(times)))
        span = max(ROM_SMOOTH_WINDOW, fraction * float(times[-1] - times[0]))
        length = max(5, int(round(span / step)) | 1) if step > 0 else 5
        lo_wide, hi_wide = max(0, lo - length // 2), min(len(self._times), hi + length // 2)
        wide = np.asarray(self._values[lo_wide:hi_wide])
        if len(wide) > length:
            values = savgol_filter(wide, length, 2, axis=0, mode="interp")[lo - lo_wide : hi - lo_wide]
        return self._series(times, values)

    def _series(self, times: np.ndarray, values: np.ndarray) -> dict[str, np.ndarray]:
        series = {name: values[:, j] for j, name in enumerate(self.coordinates)}
        series["__t__"] = times
        return series

    def _prune(self) -> None:
        if len(self._times) < 600:
            return
        keep_from = self.index_at(self.now - KEEP_HISTORY)
        for detector in self.sides:
            if detector.rep is not None:
                keep_from = min(keep_from, detector.rep.start)
        cut = keep_from - self.first
        if cut <= 0:
            return
        del self._times[:cut], self._values[:cut]
        for side in self._raw:
            del self._raw[side][:cut]
            del self.smoothed[side][: max(0, min(cut, len(self.smoothed[side])))]
        self.first += cut

    # --- events ----------------------------------------------------------------------------------------

    def emit(self, event: Event) -> None:
        self._events.append(event)
        if isinstance(event, RepCompleted):
            self.reps.append(event)

    def next_index(self) -> int:
        self._last_index += 1
        return self._last_index

    def counted(self, detector: _SideDetector) -> None:
        reps = self.exercise.reps
        sets = min(d.count for d in self.sides) // reps
        if sets > self._sets_done:
            self._sets_done = sets
            self.emit(SetCompleted(t=self.now, set_index=sets, reps=reps))

    @property
    def counts(self) -> dict[Side, int]:
        """Repetitions counted so far, per side."""
        return {d.side: d.count for d in self.sides}

    def baseline_deg(self, side: Side) -> float | None:
        """The resting level of a side's signal (deg), None until the person has been seen at rest."""
        detector = next(d for d in self.sides if d.side == side)
        return None if detector.baseline is None else math.degrees(detector.baseline)

    # --- streaming ---------------------------------------------------------------------------------------

    def update(self, t: float, angles: Mapping[str, float], valid: bool = True) -> list[Event]:
        """Take one sample (time in s, angles in rad by coordinate name); the events known at time t."""
        if not math.isfinite(t):
            raise ValueError(f"sample time must be finite, got {t}")
        if t <= self.now:
            raise ValueError(f"sample time {t:.6g} s is not after the previous sample ({self.now:.6g} s)")
        self.now = t
        values = None
        if valid:
            if self._derived_needed and not all(name in angles for name in self._derived_needed):
                # e.g. shoulder elevation from the arm's angles
                missing_derived = tuple(n for n in self._derived_needed if n not in angles)
                angles = {**angles, **all_derived_angles(angles, missing_derived)}
            missing = [c for c in self.coordinates if c not in angles]
            if missing:
                raise ValueError(f"angles at t={t:.6g} s lack {missing}, needed by exercise '{self.exercise.id}'")
            values = np.array([angles[c] for c in self.coordinates], dtype=float)
            if not np.isfinite(values).all():
                values = None  # a sample the filter could not estimate: treated as a gap
        if self._last_valid is not None and t - self._last_valid > MAX_GAP:
            self._interrupt()
        if values is not None:
            self._append(t, values)
            self._record_opening_pelvis(t, angles)
            self._process(lambda k: t >= self.time(k) + DETECTION_WINDOW / 2)
            self._last_valid = t
            self._prune()
        return self._take_events()

    def finish(self, t: float | None = None) -> list[Event]:
        """End of the stream: close any repetition in progress. The detector then waits for rest again."""
        if t is not None and t > self.now:
            self.now = t
        if self._times:
            self._process(lambda k: True)
            for detector in self.sides:
                detector.finish(self._end - 1)
        for detector in self.sides:
            detector.reset()
        self._clear_history()
        return self._take_events()

    def _take_events(self) -> list[Event]:
        events, self._events = self._events, []
        return events

    def _interrupt(self) -> None:
        """A gap in tracking: drop into 'not seen at rest' after cutting off the repetition in progress."""
        self._process(lambda k: True)
        for detector in self.sides:
            if detector.rep is not None and detector.baseline is not None:
                if detector.settling:
                    detector.close(detector.rep.trough_at)
                else:
                    detector.close(self._end - 1, interrupted=True)
            detector.reset()
        self._clear_history()

    def _record_opening_pelvis(self, t: float, angles: Mapping[str, float]) -> None:
        """Keep the pelvis position while an opening rest may still be judged (see the module docstring)."""
        if not all(name in angles for name in PELVIS_HORIZONTAL):
            return
        x, z = (float(angles[name]) for name in PELVIS_HORIZONTAL)
        if math.isfinite(x) and math.isfinite(z):
            self._opening_pelvis.append((t, x, z))
        # kept over the last seconds: a first movement without rest is judged on them too
        while self._opening_pelvis and self._opening_pelvis[0][0] < t - MAX_WALKBACK - DETECTION_WINDOW:
            self._opening_pelvis.pop(0)

    def _append(self, t: float, values: np.ndarray) -> None:
        self._times.append(t)
        self._values.append(values)
        angles = dict(zip(self.coordinates, values, strict=True))
        for detector in self.sides:
            self._raw[detector.side].append(float(detector.signal(angles)))

    def _process(self, ready) -> None:
        """Smooth and run the state machines on every sample whose smoothing window is complete."""
        half = DETECTION_WINDOW / 2
        some_side = self.sides[0].side
        while self.first + len(self.smoothed[some_side]) < self._end:
            k = self.first + len(self.smoothed[some_side])
            if not ready(k):
                break
            t_k = self.time(k)
            lo = bisect_left(self._times, t_k - half)
            hi = bisect_right(self._times, t_k + half)
            for detector in self.sides:
                raw = self._raw[detector.side]
                value = sum(raw[lo:hi]) / (hi - lo)
                self.smoothed[detector.side].append(value)
            for detector in self.sides:
                detector.step(k, t_k, self.smoothed[detector.side][k - self.first])
