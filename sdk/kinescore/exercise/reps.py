"""Streaming repetition detection: joint angles in, one sample at a time; repetition events out.

The filter's angles arrive in radians; they are turned into degrees once, as each sample arrives, and
everything after that (thresholds, ROM, scores, events) is in degrees, as the profiles are written.

How a repetition is found, per side (kinescore.exercise.side_detector runs it; docs/exercises.md has the
therapist's version):

- The profile's signal is lightly smoothed (centred moving median over `DETECTION_WINDOW`, so the detector
  runs half that window behind its input; a median, because the filter's real-data angles have spikes of
  a few frames that a mean spreads over the window and across thresholds).
- Nothing is counted until the signal has been still (within a band) near the profile's usual resting level
  for `rest_time` seconds: this ignores a person walking into view and a recording that starts mid-movement.
  The median of that still stretch is this person's resting level (baseline); it is re-estimated at each
  later rest below the end level, so it follows a person whose rest differs from the profile's.
- Opening rest: a stream (or a stream resumed after a tracking gap) that *begins* at rest may show it for
  less than rest_time (segmented recordings such as UI-PRMD open 0.1–0.5 s before the movement). Its
  first `OPENING_REST_TIME` seconds count as rest when their first half stays within the rest band,
  nothing falls below it (a rise is allowed: the movement may begin at once), it lies within the
  profile's rest tolerance, and the pelvis does not travel more than `OPENING_MAX_TRAVEL` horizontally.
- No rest first: a clear rise from the lowest level of the last seconds starts a first repetition, that
  level taken for rest. It is believed (and announced) only once it is whole: it reached the partial
  level (a one-arm raise of a `both` profile: on that arm, as it is judged) and the person ended it where
  they began it (pelvis within `FIRST_REP_MAX_DISPLACEMENT`: walking in does not come back; a side lunge
  does). A floor, or a short opening that was already rising, taken for rest gives way to a clearly lower
  one near the usual rest (a stream that opened on the way up).
- A repetition starts when the signal rises above baseline + start level (after the refractory time) and
  ends when it falls back below baseline + end level (hysteresis). Its true start is found by walking back
  to where the signal left rest; its end is the lowest point within `SETTLE_TIME` after the end crossing,
  so the event comes at most DETECTION_WINDOW / 2 + SETTLE_TIME (< 0.5 s) after the repetition ends.
- Movements shorter than `min_duration` are ignored; `rep_started` is only sent once a movement has lasted
  that long, so every `rep_started` is followed by exactly one `rep_completed` for the same index.
- A repetition whose signal peak stays below `partial_fraction` of the target is reported as partial and
  not counted; so is one cut off by the end of the recording or a tracking gap longer than `MAX_GAP`.
- With alternating sides each side has its own detector; a side cannot start, nor learn its rest, while
  the other side is mid-repetition, nor start before it has come back to rest after the other side's
  repetition ended (trunk tilts use one signal and its mirror image; a side lunge's return bends the
  other knee).
- `rest_at_either_end`: a person may rest at either end of the movement (sit-to-stand: seated or
  standing); each end has its state machine (the far one on the mirrored signal) until one finds rest,
  not while another is in a first repetition without rest (a still far end of it is not rest), the one
  that counted a repetition first preferred; repetitions in progress are announced once it is known. A
  repetition that overlaps one the other end's state machine counted is not reported, and the floor it
  began from is not rest: one movement is one repetition.
- Sides the person does not follow: where a profile has left and right signals, each repetition's limbs
  are compared. One limb moving in a `both` exercise is judged on that limb (a one-arm abduction is not
  half a two-arm one) and reported with a `sides_mismatch` event; both limbs moving alike in an
  `alternating` one too. In an `alternating` one, a repetition in which the other limb moved alone is
  counted on that limb (the side whose signal started it may have been lifted by the pelvis).

ROM is max − min of each joint of interest over [t_start, t_end], on angles smoothed by a Savitzky–Golay
filter (peak-preserving; kinescore.exercise.smoothing) so that noise does not inflate it.

(Over 400 lines, a tenth of them this description: the detector's rules are written once, here, beside
the history, ROM and scoring they drive; one side's state machine is side_detector.py, the live
feedback read off it is feedback.py.)
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from statistics import median

import numpy as np

from kinescore.exercise.derived import ALL_DERIVED, all_derived_angles
from kinescore.exercise.events import Event, RepCompleted, SetCompleted, Side, SidesMismatch
from kinescore.exercise.profile import SIDES_OF_MODE, Exercise, Profile
from kinescore.exercise.scoring import (
    bilateral_symmetry,
    compensation_allowance,
    compensation_excursions,
    compensation_penalties,
    ratio_symmetry,
    score_repetition,
)
from kinescore.exercise.side_detector import OPENING_MAX_TRAVEL, Rep, SideDetector
from kinescore.exercise.signal import Signal
from kinescore.exercise.smoothing import savgol_smooth
from kinescore.model.coordinates import COORDINATES_BY_NAME

__all__ = ["OPENING_MAX_TRAVEL", "RepetitionDetector"]

DETECTION_WINDOW = 0.2  # s, centred moving median of the signal before thresholds
MAX_GAP = 1.0  # s without a valid sample: the repetition in progress is dropped and rest must be seen again
ROM_SMOOTH_WINDOW = 0.25  # s, shortest Savitzky–Golay window for ROM ...
ROM_SMOOTH_FRACTION = 0.12  # ... or this fraction of the repetition's duration (peaks stay within 1°)
PEAK_SMOOTH_FRACTION = 0.25  # the same for the signal's amplitude
KEEP_HISTORY = 6.0  # s of samples kept while no repetition is in progress
PELVIS_HORIZONTAL = ("pelvis_tx", "pelvis_tz")  # model frame: X forward, Y up, Z right
ONE_LIMB_RATIO = 0.5  # 'both': the other limb moved less than this fraction of the one that moved
BOTH_LIMBS_RATIO = 0.75  # 'alternating': the other limb moved at least this fraction as much


def _degrees_scale(name: str) -> float:
    """Radians to degrees for an angle; translations (m) stay as they are."""
    coordinate = COORDINATES_BY_NAME.get(name)
    return 1.0 if coordinate is not None and coordinate.kind == "translation" else math.degrees(1.0)


def _limb_alone(limbs: Mapping[Side, float]) -> Side | None:
    """The limb that moved alone (the other moved less than ONE_LIMB_RATIO of it), else None."""
    moved: Side = max(limbs, key=lambda s: limbs[s])
    other = limbs["left"] if moved == "right" else limbs["right"]
    return moved if other < ONE_LIMB_RATIO * limbs[moved] else None


@dataclass
class OwnHistory:
    """A person's counted repetitions, in order: durations (s), compensation excursions (deg, by
    compensation name) and amplitudes (deg, by the side counted). What a profile that judges tempo,
    compensations or ROM against the person's own first repetitions (`tempo_own_reps`,
    `compensation_own_reps`, `rom_own_reps`) compares a repetition with."""

    durations: list[float] = field(default_factory=list)
    excursions: list[dict[str, float]] = field(default_factory=list)
    amplitudes: dict[str, list[float]] = field(default_factory=dict)

    def extend(self, other: OwnHistory) -> None:
        self.durations.extend(other.durations)
        self.excursions.extend(other.excursions)
        for side, values in other.amplitudes.items():
            self.amplitudes.setdefault(side, []).extend(values)


class RepetitionDetector:
    """Finds repetitions of one exercise in a stream of joint angles and scores them.

    Feed it `update(t, angles, valid)` once per sample (angles in radians by coordinate name, as the filter
    gives them) and `finish(t)` at the end of the recording; both return the events that became known at
    time t. Events carry degrees.
    """

    def __init__(self, profile: Profile | Exercise, earlier: OwnHistory | None = None):
        """`earlier`: this person's counted repetitions before this stream (a calibration), for a profile
        that judges tempo or compensations against the person's own; `history` adds this stream's."""
        self.exercise: Exercise = profile.exercise if isinstance(profile, Profile) else profile
        exercise = self.exercise
        self.history = OwnHistory()
        if earlier is not None:
            self.history.extend(earlier)
        self._own_tempo: Exercise | None = None
        self._own_excursions: tuple[int, dict[str, float]] | None = None  # (from how many repetitions, by name)
        self._allowance: dict[str, float] | None = None
        signals = exercise.repetition.signals
        # The left and right signals a 'both' profile may also name let each repetition's limbs be compared.
        # Only limbs with signals of their own: mirrored ones (a trunk tilt, a side lunge's knee difference)
        # always move together.
        independent = {"left", "right"} <= set(signals) and set(signals["left"].leaves()) != set(
            signals["right"].leaves()
        )
        limbs: tuple[Side, Side] = ("left", "right")
        self.limb_signals: dict[Side, Signal] = (
            {side: Signal(signals[side]) for side in limbs}
            if exercise.sides in ("both", "alternating") and independent
            else {}
        )
        used = exercise.coordinates_used() | {c for s in self.limb_signals.values() for c in s.coordinates}
        self.coordinates: tuple[str, ...] = tuple(sorted(used))
        self._column = {name: j for j, name in enumerate(self.coordinates)}
        self._to_degrees = np.array([_degrees_scale(c) for c in self.coordinates])
        self._derived_needed = tuple(c for c in self.coordinates if c in ALL_DERIVED)
        orientations = (1, -1) if exercise.repetition.rest_at_either_end else (1,)
        side_names = SIDES_OF_MODE[exercise.sides]
        # Per side, one state machine per end the person may rest at; `sides` holds the ones still in play.
        self._candidates = {
            side: [SideDetector(self, side, exercise, orientation) for orientation in orientations]
            for side in side_names
        }
        if exercise.sides == "alternating":
            for mine, theirs in zip(self._candidates["left"], self._candidates["right"], strict=True):
                mine.peer, theirs.peer = theirs, mine
        self._live = {side: list(candidates) for side, candidates in self._candidates.items()}
        self._signals = {side: self._candidates[side][0].signal for side in side_names}
        self._counts: dict[Side, int] = dict.fromkeys(side_names, 0)
        self._last_amplitude: dict[Side, float] = {}
        self.reps: list[RepCompleted] = []
        self.now = -math.inf
        self._events: list[Event] = []
        self._last_index = 0
        self._sets_done = 0
        self._clear_history()

    @property
    def sides(self) -> list[SideDetector]:
        """The state machine of each side (the first still in play while the resting end is not known)."""
        return [live[0] for live in self._live.values()]

    # --- history -------------------------------------------------------------------------------------

    def _clear_history(self) -> None:
        self.first = 0  # absolute index of the oldest sample kept
        self._times: list[float] = []
        self._values: list[np.ndarray] = []  # degrees (m for translations), in the order of self.coordinates
        self._pelvis: list[tuple[float, float]] = []  # horizontal pelvis position (m), NaN when not fed
        self._raw: dict[Side, list[float]] = {side: [] for side in self._live}
        self.smoothed: dict[Side, list[float]] = {side: [] for side in self._live}
        self._last_valid: float | None = None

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
        lo, hi = self.index_at(t_from) - self.first, self.index_at(t_to + DETECTION_WINDOW / 2 + 1e-9) - self.first
        xz = np.asarray(self._pelvis[lo:hi], dtype=float).reshape(-1, 2)
        xz = xz[np.isfinite(xz).all(axis=1)]
        if len(xz) < 2:
            return 0.0
        return float(np.max(np.hypot(*(xz - xz[0]).T)))

    def pelvis_displacement(self, start: int, end: int) -> float:
        """Horizontal pelvis distance (m) between samples start and end; 0 when no pelvis position is fed."""
        a, b = (np.asarray(self._pelvis[i - self.first], dtype=float) for i in (start, end))
        distance = float(np.hypot(*(b - a)))
        return distance if math.isfinite(distance) else 0.0

    def window(self, start: int, end: int, fraction: float) -> dict[str, np.ndarray]:
        """Smoothed coordinate series (deg) over samples start..end inclusive, plus their times as '__t__'.

        The smoothing runs over a slice widened by half its window on each side (where samples exist) so
        that the window's edges, at rest, are not polynomial extrapolations of noise."""
        lo, hi = start - self.first, end - self.first + 1
        times = np.asarray(self._times[lo:hi])
        values = np.asarray(self._values[lo:hi])
        if len(times) >= 3:
            step = float(np.median(np.diff(times)))
            span = max(ROM_SMOOTH_WINDOW, fraction * float(times[-1] - times[0]))
            length = max(5, int(round(span / step)) | 1) if step > 0 else 5
            lo_wide, hi_wide = max(0, lo - length // 2), min(len(self._times), hi + length // 2)
            wide = np.asarray(self._values[lo_wide:hi_wide])
            if len(wide) > length:
                values = savgol_smooth(wide, length)[lo - lo_wide : hi - lo_wide]
        series = {name: values[:, j] for j, name in enumerate(self.coordinates)}
        series["__t__"] = times
        return series

    def _prune(self) -> None:
        if len(self._times) < 600:
            return
        keep_from = self.index_at(self.now - KEEP_HISTORY)
        for live in self._live.values():
            for detector in live:
                if detector.rep is not None:
                    keep_from = min(keep_from, detector.rep.start)
        cut = keep_from - self.first
        if cut <= 0:
            return
        del self._times[:cut], self._values[:cut], self._pelvis[:cut]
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

    @property
    def last_index(self) -> int:
        """The index given to the last repetition announced (0 before the first)."""
        return self._last_index

    def coordinate_deg(self, name: str, index: int | None = None) -> float | None:
        """A coordinate the detector keeps (deg; m for a translation) at absolute sample `index` (the latest by
        default); None where it keeps no such coordinate or sample."""
        column = self._column.get(name)
        if column is None or not self._values:
            return None
        k = len(self._values) - 1 if index is None else index - self.first
        return float(self._values[k][column]) if 0 <= k < len(self._values) else None

    @property
    def counts(self) -> dict[Side, int]:
        """Repetitions counted so far, per side."""
        return dict(self._counts)

    def baseline_deg(self, side: Side) -> float | None:
        """The resting level of a side's signal (deg), None until the person has been seen at rest."""
        detector = next(d for d in self.sides if d.side == side)
        return None if detector.baseline is None else detector.orientation * detector.baseline

    def _limb_amplitudes(self, columns: Mapping[str, np.ndarray]) -> dict[Side, float]:
        """How far each limb's own signal rose over the repetition (deg), from where it started."""
        out: dict[Side, float] = {}
        for side, signal in self.limb_signals.items():
            values = np.atleast_1d(np.asarray(signal(columns), dtype=float))
            out[side] = float(np.max(values) - values[0])
        return out

    def one_limb_amplitude(self, start: int, end: int) -> float | None:
        """In a `both` profile that compares limbs: how far the one limb that moved alone rose over samples
        start..end (deg; the other limb moved less than ONE_LIMB_RATIO of it), else None."""
        if self.exercise.sides != "both" or not self.limb_signals:
            return None
        limbs = self._limb_amplitudes(self.window(start, end, PEAK_SMOOTH_FRACTION))
        alone = _limb_alone(limbs)
        return None if alone is None else limbs[alone]

    def _tempo_exercise(self) -> Exercise:
        """The exercise a repetition is scored against: with `tempo_own_reps` = N, once N repetitions are
        counted, its tempo is the median of their durations (a person's own pace: UI-PRMD s01's correct
        deep squats take 2.1 s, s02's sit-to-stands 1.6 s against s01's 2.6 s)."""
        wanted = self.exercise.tempo_own_reps
        if wanted == 0 or len(self.history.durations) < wanted:
            return self.exercise
        if self._own_tempo is None:
            own = float(np.median(self.history.durations[:wanted]))
            self._own_tempo = self.exercise.model_copy(update={"tempo": own})
        return self._own_tempo

    def _excursion_baseline(self) -> dict[str, float]:
        """With `compensation_own_reps` = N: per compensation judged in N counted repetitions (a `limb`
        compensation only in those of its side), the median of its first N excursions, which a repetition's
        must exceed by the threshold (the filter reads a secondary joint of one person differently from
        another's: in UI-PRMD's correct sit-to-stands the right hip's adduction moves by a median 13 deg for
        s02 through the CEKF, 2 for s01). Empty before, or without."""
        wanted = self.exercise.compensation_own_reps
        if wanted == 0 or len(self.history.excursions) < wanted:
            return {}
        if self._own_excursions is None or self._own_excursions[0] != len(self.history.excursions):
            own: dict[str, float] = {}
            for compensation in self.exercise.compensations:
                name = compensation.name
                first = [e[name] for e in self.history.excursions if name in e][:wanted]
                if len(first) == wanted:
                    own[name] = float(np.median(first))
            self._own_excursions = (len(self.history.excursions), own)
        return self._own_excursions[1]

    def compensation_allowance(self) -> dict[str, float] | None:
        """How far each compensation may go (deg, by name) before it is flagged: its threshold, beyond the
        person's own median excursion with `compensation_own_reps` = N, for those judged in N counted
        repetitions so far. None until there is one: the person's own is not known yet, and judged against 0
        the first N correct repetitions were flagged on all 7 UI-PRMD movements measured, 3 of 3 for both
        subjects on 5 (the CEKF reads a trunk or hip 10-25 deg off in every repetition, which the own
        baseline takes away)."""
        if self.exercise.compensation_own_reps == 0:
            if self._allowance is None:
                self._allowance = compensation_allowance(self.exercise)
            return self._allowance
        baseline = self._excursion_baseline()
        if not baseline:
            return None
        if self._allowance is None or len(self._allowance) != len(baseline):
            self._allowance = compensation_allowance(self.exercise, baseline)
        return self._allowance

    def _own_amplitude(self, side: Side) -> float | None:
        """With `rom_own_reps` = N, once N repetitions of `side` are counted: the median of their amplitudes
        (deg), the reach a repetition's ROM part is judged against (the CEKF reads a raised thigh 30-50 deg
        higher than the Vicon does, UI-PRMD m06, so a therapist's 70 deg is met by every raise)."""
        wanted = self.exercise.rom_own_reps
        first = self.history.amplitudes.get(side, [])[:wanted]
        return float(np.median(first)) if wanted > 0 and len(first) == wanted else None

    def report(self, detector: SideDetector, rep: Rep, end: int, interrupted: bool) -> None:
        """The RepCompleted of a finished repetition: ROM, amplitude, limbs, score; counted unless partial."""
        exercise, side = self.exercise, detector.side
        assert detector.baseline is not None
        degrees = self.window(rep.start, end, ROM_SMOOTH_FRACTION)
        times = degrees.pop("__t__")
        # The peak of a whole movement is broad: a wider window keeps noise from inflating the amplitude
        # that decides "partial".
        peak_columns = self.window(rep.start, end, PEAK_SMOOTH_FRACTION)
        signal = detector.orientation * np.atleast_1d(np.asarray(detector.signal(peak_columns), dtype=float))
        at_peak = int(np.argmax(signal))
        amplitude = float(signal[at_peak]) - detector.baseline
        judged_side: Side = side
        mismatch: Side | None = None
        limbs = self._limb_amplitudes(peak_columns) if detector.orientation > 0 else {}
        if limbs:
            alone = _limb_alone(limbs)
            if exercise.sides == "both" and alone is not None:
                mismatch = judged_side = alone
                amplitude = max(amplitude, limbs[alone])
            elif exercise.sides == "alternating" and min(limbs.values()) >= BOTH_LIMBS_RATIO * max(limbs.values()):
                mismatch = "both"
            elif exercise.sides == "alternating" and alone is not None and alone != side:
                # The other limb moved alone (this side's signal started the repetition: a lost leg's angles
                # held while the pelvis tilt lifted the other leg's signal): it is that limb's repetition.
                side = judged_side = alone
                amplitude = limbs[alone]
        rom = {c: round(float(np.ptp(degrees[c])), 2) for c in exercise.joints_of_interest}
        partial = interrupted or amplitude < detector.partial_level
        other_side: Side = "left" if side == "right" else "right"
        peer_amplitude = self._last_amplitude.get(other_side)
        if exercise.sides == "both" and judged_side == "both":
            symmetry = bilateral_symmetry(rom, exercise)
        elif exercise.sides == "alternating" and peer_amplitude is not None:
            symmetry = ratio_symmetry(amplitude, peer_amplitude)
        else:
            symmetry = None
        excursions = compensation_excursions(
            exercise, degrees, {c: float(v[0]) for c, v in degrees.items()}, judged_side
        )
        allowance = self.compensation_allowance()
        penalties = [] if allowance is None else compensation_penalties(exercise, excursions, allowance)
        duration = self.time(end) - rep.t_start
        score = score_repetition(
            self._tempo_exercise(),
            judged_side,
            rom,
            duration,
            rep.held,
            symmetry,
            penalties,
            amplitude,
            self._own_amplitude(side),
        )
        if not partial:
            self.history.durations.append(duration)
            self.history.excursions.append(excursions)
            self.history.amplitudes.setdefault(side, []).append(amplitude)
            self._counts[side] += 1
            self._last_amplitude[side] = amplitude
            detector.counted_until = self.time(end)
        self.emit(
            RepCompleted(
                t=self.now,
                index=rep.index,
                side=side,
                count=self._counts[side],
                t_start=rep.t_start,
                t_end=self.time(end),
                t_peak=float(times[at_peak]),
                duration=round(duration, 4),
                rom=rom,
                amplitude=round(amplitude, 2),
                held=round(rep.held, 3),
                partial=partial,
                interrupted=interrupted,
                partial_reason=("interrupted" if interrupted else "too_small") if partial else None,
                score=score,
            )
        )
        if mismatch is not None:
            self.emit(SidesMismatch(t=self.now, index=rep.index, side=side, expected=exercise.sides, seen=mismatch))
        if not partial:
            self._counted()

    def _counted(self) -> None:
        reps = self.exercise.reps
        sets = min(self._counts.values()) // reps
        if sets > self._sets_done:
            self._sets_done = sets
            self.emit(SetCompleted(t=self.now, set_index=sets, reps=reps))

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
                # e.g. shoulder elevation from the arm's angles (computed in radians, as the model's)
                missing_derived = tuple(n for n in self._derived_needed if n not in angles)
                angles = {**angles, **all_derived_angles(angles, missing_derived)}
            try:
                picked = [angles[c] for c in self.coordinates]
            except KeyError:
                missing = [c for c in self.coordinates if c not in angles]
                raise ValueError(
                    f"angles at t={t:.6g} s lack {missing}, needed by exercise '{self.exercise.id}'"
                ) from None
            values = np.array(picked, dtype=float) * self._to_degrees
            # (As floats, once: the finiteness test and the signals read them a few times faster than numpy's.)
            listed = values.tolist()
            if not all(map(math.isfinite, listed)):
                values = None  # a sample the filter could not estimate: treated as a gap
        if self._last_valid is not None and t - self._last_valid > MAX_GAP:
            self._interrupt()
        if values is not None:
            self._append(t, values, listed, angles)
            self._process(lambda k: t >= self.time(k) + DETECTION_WINDOW / 2)
            self._last_valid = t
            self._prune()
        return self._take_events()

    def finish(self, t: float | None = None) -> list[Event]:
        """End of the stream: close any repetition in progress. The detector then waits for rest again."""
        if t is not None and t > self.now:
            self.now = t
        self._close_every_live(gap=False)
        self._restart()
        return self._take_events()

    def _close_every_live(self, gap: bool) -> None:
        """The stream's end or a tracking gap: close the repetition under way of every state machine still in
        play, not only the first. While the resting end is not known the repetition under way may be the
        other end's (UI-PRMD m05 s02 e07 ends on its way back to standing while the seated machine is in a
        first repetition begun at the sit). Those already on their way back first: a whole repetition is
        counted, and one overlapping it is then not."""
        if not self._times:
            return
        self._process(lambda k: True)
        for live in self._live.values():
            for detector in sorted(live, key=lambda d: not d.settling):
                detector.finish(self._end - 1, gap)

    def _take_events(self) -> list[Event]:
        events, self._events = self._events, []
        return events

    def _restart(self) -> None:
        """Back to 'not seen at rest', every resting end possible again."""
        for side, candidates in self._candidates.items():
            for detector in candidates:
                detector.reset()
            self._live[side] = list(candidates)
        self._clear_history()

    def _interrupt(self) -> None:
        """A gap in tracking: drop into 'not seen at rest' after cutting off the repetitions in progress."""
        self._close_every_live(gap=True)
        self._restart()

    def _append(self, t: float, values: np.ndarray, listed: list[float], angles: Mapping[str, float]) -> None:
        """Keep one sample: `values` (deg, m) in the order of self.coordinates, `listed` the same as floats."""
        self._times.append(t)
        self._values.append(values)
        x, z = PELVIS_HORIZONTAL
        self._pelvis.append(
            (float(angles[x]) if x in angles else math.nan, float(angles[z]) if z in angles else math.nan)
        )
        columns = dict(zip(self.coordinates, listed, strict=True))
        for side, signal in self._signals.items():
            self._raw[side].append(float(signal(columns)))

    def _process(self, ready: Callable[[int], bool]) -> None:
        """Smooth and run the state machines on every sample whose smoothing window is complete."""
        half = DETECTION_WINDOW / 2
        some_side = next(iter(self._live))
        while self.first + len(self.smoothed[some_side]) < self._end:
            k = self.first + len(self.smoothed[some_side])
            if not ready(k):
                break
            t_k = self.time(k)
            lo = bisect_left(self._times, t_k - half)
            hi = bisect_right(self._times, t_k + half)
            for side, raw in self._raw.items():
                self.smoothed[side].append(float(median(raw[lo:hi])))
            for side, live in self._live.items():
                s = self.smoothed[side][k - self.first]
                for detector in live:
                    detector.step(k, t_k, detector.orientation * s)
                if len(live) > 1:
                    self._settle_resting_end(side)

    def _settle_resting_end(self, side: Side) -> None:
        """Keep the first state machine of a side that found its rest, one that counted a repetition first.

        Not while one of them is in a first repetition without rest (it may still be a fidget, or whole):
        a person who stands, sits for a second and stands up again has not rested seated, that was the
        far end of the repetition under way (UI-PRMD's m05 files open on the way down)."""
        live = self._live[side]
        if any(d.rep is not None and d.rep.provisional for d in live):
            return
        decided = sorted((d for d in live if d.baseline is not None), key=lambda d: -d.reported)
        if decided:
            self._live[side] = decided[:1]

    def counted_by_other_end(self, detector: SideDetector, t_start: float) -> bool:
        """Whether another state machine of the detector's side still in play (`rest_at_either_end`: the
        other end's) counted a repetition that ended after t_start, i.e. one a repetition from t_start overlaps."""
        return any(d is not detector and d.counted_until > t_start for d in self._live[detector.side])

    def settled(self, side: Side) -> bool:
        """Whether the side's resting end is known (one state machine left)."""
        return len(self._live[side]) == 1
