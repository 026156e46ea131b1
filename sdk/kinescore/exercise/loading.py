"""Reading profiles: exercise YAML + tuning JSON files, overrides, and one clear error for any problem.

`load_profile("deep_squat", {"target_rom.knee_angle_r": 90, "reps": 12})` or a small YAML file
`{base: deep_squat, set: {reps: 12}}` yields a new validated `Profile`. Overrides are data (dotted path
-> value); `--set FIELD=VALUE` text becomes that mapping at the command line (`parse_assignments`).
Any problem in a profile is reported as ONE `ProfileError` naming the file (and line when known), the
field as a dotted path (as the file spells it) and the reason. Tuning files of schema 1 are upgraded
where they are read (kinescore.filter.tuning_upgrade), with a FutureWarning.
"""

from __future__ import annotations

import copy
import json
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from kinescore.exercise.overrides import DataPath, Overrides, override_path, set_path
from kinescore.exercise.schema import (
    TERM_TAGS,
    Compensation,
    Exercise,
    Level,
    Profile,
    ProfileError,
    RepetitionSpec,
    ScoreWeights,
    SignalSpec,
    default_tuning,
)
from kinescore.filter.tuning import (
    AxisValues,
    FilterTuning,
    MeasurementNoise,
    Provenance,
    TuningProfile,
)
from kinescore.filter.tuning_upgrade import renamed, schema_of, upgrade
from kinescore.hints import suggest
from kinescore.resources import exercises_dir, tuning_profiles_dir


@dataclass
class _Source:
    """Where some values came from, to name it in an error."""

    name: str
    lines: dict[DataPath, int] = field(default_factory=dict)  # data path -> line
    # Paths the content was upgraded to -> the path as the file wrote it (a schema 1 tuning file).
    written: dict[DataPath, DataPath] = field(default_factory=dict)

    def as_written(self, path: DataPath) -> DataPath:
        return renamed(path, self.written)

    def line_of(self, path: DataPath) -> int | None:
        path = self.as_written(path)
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
    overrides: dict[DataPath, tuple[_Source, int | None]] = field(default_factory=dict)  # path -> (source, line)
    base_id: str = ""


def builtin_ids() -> list[str]:
    """The ids of the built-in profiles."""
    return sorted(p.stem for p in exercises_dir().glob("*.yaml"))


# ------------------------------------------------------------------------------------------- files


def _line_map(text: str) -> dict[DataPath, int]:
    """Data path -> 1-based line of each mapping key / sequence item in a YAML (or JSON) text."""
    lines: dict[DataPath, int] = {}

    def walk(node: yaml.Node, path: DataPath) -> None:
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


def _read_tuning(path: Path) -> tuple[dict, _Source]:
    """A tuning file's content in the current schema (schema 1 upgraded, with a warning)."""
    data, source = _read_mapping(path)
    if schema_of(data) != 1:
        return data, source
    warnings.warn(
        f"{path}: a tuning profile of schema 1 (no schema_version; R along the camera axes, old field names), "
        "read as schema 2; `kinescore profiles upgrade FILE` rewrites it (docs/exercises.md, 'Tuning profiles')",
        FutureWarning,
        stacklevel=2,
    )
    data, written = upgrade(data)
    return data, _Source(source.name, source.lines, written)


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


# ---------------------------------------------------------------------------------------- drafts


def _apply(draft: _Draft, path: DataPath, value: Any, source: _Source, line: int | None) -> None:
    """Apply one override; paths under 'tuning' go to the tuning profile (schema 1 names upgraded), the
    others to the exercise."""
    prefix: DataPath = ("tuning",) if path and path[0] == "tuning" else ()
    if prefix:
        target, rest = draft.tuning, renamed(path[1:])
    else:
        target, rest = draft.exercise, path
    if not rest:
        raise ProfileError(source.name, "tuning", "name a field of the tuning profile, e.g. tuning.sigma2.knee", line)
    resolved = set_path(target, rest, value, source.name)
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
                line = source.line_of(("set", dotted))
                _apply(draft, override_path(str(dotted), source.name), item, source, line)
        else:
            _merge(draft, (key,), value, source)


def _merge(draft: _Draft, path: DataPath, value: Any, source: _Source) -> None:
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
    tuning_path = None
    if isinstance(tuning_ref, str) and tuning_ref:
        try:
            tuning_path = _resolve(tuning_ref, path.parent, "tuning")
        except ProfileError:
            if data.get("tuning_profile"):
                raise
    if tuning_path is None:
        tuning = default_tuning(str(data.get("id") or "custom")).to_json()
        tuning_source = _Source(f"default tuning for {path}")
    else:
        tuning, tuning_source = _read_tuning(tuning_path)
    return _Draft(data, source, tuning, tuning_source, base_id=str(data.get("id", path.stem)))


def _as_text(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value)


def load_profile(
    id_or_path: str | Path, overrides: Overrides | None = None, override_file: str | Path | None = None
) -> Profile:
    """A validated profile from a built-in id or a file, with overrides and an override file.

    The file may be a full exercise definition or an override file `{base: ID, set: {FIELD: VALUE}, ...}`
    (nested fields merge too). Overrides apply in order: the file's, `override_file`'s, then `overrides`
    ({dotted path: value}; `parse_assignments` reads FIELD=VALUE text). Raises ProfileError (a
    ValueError) naming the file, the field and the reason.
    """
    if overrides is not None and not isinstance(overrides, Mapping):
        raise TypeError(
            f"overrides are a mapping of field path to value, got {type(overrides).__name__}; "
            "parse FIELD=VALUE text with kinescore.exercise.parse_assignments"
        )
    draft = _draft(str(id_or_path))
    if override_file is not None:
        data, source = _read_mapping(Path(override_file))
        base = data.get("base")
        if base is not None and base != draft.base_id and base != str(id_or_path):
            reason = f"is '{base}' but the profile being customised is '{draft.base_id}'"
            raise ProfileError(source.name, "base", reason, source.line_of(("base",)))
        _apply_mapping(draft, data, source)
    for key, value in (overrides or {}).items():
        where = f"--set {key}={_as_text(value)}"
        _apply(draft, override_path(key, where), value, _Source(where), None)
    return _validate(draft)


# ------------------------------------------------------------------------------------------ errors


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
        + (FilterTuning, MeasurementNoise, AxisValues, Provenance, TuningProfile)
        for name in model.model_fields
    }
)


def _location(loc: tuple) -> DataPath:
    """pydantic's location without union tags and dict-key markers."""
    return tuple(part for part in loc if part not in TERM_TAGS and part != "[key]")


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


def _profile_error(exc: ValidationError, draft: _Draft, base_source: _Source, prefix: DataPath) -> ProfileError:
    errors = exc.errors()
    first = errors[0]
    loc = _location(tuple(first["loc"]))
    full = prefix + loc
    source, line, named = base_source, base_source.line_of(loc), prefix + base_source.as_written(loc)
    for n in range(len(full), 0, -1):
        if full[:n] in draft.overrides:
            (source, line), named = draft.overrides[full[:n]], full
            break
    reason = _reason(first)
    if len(errors) > 1:
        reason += f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})"
    return ProfileError(source.name, ".".join(map(str, named)), reason, line)


def load_exercise_file(path: str | Path) -> Exercise:
    """Validate one exercise definition file on its own (no tuning)."""
    data, source = _read_mapping(Path(path))
    draft = _Draft(data, source, {}, _Source(""))
    try:
        return Exercise.model_validate(data)
    except ValidationError as exc:
        raise _profile_error(exc, draft, source, ()) from None


def load_tuning_file(path: str | Path) -> TuningProfile:
    """Validate one tuning profile file on its own (schema 1 upgraded, with a warning)."""
    data, source = _read_tuning(Path(path))
    draft = _Draft({}, _Source(""), data, source)
    try:
        return TuningProfile.model_validate(data)
    except ValidationError as exc:
        raise _profile_error(exc, draft, source, ()) from None
