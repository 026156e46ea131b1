"""Tuning profile files of schema 1 (written before kinescore.filter.tuning's names) read as schema 2.

Schema 1 spelt four fields otherwise (`q_sigma2` with a `trunk` group, `inferred_joint_factor`,
`length_bounds_fraction`, `joint_limits` in degrees) and gave R along the camera axes unless
`r.frame` said "model". The upgrade renames, and turns camera-axis values into model-axis values
(variances permute, the bias rotates: exact, no rounding), once, where the file is read. The paths it
renamed are returned so that an error can still point at the line the file has.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np

from kinescore.filter.tuning import CAMERA_AXIS_OF_MODEL, TUNING_SCHEMA
from kinescore.sensors.mapping import CAMERA_TO_MODEL

Path = tuple[Any, ...]

# Schema 1 path -> schema 2 path (a path and everything under it).
RENAMED_IN_SCHEMA_2: dict[Path, Path] = {
    ("q_sigma2",): ("sigma2",),
    ("q_sigma2", "trunk"): ("sigma2", "lumbar"),
    ("inferred_joint_factor",): ("inferred_factor",),
    ("length_bounds_fraction",): ("length_bound_fraction",),
    ("joint_limits",): ("joint_limits_deg",),
}
OLD_NAME_OF: dict[Path, Path] = {new: old for old, new in RENAMED_IN_SCHEMA_2.items()}


def renamed(path: Path, table: Mapping[Path, Path] = RENAMED_IN_SCHEMA_2) -> Path:
    """`path` with its longest prefix found in `table` replaced (schema 1 -> 2 by default)."""
    for n in range(len(path), 0, -1):
        if path[:n] in table:
            return table[path[:n]] + path[n:]
    return path


def schema_of(data: Mapping[str, Any]) -> Any:
    """The schema a tuning file's content claims: its `schema_version`, 1 when it has none."""
    return data.get("schema_version", 1)


def upgrade(data: Mapping[str, Any]) -> tuple[dict[str, Any], dict[Path, Path]]:
    """Schema 1 content -> (schema 2 content, {schema 2 path: the path as the file wrote it})."""
    paths: list[Path] = [(key,) for key in data]
    if isinstance(data.get("q_sigma2"), dict):
        paths += [("q_sigma2", group) for group in data["q_sigma2"]]
    written = {renamed(path): path for path in paths if renamed(path) != path}
    new: dict[str, Any] = {"schema_version": TUNING_SCHEMA}
    for key, value in copy.deepcopy(dict(data)).items():
        if key == "q_sigma2" and isinstance(value, dict):
            value = {renamed((key, group))[1]: sigma2 for group, sigma2 in value.items()}
        new[renamed((key,))[0]] = value
    if isinstance(new.get("r"), dict):
        new["r"] = _r_in_model_axes(new["r"])
    return new, written


def _r_in_model_axes(r: dict[str, Any]) -> dict[str, Any]:
    frame = r.pop("frame", "camera")
    if frame != "camera":
        return r  # "model" (or a mistake the schema will name: `frame` is no field of schema 2)
    if isinstance(r.get("variance"), dict) and set(r["variance"]) == {"x", "y", "z"}:
        r["variance"] = _axes(_permute([r["variance"][a] for a in "xyz"]))
    if isinstance(r.get("per_joint"), dict):
        r["per_joint"] = {name: _permute(row) if _triple(row) else row for name, row in r["per_joint"].items()}
    bias = r.get("bias")
    if isinstance(bias, dict) and set(bias) == {"x", "y", "z"} and all(_number(bias[a]) for a in "xyz"):
        r["bias"] = _axes((CAMERA_TO_MODEL @ np.array([bias[a] for a in "xyz"], dtype=float)).tolist())
    return r


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _triple(row: Any) -> bool:
    return isinstance(row, list | tuple) and len(row) == 3


def _permute(camera: list[Any]) -> list[Any]:
    return [camera[k] for k in CAMERA_AXIS_OF_MODEL]


def _axes(values: list[Any]) -> dict[str, Any]:
    return dict(zip("xyz", values, strict=True))
