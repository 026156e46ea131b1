"""The exercise schema: what a therapist prescribes (exercises/<id>.yaml), and the Profile that bundles
it with the filter's tuning for it (kinescore.filter.tuning.TuningProfile, tuning_profiles/<id>.json).

Angles in the files are in degrees (people write them), times in seconds; code reading a profile
converts to radians itself. Reading files, overrides and error messages: kinescore.exercise.loading.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationInfo,
    field_validator,
    model_validator,
)

from kinescore.exercise.derived import ALL_DERIVED, EXERCISE_DERIVED
from kinescore.filter.tuning import Identifier, Provenance, TuningProfile
from kinescore.hints import suggest
from kinescore.model import ANGLE_NAMES, COORDINATE_NAMES, MODEL_VARIANTS

Side = Literal["left", "right", "both"]
SidesMode = Literal["both", "alternating", "left", "right"]

# Which sides' signals each mode needs.
SIDES_OF_MODE: dict[str, tuple[Side, ...]] = {
    "both": ("both",),
    "alternating": ("left", "right"),
    "left": ("left",),
    "right": ("right",),
}

PENDING_TUNING = "defaults pending tuning on scripted sessions"

_LUMBAR_EXTENSIONS = {name for names in MODEL_VARIANTS.values() for name in names}


class ProfileError(ValueError):
    """A profile that cannot be used: which file (and line), which field, and why."""

    def __init__(self, file: str, field: str, reason: str, line: int | None = None):
        self.file, self.field, self.reason, self.line = file, field, reason, line
        where = f"{file}:{line}" if line else file
        super().__init__(f"{where}: {field}: {reason}" if field else f"{where}: {reason}")


def _check_coordinate(name: str) -> str:
    """A coordinate of the model, or an angle derived from them (kinescore.model.derived)."""
    if name not in ANGLE_NAMES and name not in EXERCISE_DERIVED:
        known = (*ANGLE_NAMES, *EXERCISE_DERIVED)
        raise ValueError(f"'{name}' is not a coordinate of the model{suggest(name, known)}")
    return name


def _check_signed_coordinate(name: str) -> str:
    _check_coordinate(name.removeprefix("-"))
    return name


CoordinateName = Annotated[str, AfterValidator(_check_coordinate)]
# A coordinate name, optionally prefixed with '-' to use its opposite.
SignedCoordinate = Annotated[str, AfterValidator(_check_signed_coordinate)]

# Tags of the signal-term union; they show up in pydantic's error locations and are removed from messages.
TERM_TAGS = ("by_name", "by_combination")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


def _term_kind(value: Any) -> str:
    return TERM_TAGS[0] if isinstance(value, str) else TERM_TAGS[1]


class SignalSpec(_Strict):
    """A repetition signal: one coordinate, or a combination of several, oriented so that moving increases it.

    Each entry of `coordinates` is a coordinate name, '-name' for its opposite, or a nested combination.
    `combine` joins the (signed) entries; `sign` flips the result. Example: the mean knee flexion is
    `{coordinates: [knee_angle_r, knee_angle_l]}`; the higher of the two arm abductions is
    `{coordinates: [-arm_add_r, -arm_add_l], combine: max}`.
    """

    coordinates: list[
        Annotated[
            Annotated[SignedCoordinate, Tag("by_name")] | Annotated[SignalSpec, Tag("by_combination")],
            Discriminator(_term_kind),
        ]
    ] = Field(min_length=1)
    combine: Literal["mean", "sum", "max", "min"] = "mean"
    sign: Literal[1, -1] = 1
    # The signal's target excursion (degrees); by default the same combination of the joints' target ROMs.
    target_deg: float | None = Field(default=None, gt=0)

    def leaves(self) -> list[str]:
        """The coordinate names the signal reads."""
        names: list[str] = []
        for term in self.coordinates:
            names.extend([term.removeprefix("-")] if isinstance(term, str) else term.leaves())
        return names

    def target(self, target_rom: Mapping[str, float]) -> float | None:
        """The signal's target excursion in degrees, or None if a joint it uses has no target ROM."""
        if self.target_deg is not None:
            return self.target_deg
        parts: list[float] = []
        for term in self.coordinates:
            part = target_rom.get(term.removeprefix("-")) if isinstance(term, str) else term.target(target_rom)
            if part is None:
                return None
            parts.append(part)
        return {"mean": sum(parts) / len(parts), "sum": sum(parts), "max": max(parts), "min": min(parts)}[self.combine]


class Level(_Strict):
    """A threshold above the resting level: a fraction of the signal's target, or degrees."""

    fraction: float | None = Field(default=None, gt=0, le=1.5)
    deg: float | None = Field(default=None, gt=0)

    @model_validator(mode="after")
    def _exactly_one(self) -> Level:
        if (self.fraction is None) == (self.deg is None):
            raise ValueError("give exactly one of 'fraction' (of the target) or 'deg'")
        return self

    def degrees(self, target_deg: float) -> float:
        return self.deg if self.deg is not None else self.fraction * target_deg  # type: ignore[operator]


class RepetitionSpec(_Strict):
    """How repetitions are found in the signal: hysteresis above the resting level, durations, rest."""

    signals: dict[Side, SignalSpec]
    start: Level = Level(fraction=0.3)
    end: Level = Level(fraction=0.15)
    min_duration: float = Field(default=0.5, gt=0, description="s; shorter movements are not repetitions")
    refractory: float = Field(default=0.2, ge=0, description="s after a repetition before the next may start")
    rest_level_deg: float = Field(default=0.0, description="where the signal usually rests")
    rest_tolerance_deg: float = Field(default=20.0, gt=0, description="how far a person's rest may be from it")
    rest_time: float = Field(default=0.8, gt=0, description="s of stillness at rest before counting starts")
    noise_floor_deg: float = Field(default=4.0, ge=0, description="end level >= this, start level >= twice")
    rest_between_sides: bool = Field(
        default=True,
        description="alternating sides: after one side's repetition the other side must touch rest before it "
        "starts (a side lunge's push back bends the other knee); false: a person may turn from one side "
        "straight into the other (a torso rotation)",
    )
    rest_at_either_end: bool = Field(
        default=False, description="a person may rest at either end of the movement (sit-to-stand: seated or standing)"
    )


class Compensation(_Strict):
    """A movement that should not happen during the exercise, and what it costs when it does."""

    name: Identifier
    description: str = ""
    coordinate: CoordinateName
    direction: Literal["any", "positive", "negative"] = "any"
    threshold_deg: float = Field(gt=0)
    penalty: float = Field(ge=0, le=100, description="points taken off the score")
    limb: Literal["any", "moving", "still"] = Field(
        default="any",
        description="a one-side coordinate (_r/_l) judged only in repetitions of its own side (moving: the limb "
        "doing the repetition) or only in those of the other side (still: the limb that should stay); any: in "
        "every repetition",
    )
    measure: Literal["change", "level"] = Field(
        default="change",
        description="change: how far the coordinate moved from where it was at the repetition's start; level: "
        "how far it went beyond the person's own usual extreme (needs compensation_own_reps and a direction)",
    )

    @model_validator(mode="after")
    def _can_be_judged(self) -> Compensation:
        if self.limb != "any" and not self.coordinate.endswith(("_r", "_l")):
            raise ValueError(f"limb '{self.limb}' needs a one-side coordinate (_r or _l), not '{self.coordinate}'")
        if self.measure == "level" and self.direction == "any":
            raise ValueError("measure 'level' needs a direction (positive or negative)")
        return self


class ScoreWeights(_Strict):
    rom: float = Field(default=0.5, ge=0)
    tempo: float = Field(default=0.2, ge=0)
    symmetry: float = Field(default=0.2, ge=0)
    hold: float = Field(default=0.1, ge=0)


class Exercise(_Strict):
    """One movement as a therapist prescribes it (exercises/<id>.yaml). Angles in degrees, times in seconds."""

    id: Identifier
    name: str = Field(min_length=1)
    description: str = Field(min_length=1)
    sides: SidesMode
    joints_of_interest: list[CoordinateName] = Field(min_length=1)
    target_rom: dict[CoordinateName, Annotated[float, Field(gt=0, le=360)]] = {}
    tempo: float | None = Field(default=None, gt=0, description="target duration of one repetition (s)")
    tempo_tolerance: float = Field(default=0.25, ge=0, le=1)
    tempo_own_reps: int = Field(
        default=0,
        ge=0,
        description="> 0: once this many repetitions are counted, the tempo target is the median of their "
        "durations (the person's own tempo; `tempo` until then)",
    )
    compensation_own_reps: int = Field(
        default=0,
        ge=0,
        description="> 0: once this many repetitions are counted, a compensation is flagged when its "
        "excursion exceeds the median of theirs by its threshold (the person's own; from 0 until then)",
    )
    rom_own_reps: int = Field(
        default=0,
        ge=0,
        description="> 0: once this many repetitions of a side are counted, the ROM part compares a repetition's "
        "amplitude (its signal's rise) with the median of theirs (the person's own reach; the target ROMs until "
        "then)",
    )
    hold_time: float = Field(default=0.0, ge=0, description="s to hold the position reached (0: no hold)")
    reps: int = Field(default=10, gt=0, description="repetitions per set (per side when sides are alternating)")
    partial_fraction: float = Field(default=0.6, gt=0, le=1)
    repetition: RepetitionSpec
    compensations: list[Compensation] = []
    score_weights: ScoreWeights = ScoreWeights()
    tuning_profile: str | None = Field(default=None, description="tuning profile id or path; default: same id")

    @field_validator("repetition")
    @classmethod
    def _signals_fit(cls, repetition: RepetitionSpec, info: ValidationInfo) -> RepetitionSpec:
        sides = info.data.get("sides")
        target_rom = info.data.get("target_rom")
        if sides is None or target_rom is None:
            return repetition  # already reported
        for side in SIDES_OF_MODE[sides]:
            spec = repetition.signals.get(side)
            if spec is None:
                raise ValueError(f"signals.{side} is missing: sides '{sides}' needs signals for {SIDES_OF_MODE[sides]}")
            target = spec.target(target_rom)
            if target is None:
                missing = [c for c in spec.leaves() if c not in target_rom]
                raise ValueError(f"signals.{side}: give target_deg or a target_rom for {missing}")
            start, end = repetition.start.degrees(target), repetition.end.degrees(target)
            if not end < start:
                raise ValueError(f"end level ({end:.1f}°) must be below the start level ({start:.1f}°)")
        return repetition

    @model_validator(mode="after")
    def _level_needs_own(self) -> Exercise:
        levels = [c.name for c in self.compensations if c.measure == "level"]
        if levels and self.compensation_own_reps == 0:
            raise ValueError(
                f"compensations {levels} measure 'level' against the person's own: set compensation_own_reps"
            )
        return self

    def signal(self, side: Side) -> SignalSpec:
        return self.repetition.signals[side]

    def signal_target_deg(self, side: Side) -> float:
        target = self.signal(side).target(self.target_rom)
        assert target is not None  # checked by validation
        return target

    def coordinates_used(self) -> set[str]:
        used = set(self.joints_of_interest) | set(self.target_rom) | {c.coordinate for c in self.compensations}
        for side in SIDES_OF_MODE[self.sides]:
            used.update(self.signal(side).leaves())
        return used


def variant_coordinates(variant: str) -> tuple[str, ...]:
    """The coordinates of a model variant, and the angles derived from them (all an exercise may use)."""
    extensions = set(MODEL_VARIANTS[variant])
    own = tuple(c for c in COORDINATE_NAMES if c not in _LUMBAR_EXTENSIONS or c in extensions)
    derived = tuple(d for d, (sources, _) in ALL_DERIVED.items() if set(sources) <= set(own))
    return own + derived


def default_tuning(profile_id: str) -> TuningProfile:
    """Untuned defaults (the paper's R, the filter's σ²): what a new exercise gets until it is tuned."""
    provenance = Provenance(method="defaults", data="none", date=_dt.date(2026, 12, 13), notes=PENDING_TUNING)
    return TuningProfile(id=profile_id, provenance=provenance)


class Profile(_Strict):
    """One exercise bundled with the filter tuning used for it."""

    exercise: Exercise
    tuning: TuningProfile

    @property
    def id(self) -> str:
        return self.exercise.id

    @model_validator(mode="after")
    def _coordinates_in_model(self) -> Profile:
        missing = sorted(self.exercise.coordinates_used() - set(variant_coordinates(self.tuning.model_variant)))
        if missing:
            raise ValueError(
                f"exercise uses {missing}, which model variant '{self.tuning.model_variant}' does not have"
            )
        return self
