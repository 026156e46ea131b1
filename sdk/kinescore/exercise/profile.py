"""Exercise profiles: what a therapist prescribes (exercises/<id>.yaml) bundled with how the filter is tuned
for it (tuning_profiles/<id>.json), validated with pydantic and customisable without code.

`load_profile("deep_squat", ["target_rom.knee_angle_r=90", "reps=12"])` or a small YAML file
`{base: deep_squat, set: {reps: 12}}` yields a new validated `Profile`. Any problem in a profile is reported
as ONE `ProfileError` naming the file (and line when known), the field as a dotted path and the reason.

Angles in the files are in degrees (people write them), times in seconds; code reading a profile converts
to radians itself.
"""

from __future__ import annotations

import copy
import datetime as _dt
import difflib
import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from kinescore.exercise.derived import ALL_DERIVED, EXERCISE_DERIVED
from kinescore.filter.tuning import DEFAULT_SIGMA2, PAPER_R_CAMERA_XYZ, SIGMA2_GROUPS, FilterTuning
from kinescore.model import ANGLE_NAMES, COORDINATE_NAMES, DEFAULT_VARIANT, MODEL_VARIANTS
from kinescore.resources import exercises_dir, tuning_profiles_dir
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

Side = Literal["left", "right", "both"]
SidesMode = Literal["both", "alternating", "left", "right"]

# Which sides' signals each mode needs.
SIDES_OF_MODE: dict[str, tuple[Side, ...]] = {
    "both": ("both",),
    "alternating": ("left", "right"),
    "left": ("left",),
    "right": ("right",),
}

# The paper's 11 groups of Q (left and right share a group) and the coordinates each one covers: the
# filter's groups, under the paper's word "trunk" for the filter's "lumbar" group.
_FILTER_GROUP = {"trunk": "lumbar"}
_PROFILE_GROUP = {v: k for k, v in _FILTER_GROUP.items()}


def filter_group_name(group: str) -> str:
    """A σ² group of a tuning profile under the filter's name for it (kinescore.filter.SIGMA2_GROUPS)."""
    return _FILTER_GROUP.get(group, group)


Q_GROUPS: dict[str, tuple[str, ...]] = {
    _PROFILE_GROUP.get(group, group): names for group, names in SIGMA2_GROUPS.items()
}


def _q_default(group: str) -> float:
    return DEFAULT_SIGMA2[filter_group_name(group)]


# The paper's §3.4 measurement noise (Kinect v2 minus reference joint centres), per camera axis (m²).
PAPER_R_VARIANCE_M2 = dict(zip("xyz", PAPER_R_CAMERA_XYZ, strict=True))
PENDING_TUNING = "defaults pending tuning on scripted sessions"

_LUMBAR_EXTENSIONS = {name for names in MODEL_VARIANTS.values() for name in names}


class ProfileError(ValueError):
    """A profile that cannot be used: which file (and line), which field, and why."""

    def __init__(self, file: str, field: str, reason: str, line: int | None = None):
        self.file, self.field, self.reason, self.line = file, field, reason, line
        where = f"{file}:{line}" if line else file
        super().__init__(f"{where}: {field}: {reason}" if field else f"{where}: {reason}")


def suggest(name: str, choices: Iterable[str]) -> str:
    """' (did you mean 'x'?)' for a likely typo of one of the choices, else ''."""
    close = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _check_coordinate(name: str) -> str:
    """A coordinate of the model, or an angle derived from them (kinescore.model.derived)."""
    if name not in ANGLE_NAMES and name not in EXERCISE_DERIVED:
        known = (*ANGLE_NAMES, *EXERCISE_DERIVED)
        raise ValueError(f"'{name}' is not a coordinate of the model{suggest(name, known)}")
    return name


def _check_signed_coordinate(name: str) -> str:
    _check_coordinate(name.removeprefix("-"))
    return name


def _check_joint_centre(name: str) -> str:
    if name not in MODEL_JOINT_CENTRES:
        raise ValueError(f"'{name}' is not one of the model's joint centres{suggest(name, MODEL_JOINT_CENTRES)}")
    return name


CoordinateName = Annotated[str, AfterValidator(_check_coordinate)]
# A coordinate name, optionally prefixed with '-' to use its opposite.
SignedCoordinate = Annotated[str, AfterValidator(_check_signed_coordinate)]
JointCentreName = Annotated[str, AfterValidator(_check_joint_centre)]
Identifier = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$", max_length=64)]

# Tags of the signal-term union; they show up in pydantic's error locations and are removed from messages.
_TERM_TAGS = ("by_name", "by_combination")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


def _term_kind(value: Any) -> str:
    return _TERM_TAGS[0] if isinstance(value, str) else _TERM_TAGS[1]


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
    rest_at_either_end: bool = Field(
        default=False, description="the person may rest at the far end too (sit-to-stand: seated or standing)"
    )


class Compensation(_Strict):
    """A movement that should not happen during the exercise, and what it costs when it does."""

    name: Identifier
    description: str = ""
    coordinate: CoordinateName
    direction: Literal["any", "positive", "negative"] = "any"
    threshold_deg: float = Field(gt=0)
    penalty: float = Field(ge=0, le=100, description="points taken off the score")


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
    hold_time: float = Field(default=0.0, ge=0, description="s to hold the position reached (0: no hold)")
    reps: int = Field(default=10, gt=0, description="repetitions per set (per side when sides alternate)")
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


class QSigma2(_Strict):
    """Process-noise factors σ² of the paper's 11 groups (eq. 6), in (rad/s³)² ((m/s³)² for the pelvis
    translation); left and right share a group. Defaults: the filter's."""

    hip_flexion: float = Field(default=_q_default("hip_flexion"), gt=0)
    hip_adduction: float = Field(default=_q_default("hip_adduction"), gt=0)
    hip_rotation: float = Field(default=_q_default("hip_rotation"), gt=0)
    knee: float = Field(default=_q_default("knee"), gt=0)
    shoulder_flexion: float = Field(default=_q_default("shoulder_flexion"), gt=0)
    shoulder_adduction: float = Field(default=_q_default("shoulder_adduction"), gt=0)
    shoulder_rotation: float = Field(default=_q_default("shoulder_rotation"), gt=0)
    elbow: float = Field(default=_q_default("elbow"), gt=0)
    pelvis_orientation: float = Field(default=_q_default("pelvis_orientation"), gt=0)
    pelvis_translation: float = Field(default=_q_default("pelvis_translation"), gt=0)
    trunk: float = Field(default=_q_default("trunk"), gt=0)

    def by_coordinate(self) -> dict[str, float]:
        return {name: getattr(self, group) for group, names in Q_GROUPS.items() for name in names}

    def filter_groups(self) -> dict[str, float]:
        """σ² under the filter's group names (kinescore.filter.SIGMA2_GROUPS)."""
        return {filter_group_name(group): value for group, value in self.model_dump().items()}

    @classmethod
    def from_filter_groups(cls, sigma2: dict[str, float]) -> QSigma2:
        """σ² given under the filter's group names."""
        return cls.model_validate({_PROFILE_GROUP.get(group, group): value for group, value in sigma2.items()})


class AxisValues(_Strict):
    x: float
    y: float
    z: float


class PositiveAxisValues(_Strict):
    x: float = Field(gt=0)
    y: float = Field(gt=0)
    z: float = Field(gt=0)


class MeasurementNoise(_Strict):
    """R: joint-centre noise variances (m²) per axis, optionally per joint centre, and an optional bias (m)."""

    frame: Literal["camera", "model"] = Field(default="camera", description="axes the values refer to")
    variance: PositiveAxisValues = PositiveAxisValues(**PAPER_R_VARIANCE_M2)
    per_joint: dict[JointCentreName, tuple[float, float, float]] | None = None
    bias: AxisValues | None = None

    @field_validator("per_joint")
    @classmethod
    def _all_joints_positive(
        cls, table: dict[str, tuple[float, float, float]] | None
    ) -> dict[str, tuple[float, float, float]] | None:
        if table is None:
            return None
        missing = [name for name in MODEL_JOINT_CENTRES if name not in table]
        if missing:
            raise ValueError(f"needs all {len(MODEL_JOINT_CENTRES)} joint centres; missing {missing}")
        for name, variances in table.items():
            if not all(v > 0 for v in variances):
                raise ValueError(f"{name}: variances must be positive, got {list(variances)}")
        return table


class Provenance(_Strict):
    method: str
    data: str
    date: _dt.date
    notes: str = ""


_FILTER_DEFAULTS = FilterTuning.model_fields


class TuningProfile(_Strict):
    """The filter's tuning for one exercise (tuning_profiles/<id>.json). Angles in degrees."""

    id: Identifier
    model_variant: str = DEFAULT_VARIANT
    q_sigma2: QSigma2 = QSigma2()
    r: MeasurementNoise = MeasurementNoise()
    inferred_joint_factor: float = Field(
        default=FilterTuning.model_fields["inferred_factor"].default, ge=1, description="R inflation, INFERRED joints"
    )
    joint_limits: dict[CoordinateName, tuple[float, float]] = Field(default={}, description="degrees")
    length_bounds_fraction: float = Field(default=0.2, gt=0, lt=1)
    # What a physical model knows that the camera does not (docs/filter.md, "Real Kinect legs"); the
    # names are the filter's own (FilterTuning), so the values pass through unchanged.
    robust_joint_threshold: float = Field(default=_FILTER_DEFAULTS["robust_joint_threshold"].default, ge=0)
    length_learning_s: float | None = Field(default=_FILTER_DEFAULTS["length_learning_s"].default, gt=0)
    length_settled_sd_m: float = Field(default=_FILTER_DEFAULTS["length_settled_sd_m"].default, gt=0)
    foot_contact: list[Literal["right", "left"]] = Field(default=[], description="feet planted during the exercise")
    contact_sd_m: float = Field(default=_FILTER_DEFAULTS["contact_sd_m"].default, gt=0)
    shoulder: Literal["euler", "exp"] = Field(
        default=_FILTER_DEFAULTS["shoulder"].default, description="the filter's shoulder chart (docs/filter.md)"
    )
    provenance: Provenance

    @field_validator("model_variant")
    @classmethod
    def _known_variant(cls, variant: str) -> str:
        if variant not in MODEL_VARIANTS:
            raise ValueError(f"unknown model variant '{variant}'{suggest(variant, MODEL_VARIANTS)}")
        return variant

    @field_validator("joint_limits")
    @classmethod
    def _ordered_limits(cls, limits: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        for name, (lower, upper) in limits.items():
            if name in ALL_DERIVED:
                raise ValueError(f"{name} is a derived angle: limit the coordinates it comes from instead")
            if not lower < upper:
                raise ValueError(f"{name}: lower limit {lower} must be below the upper limit {upper}")
        return limits

    def coordinates(self) -> tuple[str, ...]:
        """The coordinates of the model variant this tuning is for, and the angles derived from them."""
        extensions = set(MODEL_VARIANTS[self.model_variant])
        own = tuple(c for c in COORDINATE_NAMES if c not in _LUMBAR_EXTENSIONS or c in extensions)
        derived = tuple(d for d, (sources, _) in ALL_DERIVED.items() if set(sources) <= set(own))
        return own + derived


def default_tuning(profile_id: str) -> TuningProfile:
    """Untuned defaults (the paper's R, unit-ish Q): what a new exercise gets until it is tuned."""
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
        available = set(self.tuning.coordinates())
        missing = sorted(self.exercise.coordinates_used() - available)
        if missing:
            raise ValueError(
                f"exercise uses {missing}, which model variant '{self.tuning.model_variant}' does not have"
            )
        return self


# ---------------------------------------------------------------------------------------------- loading


@dataclass
class _Source:
    """Where some values came from, to name it in an error."""

    name: str
    lines: dict[tuple, int] = field(default_factory=dict)  # data path -> line

    def line_of(self, path: tuple) -> int | None:
        for n in range(len(path), -1, -1):
            if path[:n] in self.lines:
                return self.lines[path[:n]]
        return None


@dataclass
class _Draft:
    """A profile's raw data before validation, with the origin of every override."""

    exercise: dict
    exercise_source: _Source
    tuning: dict
    tuning_source: _Source
    overrides: dict[tuple, tuple[_Source, int | None]] = field(default_factory=dict)  # path -> (source, line)
    base_id: str = ""


def builtin_ids() -> list[str]:
    """The ids of the built-in profiles."""
    return sorted(p.stem for p in exercises_dir().glob("*.yaml"))


def _line_map(text: str) -> dict[tuple, int]:
    """Data path -> 1-based line of each mapping key / sequence item in a YAML (or JSON) text."""
    lines: dict[tuple, int] = {}

    def walk(node: yaml.Node, path: tuple) -> None:
        lines.setdefault(path, node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                lines[path + (key.value,)] = key.start_mark.line + 1
                walk(value, path + (key.value,))
        elif isinstance(node, yaml.SequenceNode):
            for index, item in enumerate(node.value):
                walk(item, path + (index,))

    try:
        root = yaml.compose(text)
    except yaml.YAMLError:
        return lines
    if root is not None:
        walk(root, ())
    return lines


# Parsed files by (path, mtime, size): a live service creates a session per control request, and parsing
# the exercise's YAML twice (values, then lines) was ~10 ms of it, holding the GIL the frames need.
_PARSED: dict[tuple[str, int, int], tuple[dict, _Source]] = {}
_PARSED_KEPT = 64


def _read_mapping(path: Path) -> tuple[dict, _Source]:
    """A YAML or JSON file's top-level mapping (a fresh copy: drafts are edited in place), or a
    ProfileError naming the file and line."""
    try:
        stat = path.stat()
    except OSError as exc:
        raise ProfileError(str(path), "", f"cannot read: {exc.strerror or exc}") from None
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    if key not in _PARSED:
        if len(_PARSED) >= _PARSED_KEPT:
            _PARSED.clear()
        _PARSED[key] = _parse_mapping(path)
    data, source = _PARSED[key]
    return copy.deepcopy(data), source


def _parse_mapping(path: Path) -> tuple[dict, _Source]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ProfileError(str(path), "", f"cannot read: {exc.strerror or exc}") from None
    try:
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except json.JSONDecodeError as exc:
        raise ProfileError(str(path), "", f"not valid JSON: {exc.msg}", exc.lineno) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        reason = f"not valid YAML: {getattr(exc, 'problem', None) or exc}"
        raise ProfileError(str(path), "", reason, mark.line + 1 if mark else None) from None
    if not isinstance(data, dict):
        raise ProfileError(str(path), "", f"expected a mapping of fields, got {type(data).__name__}")
    return data, _Source(str(path), _line_map(text))


def _resolve(reference: str, relative_to: Path | None, kind: str) -> Path:
    """A built-in id or a file path (relative to `relative_to`) -> the file."""
    folder, suffix = (exercises_dir(), ".yaml") if kind == "exercise" else (tuning_profiles_dir(), ".json")
    if "/" not in reference and "\\" not in reference and not reference.endswith((".yaml", ".yml", ".json")):
        builtin = folder / f"{reference}{suffix}"
        if builtin.is_file():
            return builtin
        known = sorted(p.stem for p in folder.glob(f"*{suffix}"))
        raise ProfileError(reference, "", f"no built-in {kind} profile of that name{suggest(reference, known)}")
    path = Path(reference)
    if relative_to is not None and not path.is_absolute():
        path = relative_to / path
    if not path.is_file():
        raise ProfileError(str(path), "", "no such file")
    return path


def _set_path(data: dict, path: tuple, value: Any, where: str) -> tuple:
    """Set data[path] = value, creating mappings; list items are addressed by index or by their `name`.

    Returns the path with list items as indices (as pydantic reports locations)."""
    node: Any = data
    resolved: list = []
    for depth, part in enumerate(path):
        last = depth == len(path) - 1
        if isinstance(node, list):
            index = _list_index(node, part, path[: depth + 1], where)
            resolved.append(index)
            if last:
                node[index] = value
            else:
                node = node[index]
            continue
        if not isinstance(node, dict):
            dotted = ".".join(map(str, path[:depth]))
            raise ProfileError(where, dotted, f"is a single value, it has no field '{part}'")
        resolved.append(part)
        if last:
            node[part] = value
        else:
            if not isinstance(node.get(part), dict | list):
                node[part] = {}
            node = node[part]
    return tuple(resolved)


def _list_index(items: list, part: Any, path: tuple, where: str) -> int:
    if isinstance(part, int) or (isinstance(part, str) and part.isdigit()):
        index = int(part)
        if not 0 <= index < len(items):
            raise ProfileError(where, ".".join(map(str, path)), f"there are only {len(items)} entries")
        return index
    names = [item.get("name") for item in items if isinstance(item, dict)]
    if part in names:
        return names.index(part)
    dotted = ".".join(map(str, path))
    raise ProfileError(where, dotted, f"no entry named '{part}'{suggest(str(part), [n for n in names if n])}")


def _split_key(key: str) -> tuple:
    return tuple(key.split("."))


def _apply(draft: _Draft, path: tuple, value: Any, source: _Source, line: int | None) -> None:
    """Apply one override; paths under 'tuning' go to the tuning profile, the others to the exercise."""
    if path and path[0] == "tuning":
        target, rest, prefix = draft.tuning, path[1:], ("tuning",)
    else:
        target, rest, prefix = draft.exercise, path, ()
    if not rest:
        raise ProfileError(source.name, "tuning", "name a field of the tuning profile, e.g. tuning.q_sigma2.knee", line)
    resolved = _set_path(target, rest, value, source.name)
    draft.overrides[prefix + resolved] = (source, line)


def _apply_mapping(draft: _Draft, data: Mapping, source: _Source) -> None:
    """Apply an override file's content: its `set:` dotted keys and any nested fields (nested merge)."""
    for key, value in data.items():
        if key == "base":
            continue
        if key == "set":
            if not isinstance(value, dict):
                raise ProfileError(source.name, "set", "expected a mapping of field: value", source.line_of(("set",)))
            for dotted, item in value.items():
                _apply(draft, _split_key(str(dotted)), item, source, source.line_of(("set", dotted)))
        else:
            _merge(draft, (key,), value, source)


def _merge(draft: _Draft, path: tuple, value: Any, source: _Source) -> None:
    if isinstance(value, dict) and value:
        for key, item in value.items():
            _merge(draft, path + (key,), item, source)
    else:
        _apply(draft, path, value, source, source.line_of(path))


def _draft(reference: str, relative_to: Path | None = None, seen: tuple[Path, ...] = ()) -> _Draft:
    path = _resolve(reference, relative_to, "exercise")
    if path.resolve() in seen:
        raise ProfileError(str(path), "base", "profiles name each other as base in a loop")
    data, source = _read_mapping(path)
    if "base" in data:
        base = data["base"]
        if not isinstance(base, str):
            raise ProfileError(str(path), "base", "expected a profile id or file name", source.line_of(("base",)))
        draft = _draft(base, path.parent, seen + (path.resolve(),))
        _apply_mapping(draft, data, source)
        return draft
    tuning_ref = data.get("tuning_profile") or data.get("id")
    if isinstance(tuning_ref, str) and tuning_ref:
        try:
            tuning_path = _resolve(tuning_ref, path.parent, "tuning")
        except ProfileError:
            if data.get("tuning_profile"):
                raise
            tuning_path = None
    else:
        tuning_path = None
    if tuning_path is None:
        tuning = default_tuning(str(data.get("id") or "custom")).model_dump(mode="json")
        tuning_source = _Source(f"default tuning for {path}")
    else:
        tuning, tuning_source = _read_mapping(tuning_path)
    return _Draft(data, source, tuning, tuning_source, base_id=str(data.get("id", path.stem)))


def _parse_assignment(text: str) -> tuple[tuple, Any]:
    where = f"--set {text}"
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ProfileError(where, "", "expected FIELD=VALUE, e.g. target_rom.knee_angle_r=90")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        value = raw
    return _split_key(key.strip()), value


def load_profile(
    id_or_path: str | Path, overrides: Iterable[str] = (), override_file: str | Path | None = None
) -> Profile:
    """A validated profile from a built-in id or a file, with `FIELD=VALUE` overrides and an override file.

    The file may be a full exercise definition or an override file `{base: ID, set: {FIELD: VALUE}, ...}`
    (nested fields merge too). Overrides apply in order: the file's, `override_file`'s, then `overrides`.
    Raises ProfileError (a ValueError) naming the file, the field and the reason.
    """
    draft = _draft(str(id_or_path))
    if override_file is not None:
        data, source = _read_mapping(Path(override_file))
        base = data.get("base")
        if base is not None and base != draft.base_id and base != str(id_or_path):
            reason = f"is '{base}' but the profile being customised is '{draft.base_id}'"
            raise ProfileError(source.name, "base", reason, source.line_of(("base",)))
        _apply_mapping(draft, data, source)
    for text in overrides:
        path, value = _parse_assignment(text)
        _apply(draft, path, value, _Source(f"--set {text}"), None)
    return _validate(draft)


def _validate(draft: _Draft) -> Profile:
    try:
        exercise = Exercise.model_validate(draft.exercise)
    except ValidationError as exc:
        raise _profile_error(exc, draft, draft.exercise_source, ()) from None
    if draft.tuning.get("id") is None:
        draft.tuning["id"] = exercise.id
    try:
        tuning = TuningProfile.model_validate(draft.tuning)
    except ValidationError as exc:
        raise _profile_error(exc, draft, draft.tuning_source, ("tuning",)) from None
    try:
        return Profile(exercise=exercise, tuning=tuning)
    except ValidationError as exc:
        # The exercise and its tuning disagree: blame the model variant where it was chosen.
        path = ("tuning", "model_variant")
        source, line = draft.overrides.get(path, (draft.tuning_source, draft.tuning_source.line_of(path[1:])))
        raise ProfileError(source.name, ".".join(path), _reason(exc.errors()[0]), line) from None


_ALL_FIELDS = sorted(
    {
        name
        for model in (SignalSpec, Level, RepetitionSpec, Compensation, ScoreWeights, Exercise)
        + (QSigma2, MeasurementNoise, Provenance, TuningProfile, PositiveAxisValues)
        for name in model.model_fields
    }
)


def _location(loc: tuple) -> tuple:
    """pydantic's location without union tags and dict-key markers."""
    parts: list = []
    for part in loc:
        if part in _TERM_TAGS or part == "[key]":
            continue
        parts.append(part)
    return tuple(parts)


def _reason(error: Mapping) -> str:
    message = str(error["msg"]).removeprefix("Value error, ").removeprefix("Assertion failed, ")
    if error["type"] == "extra_forbidden":
        name = str(error["loc"][-1]) if error["loc"] else ""
        return f"unknown field{suggest(name, _ALL_FIELDS)}"
    if error["type"] == "missing":
        return "is required but missing"
    value = error.get("input")
    if error["type"] != "value_error" and isinstance(value, str | int | float | bool):
        message += f" (got {value!r})"
    return message


def _profile_error(exc: ValidationError, draft: _Draft, base_source: _Source, prefix: tuple) -> ProfileError:
    errors = exc.errors()
    first = errors[0]
    loc = _location(tuple(first["loc"]))
    full = prefix + loc
    source, line = base_source, base_source.line_of(loc)
    for n in range(len(full), 0, -1):
        if full[:n] in draft.overrides:
            source, line = draft.overrides[full[:n]]
            break
    reason = _reason(first)
    if len(errors) > 1:
        reason += f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})"
    return ProfileError(source.name, ".".join(map(str, full)), reason, line)


def load_exercise_file(path: str | Path) -> Exercise:
    """Validate one exercise definition file on its own (no tuning)."""
    data, source = _read_mapping(Path(path))
    draft = _Draft(data, source, {}, _Source(""))
    try:
        return Exercise.model_validate(data)
    except ValidationError as exc:
        raise _profile_error(exc, draft, source, ()) from None


def load_tuning_file(path: str | Path) -> TuningProfile:
    """Validate one tuning profile file on its own."""
    data, source = _read_mapping(Path(path))
    draft = _Draft({}, _Source(""), data, source)
    try:
        return TuningProfile.model_validate(data)
    except ValidationError as exc:
        raise _profile_error(exc, draft, source, ()) from None
