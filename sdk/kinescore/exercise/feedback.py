"""Live feedback for games: where the person is in the repetition (progress) and cues while they move.

Read off the repetition detector's state after each sample, never from the future: a game drives a
progress bar with `Progress` every frame, and shows or says a `Cue` when something is happening now:

- `compensation.<name>`: a profile's compensation is beyond its threshold during the repetition (the same
  excursion from the repetition's start, or level, against the same allowance, the person's own baseline
  included, on the same limb, that the score's penalty measures, on the detector's unsmoothed samples, so
  it comes as soon as it happens; none before the own baseline is known);
- `go_deeper`: the movement has stalled (no new peak for STALL_S) short of GO_DEEPER_FRACTION of the
  target, while there is still time to go on;
- `slow_down`: the person turns back sooner than SLOW_DOWN_FRACTION of the profile's tempo after the start
  (the way out of a repetition at the profile's tempo takes about half of it).

Each code is said at most once per repetition (debounced); the texts are short English sentences, the
codes stable for a game's own words.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from kinescore.exercise.events import Cue, Phase, Progress
from kinescore.exercise.reps import RepetitionDetector
from kinescore.exercise.schema import Compensation
from kinescore.exercise.scoring import departure, judged_in
from kinescore.exercise.side_detector import SideDetector
from kinescore.trusted import trusted

STALL_S = 0.4  # s without a new peak: the movement has stopped going further
GO_DEEPER_FRACTION = 0.9  # of the target: a stall below this earns a go_deeper
GO_DEEPER_MIN_FRACTION = 0.3  # ... once the movement is clearly one (not a fidget at rest)
SLOW_DOWN_FRACTION = 0.25  # of the tempo: turning back sooner than this after the start is too fast
HOLD_SETTLE_S = 0.3  # s without a new peak before the phase reads "hold" (not the turn of a quick movement)
HOLD_BAND_FRACTION = 0.05  # of the target: within this of the peak is holding
# A compensation's cue measures from the median of the repetition's first samples, as the penalty measures
# from the smoothed start: from the single start sample, UI-PRMD s01's correct sit-to-stands were cued on 4 of
# 7 (the raw start 1-3 deg off the smoothed one), deep squats on 2 of 7; from the median of 5, none.
START_SAMPLES = 5


def cue_text(compensation: Compensation) -> str:
    """The words of a compensation cue: the profile's description, as a caution."""
    what = compensation.description or compensation.name.replace("_", " ")
    return f"Careful: {what}."


class Feedback:
    """Progress and cues of one detector; call `update(t)` after each detector update."""

    def __init__(self, detector: RepetitionDetector) -> None:
        self.detector = detector
        self.exercise = detector.exercise
        self._said: set[tuple[str, int, str]] = set()  # (code, repetition start sample, side)
        # side -> (its repetition's start sample, per compensation the coordinate's value there, deg)
        self._starts: dict[str, tuple[int, dict[str, float | None]]] = {}
        # (side, repetition start sample) -> the peak at which it turned back: "returning" holds until the
        # repetition ends or goes a band beyond that peak (no flicker between hold and returning at the top).
        self._turned: dict[tuple[str, int], float] = {}
        self._peaks: deque[tuple[float, float]] = deque()  # (t, peak) of the repetition in progress
        self._hold_peak: float | None = None  # the peak a hold began at: it lasts until a band beyond it
        self._leaving = False  # at rest as the detector sees it, but clearly on the way out
        self._target = (math.nan, math.nan)  # the last target shown, and as Progress shows it (rounded)
        # Per compensation, made once (they are read every frame of a repetition): its cue's code and text.
        self._compensation_cues = [
            (compensation, f"compensation.{compensation.name}", cue_text(compensation))
            for compensation in self.exercise.compensations
        ]

    def _primary(self) -> SideDetector:
        """The side that is moving (sides in turn), else the first."""
        sides = self.detector.sides
        for side in sides:  # (a loop, not next() of a generator: every frame)
            if side.rep is not None:
                return side
        return sides[0]

    def progress(self, t: float) -> Progress | None:
        side = self._primary()
        s = side.last_value
        if s == math.inf:
            return None  # no sample yet
        target = side.target
        rest = side.baseline if side.baseline is not None else side.rest_level
        fraction = min(1.0, max(0.0, (s - rest) / target)) if target > 0 else 0.0
        rep = side.rep
        if rep is None:
            # Clearly off rest but not yet past the detector's start level: on the way out (the repetition
            # itself is known once the start level is crossed; the bar should not wait for it).
            # (Hysteresis: once leaving, until back within half the end level of rest.)
            level = side.rest_delta if self._leaving else side.end_level
            self._leaving = side.baseline is not None and s > side.baseline + level
            phase: Phase = "moving_out" if self._leaving else "rest"
            self._turned.clear()
            self._peaks.clear()
            self._hold_peak = None
        else:
            self._leaving = False
            band = HOLD_BAND_FRACTION * target
            key = (side.side, rep.start)
            if side.settling or s < rep.peak - band:
                self._turned.setdefault(key, rep.peak)
            if key in self._turned and rep.peak > self._turned[key] + band:
                del self._turned[key]  # it went on further after all
            self._peaks.append((t, rep.peak))
            while len(self._peaks) > 1 and self._peaks[1][0] <= t - HOLD_SETTLE_S:
                self._peaks.popleft()
            t_then, peak_then = self._peaks[0]
            holding = self._hold_peak is not None and rep.peak < self._hold_peak + band
            if key in self._turned:
                phase, self._hold_peak = "returning", None
            elif holding or (t - t_then >= HOLD_SETTLE_S and rep.peak - peak_then < band):  # a peak that stopped
                phase = "hold"
                self._hold_peak = rep.peak if not holding else self._hold_peak
            else:
                phase, self._hold_peak = "moving_out", None
        index = rep.index if rep is not None and rep.announced else self.detector.last_index + 1
        if target != self._target[0]:  # (round() with digits costs ~0.5 µs: a side's target is rounded once)
            self._target = (target, round(target, 2))
        return trusted(  # every frame: without validation (kinescore.trusted), every field in Progress's order
            Progress,
            {
                "side": side.side,
                "phase": phase,
                "fraction": fraction if fraction == 0.0 or fraction == 1.0 else round(fraction, 3),  # (at rest: 0)
                "rep": index,
                "signal_deg": round(side.orientation * s, 2),
                "target_deg": self._target[1],
            },
        )

    def cues(self, t: float) -> list[Cue]:
        out: list[Cue] = []
        for side in self.detector.sides:
            rep = side.rep
            if rep is None or side.baseline is None or rep.provisional:
                continue
            index = rep.index if rep.announced else None
            for code, text in self._due(side, t):
                key = (code, rep.start, side.side)
                if key not in self._said:
                    self._said.add(key)
                    out.append(Cue(t=t, code=code, text=text, side=side.side, index=index))
        return out

    def _start_values(self, side: SideDetector) -> dict[str, float | None]:
        """Per compensation, its coordinate at the start of `side`'s repetition: the median of the first
        START_SAMPLES samples (deg), once there are that many (none before: no cue yet), kept for the
        repetition."""
        rep = side.rep
        assert rep is not None
        known = self._starts.get(side.side)
        if known is not None and known[0] == rep.start:
            return known[1]
        values: dict[str, float | None] = {}
        for compensation, _, _ in self._compensation_cues:
            samples = [
                self.detector.coordinate_deg(compensation.coordinate, rep.start + k) for k in range(START_SAMPLES)
            ]
            finite = [v for v in samples if v is not None and v == v]
            values[compensation.name] = float(np.median(finite)) if len(finite) == START_SAMPLES else None
        if all(v is not None for v in values.values()):
            self._starts[side.side] = (rep.start, values)  # complete: kept for the repetition
        return values

    def _due(self, side: SideDetector, t: float) -> list[tuple[str, str]]:
        rep = side.rep
        assert rep is not None and side.baseline is not None
        exercise, detector = self.exercise, self.detector
        due = []
        allowance = detector.compensation_allowance() or {}  # empty: not judged yet (no own baseline)
        starts = self._start_values(side) if allowance else {}
        for compensation, code, text in self._compensation_cues:
            allowed = allowance.get(compensation.name)
            if allowed is None or not judged_in(compensation, side.side):
                continue
            start = starts.get(compensation.name)
            now = detector.coordinate_deg(compensation.coordinate)
            if start is not None and now is not None and departure(compensation, now, start) > allowed:
                due.append((code, text))
        target = side.target
        reached = (rep.peak - side.baseline) / target if target > 0 else 1.0
        if not side.settling and t - rep.t_peak >= STALL_S and GO_DEEPER_MIN_FRACTION <= reached < GO_DEEPER_FRACTION:
            due.append(("go_deeper", f"Go a little further: {100 * reached:.0f}% of the target so far."))
        tempo = exercise.tempo
        turned = side.settling or side.last_value < rep.peak - HOLD_BAND_FRACTION * target
        if tempo is not None and turned and rep.t_peak - rep.t_start < SLOW_DOWN_FRACTION * tempo:
            due.append(("slow_down", f"Slow down: take about {tempo:g} s for each repetition."))
        return due
