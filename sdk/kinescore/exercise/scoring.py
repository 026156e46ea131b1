"""Scoring one repetition against the exercise's targets: ROM, tempo, symmetry, hold, compensations.

Each part is a fraction in [0, 1] here and 0–100 in the `Score` people read. The total is the weighted mean
of the parts that apply (weights from the profile), minus the points of the compensations seen, in 0–100.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from kinescore.exercise.events import CompensationPenalty, Score, Side
from kinescore.exercise.profile import Compensation, Exercise

# A repetition whose duration is off the target tempo by a factor of (1 + tolerance) · 2 scores 0 on tempo.
_TEMPO_ZERO_FACTOR = 2.0
# Below this ROM (deg) on both sides a left/right pair says nothing about symmetry.
_SYMMETRY_MIN_ROM = 2.0


def targets_for_side(exercise: Exercise, side: Side) -> dict[str, float]:
    """The target ROMs that apply to a repetition of `side` (a right step is not judged on the left hip)."""
    other = {"left": "_r", "right": "_l"}.get(side)
    return {c: v for c, v in exercise.target_rom.items() if other is None or not c.endswith(other)}


def rom_part(rom: Mapping[str, float], targets: Mapping[str, float]) -> float | None:
    """Mean over the joints with a target of min(1, ROM / target); exceeding the target is not penalised."""
    parts = [min(1.0, max(0.0, rom[c]) / t) for c, t in targets.items() if c in rom]
    return float(np.mean(parts)) if parts else None


def tempo_part(duration: float, exercise: Exercise) -> float | None:
    """1 within the tempo tolerance, falling linearly in log-duration to 0 at a factor of 2 beyond it."""
    if exercise.tempo is None or duration <= 0:
        return None
    deviation = abs(math.log(duration / exercise.tempo))
    tolerance = math.log1p(exercise.tempo_tolerance)
    return max(0.0, min(1.0, 1.0 - (deviation - tolerance) / math.log(_TEMPO_ZERO_FACTOR)))


def ratio_symmetry(a: float, b: float) -> float | None:
    """1 − |a − b| / max(a, b): 1 when equal, 0 when one of them did not move."""
    a, b = abs(a), abs(b)
    if max(a, b) < _SYMMETRY_MIN_ROM:
        return None
    return 1.0 - abs(a - b) / max(a, b)


def bilateral_symmetry(rom: Mapping[str, float], exercise: Exercise) -> float | None:
    """Mean left/right symmetry over the right-and-left pairs among the joints of interest."""
    parts = []
    for name in exercise.joints_of_interest:
        if name.endswith("_r") and (twin := name[:-2] + "_l") in rom and name in rom:
            value = ratio_symmetry(rom[name], rom[twin])
            if value is not None:
                parts.append(value)
    return float(np.mean(parts)) if parts else None


def coordinate_side(name: str) -> Side | None:
    """The limb a one-side coordinate belongs to (`_r`: right, `_l`: left), else None."""
    return "right" if name.endswith("_r") else ("left" if name.endswith("_l") else None)


def judged_in(compensation: Compensation, side: Side) -> bool:
    """Whether a compensation is judged in a repetition of `side`: `limb: moving` only where its coordinate is
    the side's own limb, `still` only where it is the other limb's (a scaption's raised elbow is not the
    hanging one's: on UI-PRMD the CEKF reads the raised elbow bending 12-38 deg where the Vicon says 2-9, in
    correct and incorrect raises alike); a repetition of both sides judges every compensation."""
    limb = coordinate_side(compensation.coordinate)
    if compensation.limb == "any" or side == "both" or limb is None:
        return True
    return (limb == side) == (compensation.limb == "moving")


def excursion(compensation: Compensation, change: np.ndarray | float) -> float:
    """How far a compensation's coordinate went the way it must not (deg; 0 if it did not): the largest
    departure in the compensation's direction of `change`, one value or a series from the repetition's start."""
    if type(change) is float:  # one value, every frame of a live repetition (feedback): numpy's max as a float
        departure = (
            change
            if compensation.direction == "positive"
            else (-change if compensation.direction == "negative" else abs(change))
        )
        return departure if departure > 0.0 or departure != departure else 0.0  # NaN stays NaN, -0.0 is 0.0
    change = np.asarray(change, dtype=float)
    if compensation.direction == "positive":
        return float(np.max(change, initial=0.0))
    if compensation.direction == "negative":
        return float(np.max(-change, initial=0.0))
    return float(np.max(np.abs(change), initial=0.0))


def level(compensation: Compensation, values: np.ndarray | float) -> float:
    """A `measure: level` compensation's extreme (deg, signed the compensation's way: the highest value for
    'positive', minus the lowest for 'negative'), of one value or a series; the person's own usual one
    (`compensation_own_reps`) is what it is judged against."""
    sign = 1.0 if compensation.direction == "positive" else -1.0
    if type(values) is float:
        return sign * values
    return float(np.max(sign * np.asarray(values, dtype=float)))


def departure(compensation: Compensation, now_deg: float, start_deg: float) -> float:
    """The live value (one frame) a compensation's allowance is compared with: its excursion from the
    repetition's start, or its level."""
    if compensation.measure == "level":
        return level(compensation, now_deg)
    return excursion(compensation, now_deg - start_deg)


def compensation_excursions(
    exercise: Exercise, series_deg: Mapping[str, np.ndarray], reference_deg: Mapping[str, float], side: Side = "both"
) -> dict[str, float]:
    """Per compensation judged in a repetition of `side` (`judged_in`): how far its coordinate left its value
    at the start of the repetition (deg), or its level (`level`) for `measure: level`."""
    out = {}
    for c in exercise.compensations:
        if not judged_in(c, side):
            continue
        series = np.asarray(series_deg[c.coordinate])
        value = level(c, series) if c.measure == "level" else excursion(c, series - reference_deg[c.coordinate])
        out[c.name] = round(value, 2)
    return out


def compensation_allowance(exercise: Exercise, baseline: Mapping[str, float] | None = None) -> dict[str, float]:
    """Per compensation, how far its excursion may go before it is flagged (deg, by name): its threshold, or,
    with `baseline` (the person's own usual excursion by name), its threshold beyond that; a compensation the
    baseline has not got yet is not judged, nor a `measure: level` one without a baseline."""
    if baseline is None:
        return {c.name: c.threshold_deg for c in exercise.compensations if c.measure == "change"}
    return {c.name: c.threshold_deg + baseline[c.name] for c in exercise.compensations if c.name in baseline}


def compensation_penalties(
    exercise: Exercise, excursions: Mapping[str, float], allowance: Mapping[str, float] | None = None
) -> list[CompensationPenalty]:
    """The compensations whose excursion went beyond their allowance (`compensation_allowance`; the
    thresholds alone by default), among those judged (in `excursions` and in the allowance). A level's is
    reported as how far it went beyond the person's own usual level, against its threshold."""
    allowed = compensation_allowance(exercise) if allowance is None else allowance
    penalties = []
    for compensation in exercise.compensations:
        name = compensation.name
        if name not in excursions or name not in allowed:
            continue
        went = excursions[name]
        if went > allowed[name]:
            shown, limit = went, allowed[name]
            if compensation.measure == "level":
                shown, limit = went - (allowed[name] - compensation.threshold_deg), compensation.threshold_deg
            penalties.append(
                CompensationPenalty(
                    name=name,
                    coordinate=compensation.coordinate,
                    excursion=round(shown, 2),
                    threshold=round(limit, 2),
                    points=compensation.penalty,
                )
            )
    return penalties


def score_repetition(
    exercise: Exercise,
    side: Side,
    rom: Mapping[str, float],
    duration: float,
    held: float,
    symmetry: float | None,
    penalties: list[CompensationPenalty],
    amplitude: float,
    own_amplitude: float | None = None,
) -> Score:
    """Combine the parts into the repetition's score (0–100).

    The ROM part uses the joints' target ROMs; an exercise without any (arm_raise: front or side) is judged
    on the signal's amplitude (deg) against the signal's target instead, and one judged against the
    person's own reach (`rom_own_reps`) on the amplitude against `own_amplitude`, the median of their
    first repetitions' (deg), once there is one."""
    weights = exercise.score_weights
    if own_amplitude is not None and own_amplitude > 0:
        rom_score: float | None = min(1.0, max(0.0, amplitude) / own_amplitude)
    else:
        rom_score = rom_part(rom, targets_for_side(exercise, side))
    if rom_score is None:
        rom_score = min(1.0, max(0.0, amplitude) / exercise.signal_target_deg(side))
    parts = {
        "rom": rom_score,
        "tempo": tempo_part(duration, exercise),
        "symmetry": symmetry,
        "hold": min(1.0, held / exercise.hold_time) if exercise.hold_time > 0 else None,
    }
    weighted = [(getattr(weights, name), value) for name, value in parts.items() if value is not None]
    total_weight = sum(w for w, _ in weighted)
    base = 100.0 * sum(w * v for w, v in weighted) / total_weight if total_weight > 0 else 100.0
    total = max(0.0, min(100.0, base - sum(p.points for p in penalties)))

    def percent(value: float | None) -> float | None:
        return None if value is None else round(100.0 * value, 1)

    return Score(
        total=round(total, 1),
        rom=percent(parts["rom"]),
        tempo=percent(parts["tempo"]),
        symmetry=percent(parts["symmetry"]),
        hold=percent(parts["hold"]),
        penalties=penalties,
    )
