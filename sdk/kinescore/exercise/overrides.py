"""Profile overrides as data: a dotted field path -> value, and the one place text becomes that.

`parse_assignments(["reps=12", "target_rom.knee_angle_r=90"])` is what the command line's `--set` gives;
a service's start request carries the mapping itself. `override_path` is the one reading of a key
(dotted, surrounding spaces removed), so a check of a key and the profile that applies it agree.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import yaml

from kinescore.exercise.schema import ProfileError
from kinescore.hints import suggest

# Profile overrides: dotted field path ('target_rom.knee_angle_r', 'tuning.sigma2.knee') -> value.
Overrides = Mapping[str, Any]
DataPath = tuple[Any, ...]


def override_path(key: str, where: str | None = None) -> tuple[str, ...]:
    """A dotted override key as its path of field names, surrounding spaces removed ('id ' is 'id'):
    every reader of an override (the service's checks, the profile) sees the same path."""
    parts = tuple(part.strip() for part in str(key).split("."))
    if not all(parts):
        raise ProfileError(where or f"--set {key}", "", "expected a dotted field path, e.g. target_rom.knee_angle_r")
    return parts


def parse_assignments(texts: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """`FIELD=VALUE` texts (the command line's --set) as overrides; values are read as YAML (12, 90.5,
    [a, b], text)."""
    overrides: dict[str, Any] = {}
    for text in texts:
        where = f"--set {text}"
        key, sep, raw = text.partition("=")
        if not sep or not key.strip():
            raise ProfileError(where, "", "expected FIELD=VALUE, e.g. target_rom.knee_angle_r=90")
        try:
            value = yaml.safe_load(raw) if raw.strip() else None
        except yaml.YAMLError:
            value = raw
        overrides[".".join(override_path(key, where))] = value
    return overrides


def set_path(data: dict, path: DataPath, value: Any, where: str) -> DataPath:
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


def _list_index(items: list, part: Any, path: DataPath, where: str) -> int:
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
