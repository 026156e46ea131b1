"""The state machine of one side's repetition signal (kinescore.exercise.reps runs one per side).

Everything here is in degrees (the detector converts the filter's radians once, as samples arrive) and
in the detector's orientation: a side that may rest at either end of its movement (sit-to-stand, seated
or standing) has one state machine per end, the second on the mirrored signal, and the first of them to
find its rest is the one kept. The module docstring of kinescore.exercise.reps says how a repetition is
found; the constants are there.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from statistics import median
from typing import TYPE_CHECKING

import numpy as np

from kinescore.exercise.events import HoldAchieved, RepStarted, Side
from kinescore.exercise.profile import Exercise
from kinescore.exercise.signal import Signal

if TYPE_CHECKING:
    from kinescore.exercise.reps import RepetitionDetector

SETTLE_TIME = 0.25  # s after the end crossing to find the lowest point
MAX_WALKBACK = 4.0  # s, how far back a repetition's start may be looked for
REST_BAND_FRACTION = 0.1  # the signal counts as still when it stays within this fraction of the target ...
REST_BAND_FLOOR_FACTOR = 2.5  # ... or within this many noise floors, whichever is larger
OPENING_REST_TIME = 0.2  # s of stillness at the very start of a stream that count as rest
OPENING_MAX_TRAVEL = 0.1  # m of horizontal pelvis travel allowed over that opening (walking covers more)
RETURN_STILL_TIME = 0.3  # s still near rest, mid-repetition, that end it (see _back_at_rest)
FIRST_MOVEMENT_TOLERANCE_FACTOR = 2.0  # a first movement's floor may be this many rest tolerances off rest
# m between where a first repetition without rest began and ended (horizontal pelvis): walking in covers a
# step or more (0.5 m+); a squat's or a lunge's pelvis comes back, within what the filter's pelvis drifts
# just after it starts (0.105 m measured on UI-PRMD m01 s01 opening at the bottom of a squat).
FIRST_REP_MAX_DISPLACEMENT = 0.25


@dataclass
class Rep:
    """A repetition in progress (sample indices are absolute, values in the detector's orientation)."""

    start: int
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
    provisional: bool = False  # begun from a floor, no rest seen: believed only once it is whole


def rep_is_a_fidget(detector: SideDetector, k: int) -> bool:
    """A first repetition begun without rest that has not reached the partial level (by sample k): once the
    person is still for rest_time it is over (a step of someone walking in, from a floor behind the rest)."""
    rep = detector.rep
    assert rep is not None
    return rep.provisional and not detector.reached_partial(rep, k)


class SideDetector:
    """One side's signal: rest learning, start/end hysteresis, holds. Degrees, in its orientation."""

    def __init__(self, owner: RepetitionDetector, side: Side, exercise: Exercise, orientation: int = 1):
        self.owner, self.side, self.orientation = owner, side, orientation
        self.signal = Signal(exercise.signal(side))
        spec = exercise.repetition
        self.target = target = exercise.signal_target_deg(side)  # deg above rest
        floor = spec.noise_floor_deg
        self.start_level = max(spec.start.degrees(target), 2.0 * floor)
        self.end_level = min(max(spec.end.degrees(target), floor), 0.75 * self.start_level)
        self.rest_delta = self.end_level / 2.0
        self.trough_tolerance = max(1.0, 0.2 * self.end_level)
        self.partial_level = exercise.partial_fraction * target
        self.rest_band = max(REST_BAND_FRACTION * target, REST_BAND_FLOOR_FACTOR * floor)
        # Mirrored, the movement's far end (rest + target) is where this state machine rests.
        self.rest_level = spec.rest_level_deg if orientation > 0 else -(spec.rest_level_deg + target)
        self.rest_tolerance = spec.rest_tolerance_deg
        self.rest_time = spec.rest_time
        self.min_duration = spec.min_duration
        self.refractory = spec.refractory
        self.rest_between_sides = spec.rest_between_sides
        self.hold_time = exercise.hold_time
        self.peer: SideDetector | None = None
        self.reset()

    def reset(self) -> None:
        self.baseline: float | None = None
        self.still: deque[tuple[float, float]] = deque()
        self.still_since: float | None = None
        self.last_value = math.inf
        self.rep: Rep | None = None
        self.settling = False
        self.refractory_until = -math.inf
        self.last_end = -1
        self.opening = True  # the stream's first samples may still be taken for rest
        self.floor: deque[tuple[float, float]] = deque()  # (t, s), increasing s: the running minimum
        # The baseline is a guess, not a rest seen still for rest_time: a floor a first repetition began from,
        # or a stream's short opening that was already rising.
        self.rest_guessed = False
        self.rising_opening = False  # the still level just returned is such an opening
        self.reported = 0  # repetitions this state machine has had reported
        self.counted_until = -math.inf  # end (s) of the last repetition it had counted (not partial)
        self.left_rest_with_peer = False  # the peer's repetition ended while this side was away from rest

    def value(self, k: int) -> float:
        """The smoothed signal at absolute sample k, in this state machine's orientation."""
        return self.orientation * self.owner.smoothed[self.side][k - self.owner.first]

    @property
    def active(self) -> bool:
        """Mid-repetition and not yet on the way back to rest."""
        return self.rep is not None and not self.settling

    def _peer_active(self) -> bool:
        """The other side is mid-repetition, its return included (a side lunge's return bends this side)."""
        return self.peer is not None and self.peer.rep is not None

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

    def peer_ended(self) -> None:
        """The other side's repetition just ended. If this side is away from its rest, it is that movement's
        return (a side lunge pushes back with the other knee bent), not a start: it must touch rest first.
        Not where a profile says a person may turn from one side straight into the other
        (`rest_between_sides: false`, a torso rotation): there that rise is this side's own repetition."""
        if (
            self.rest_between_sides
            and self.rep is None
            and self.baseline is not None
            and self.last_value > self.baseline + self.end_level
        ):
            self.left_rest_with_peer = True

    def _still_level(self, t: float, s: float) -> float | None:
        """The median of the last rest_time seconds if the signal stayed still, else None.

        Still: within the rest band and without a trend (a slow movement through the band is not rest)."""
        self.still.append((t, s))
        while self.still and self.still[0][0] < t - self.rest_time:
            self.still.popleft()
        self.rising_opening = False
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
        # Rising (by the trend that makes a longer stretch not still): the movement may have begun, a guess.
        self.rising_opening = float(np.median(values[len(values) // 2 :])) - level > self.rest_band / 3
        return level

    def reached_partial(self, rep: Rep, end: int) -> bool:
        """Whether the repetition reached the partial level by sample `end`: on this side's signal, or (a
        `both` profile comparing limbs) on the one limb that moved alone, as the repetition will be judged
        (a one-arm raise is not half a two-arm one)."""
        assert self.baseline is not None
        if rep.peak >= self.baseline + self.partial_level:
            return True
        alone = self.owner.one_limb_amplitude(rep.start, end) if self.orientation > 0 else None
        return alone is not None and alone >= self.partial_level

    def step(self, k: int, t: float, s: float) -> None:
        self.last_value = s
        still = self._still_level(t, s)
        if self.rep is None:
            self._at_rest(k, t, s, still)
        elif not self.settling:
            level = self._back_at_rest(t)
            if still is not None and rep_is_a_fidget(self, k):
                level = still  # (close() below forgets it: the still stretch is learned as rest next)
            if level is not None:
                self.close(self.owner.index_at(t - RETURN_STILL_TIME))
                if self.baseline is not None:  # (a first repetition that was not one has left it unknown)
                    self.baseline, self.rest_guessed = level, False
                return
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
                self.baseline, self.rest_guessed = still, self.rising_opening
        if self.baseline is None:
            self._first_movement(k, t, s)
            return
        if self.rest_guessed and (self.peer is None or self.owner.limb_signals):
            # Rest guessed from a floor or a rising opening: a stream opening on the way up (the arm half raised)
            # made it; once the person has come clearly lower, near the usual rest, that is the rest (UI-PRMD
            # m08 s01: 15.8 deg on the Vicon marker geometry from an opening rising 5.5 deg, the arm back at
            # 5-7 between extensions). Not with a mirrored peer side: the other side's movement takes this
            # side's signal below its rest; an independent limb's signal is not moved by the other's.
            lowest = self._lowest_recent(t, s)
            if (
                lowest < self.baseline - self.end_level
                and abs(lowest - self.rest_level) <= FIRST_MOVEMENT_TOLERANCE_FACTOR * self.rest_tolerance
            ):
                self.baseline = lowest
        if self.left_rest_with_peer:
            # Back at rest means near it (rest_delta, as a repetition's end), not merely below the end level:
            # UI-PRMD m04 s02's Kinect folds the left leg between right lunges, and the knee difference came
            # back to 1.1 deg under the left's end level only, then read as a left partial lunge.
            self.left_rest_with_peer = s > self.baseline + self.rest_delta
            return
        if s > self.baseline + self.start_level and t >= self.refractory_until and not self._peer_active():
            self._begin(k, t, s)

    def _back_at_rest(self, t: float) -> float | None:
        """Still for RETURN_STILL_TIME mid-repetition and far below the peak, and either below the start level
        or in a first repetition begun without rest (whose floor may have been a step of someone walking
        in): the person is back at rest, a little above the rest learned earlier (which a first repetition
        may have taken from a low floor); not holding, which is near the peak. That level, else None."""
        rep = self.rep
        assert rep is not None and self.baseline is not None
        if t - rep.t_peak < RETURN_STILL_TIME:
            return None
        recent = [v for u, v in self.still if u >= t - RETURN_STILL_TIME]
        level = float(median(recent))
        if (
            max(recent) - min(recent) <= self.rest_band / 2
            and (level < self.baseline + self.start_level or rep.provisional)
            and rep.peak > level + self.start_level
        ):
            return level
        return None

    def _first_movement(self, k: int, t: float, s: float) -> None:
        """Not seen still at rest yet: a clear rise from the lowest level of the last seconds starts the first
        repetition, that level taken for rest (a person who starts moving at once, or never stands still
        between repetitions). A stream opening mid-movement falls first, and its floor follows it down, so
        the movement it opens on is not counted; a floor far from the usual rest is not believed, nor a
        repetition the person ended elsewhere (walking in; close() judges it): a side lunge moves the pelvis
        too, and comes back."""
        lowest = self._lowest_recent(t, s)
        if (
            s > lowest + self.start_level
            and abs(lowest - self.rest_level) <= FIRST_MOVEMENT_TOLERANCE_FACTOR * self.rest_tolerance
            and t >= self.refractory_until
            and not self._peer_active()
            and self._peer_at_rest()
        ):
            self.baseline = lowest
            self.rest_guessed = True
            self._begin(k, t, s)
            assert self.rep is not None
            self.rep.provisional = True

    def _lowest_recent(self, t: float, s: float) -> float:
        """The lowest value of the last MAX_WALKBACK seconds (a running minimum), s included."""
        floor = self.floor
        while floor and floor[0][0] < t - MAX_WALKBACK:
            floor.popleft()
        while floor and floor[-1][1] >= s:
            floor.pop()
        floor.append((t, s))
        return floor[0][1]

    def _begin(self, k: int, t: float, s: float) -> None:
        assert self.baseline is not None
        owner = self.owner
        # Not before this side's or (mirrored signals) the other side's last repetition ended.
        peer_end = self.peer.last_end if self.peer is not None else -1
        earliest = max(self.last_end, peer_end, owner.first, owner.index_at(t - MAX_WALKBACK))
        i = k
        while i > earliest and (self.value(i) > self.baseline + self.rest_delta or self.value(i - 1) < self.value(i)):
            i -= 1
        self.rep = Rep(start=i, t_start=owner.time(i), peak=s, t_peak=t)
        self._announce_if_due(t)

    def _announce_if_due(self, t: float, rep: Rep | None = None) -> None:
        """rep_started once the movement has lasted min_duration; a provisional or mirrored one at its end."""
        rep = rep or self.rep
        assert rep is not None
        # Mirrored, a repetition goes from the far end back to it; the stream may end, or the person settle,
        # at the profile's own rest in between: announced once whole.
        # While the resting end is not known, a repetition in progress may be of the end that is dropped.
        in_progress = self.rep is rep
        deferred = rep.provisional or (in_progress and (self.orientation < 0 or not self.owner.settled(self.side)))
        if not rep.announced and not deferred and t - rep.t_start >= self.min_duration:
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
        # Clearly below the end level, though not down to rest: a person back between repetitions a little
        # above the rest learned earlier (back-to-back sit-to-stands), not noise.
        returned = rep.trough <= self.baseline + self.end_level - self.trough_tolerance
        if s > self.baseline + self.start_level:
            self.close(rep.trough_at)
            self._at_rest(k, t, s, None)
        elif s > self.baseline + self.end_level and not (near_rest or returned):
            self.settling = False  # noise dipped below the end level: the repetition goes on
        elif (
            s > self.baseline + self.end_level
            or (near_rest and s > rep.trough + self.trough_tolerance)
            or t >= rep.settle_until
        ):
            self.close(rep.trough_at)

    def close(self, end: int, interrupted: bool = False) -> None:
        """End the repetition in progress at sample `end` and have it reported (if it lasted long enough)."""
        rep = self.rep
        assert rep is not None and self.baseline is not None
        self.rep, self.settling = None, False
        owner = self.owner
        t_end = owner.time(end)
        self.last_end = end
        self.refractory_until = t_end + self.refractory
        if self.peer is not None and self.reached_partial(rep, end):
            # Only a movement of some size has a return that bends this side: after a fidget of the peer
            # (UI-PRMD m04 s02: 28 deg of knee difference against a 30 deg partial) this side's signal
            # well above its rest is its own lunge, begun while the fidget lasted, not a return.
            self.peer.peer_ended()
        if rep.provisional and (
            interrupted
            or not self.reached_partial(rep, end)
            or owner.pelvis_displacement(rep.start, end) > FIRST_REP_MAX_DISPLACEMENT
        ):
            # No rest was seen and the movement did not reach the target, or the person ended it elsewhere
            # (walking in): a drift, a fidget or steps, not a repetition; its floor was not rest either.
            self.baseline = None
            self.floor.clear()
            return
        if t_end - rep.t_start < self.min_duration:
            return  # a twitch, not a repetition
        if owner.counted_by_other_end(self, rep.t_start):
            # One movement is one repetition: the other end's state machine already counted one this overlaps,
            # the same movement seen from its far end, and the floor it began from was that one's midpoint,
            # not rest (UI-PRMD m05 s02 back to back: the first sit read at 122-129 deg of knee gave the
            # seated machine a floor halfway through the standing one's first repetition).
            self.baseline = None
            self.floor.clear()
            return
        rep.provisional = False
        self.reported += 1
        self._announce_if_due(t_end, rep)
        owner.report(self, rep, end, interrupted)

    def finish(self, last: int, gap: bool = False) -> None:
        """Close the repetition in progress at the end of the stream, or (`gap`) at a tracking gap, which cuts
        off a repetition not yet on its way back."""
        rep = self.rep
        if rep is None or self.baseline is None:
            return
        if self.settling:
            self.close(rep.trough_at)
            return
        if gap:
            self.close(last, interrupted=True)
            return
        if self.orientation < 0:
            return  # ended at the profile's own rest (seated): not a repetition cut off
        # Back below the start level: the return was nearly complete, so the repetition is whole.
        self.close(last, interrupted=self.value(last) > self.baseline + self.start_level)
