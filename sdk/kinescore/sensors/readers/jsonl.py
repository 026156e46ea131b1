"""The SDK's own recording format: JSON Lines, one skeleton frame per line.

The same JSON object is the payload of one Zenoh sensor message, so the per-frame conversion is
public: `frame_to_json` / `frame_from_json`. A file may start with one header line carrying the
recording's metadata. The full specification is in docs/formats.md; in short:

    {"kinescore_recording": 1, "units": "m", "coordinates": "kinect_camera", "rate_hz": 30.0, ...}
    {"schema": 1, "t": 0.0, "joints": {"SpineBase": [0.31, -0.58, 3.07], ...},
     "tracking": {"SpineBase": "tracked", ...}}

Positions are metres in Kinect camera space; a joint left out (or all-null, or the Kinect's (0, 0, 0))
is NOT_TRACKED.
`write_jsonl` writes floats with Python's shortest exact repr, so reading back is bit-exact.
A frame may name its `sensor_kind` and carry that sensor's own joints (`native`): docs/sensors.md.

(Over 400 lines on purpose: the one reader of the frame object, which a file line and a live sensor message
both are, keeps its fast path, its field-by-field checks and its sensor-kind branch side by side, so that the
three cannot drift apart.)
"""

from __future__ import annotations

import difflib
import json
import math
from itertools import chain
from pathlib import Path
from typing import Any, cast

import numpy as np

from kinescore.sensors.frame import DEFAULT_SENSOR_KIND, Frame, Recording, RecordingError
from kinescore.sensors.kind import SensorKind, kind_names
from kinescore.sensors.kind import sensor_kind as load_sensor_kind
from kinescore.sensors.kinect import KINECT_INDEX, KINECT_JOINTS, N_KINECT_JOINTS, TrackingState
from kinescore.sensors.readers._common import (
    MAX_ABS_VALUE,
    check_metres,
    check_times,
    out_of_range,
    read_lines,
    shown,
)

FRAME_SCHEMA = 1
HEADER_KEY = "kinescore_recording"
HEADER_VERSION = 1
COORDINATES = "kinect_camera"
TRACKING_NAMES: dict[TrackingState, str] = {
    TrackingState.NOT_TRACKED: "not_tracked",
    TrackingState.INFERRED: "inferred",
    TrackingState.TRACKED: "tracked",
}
TRACKING_BY_NAME: dict[str, TrackingState] = {name: state for state, name in TRACKING_NAMES.items()}
FRAME_KEYS = ("schema", "t", "joints", "tracking", "sensor_kind", "native", "extra")
HEADER_KEYS = (HEADER_KEY, "units", "coordinates", "rate_hz", "sensor_kind", "source", "source_format", "metadata")
NATIVE_KEYS = ("joints", "confidence")
UNIT_SCALE: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}
# A frame time beyond this is no clock in seconds (Unix time is 1.7e9 s; milliseconds would be 1.7e12), and
# at 1e15 s a float cannot tell 30 Hz frames apart.
MAX_ABS_TIME_S = 1e11
# No skeleton sensor delivers frames faster than this; a larger rate (or 1e-300 s steps) is an error.
MAX_RATE_HZ = 10_000.0


def _closest(word: str, choices: tuple[str, ...] | list[str]) -> str:
    if len(word) > 2 * max(map(len, choices)):  # no misspelling of a name; and difflib would take long
        return ""
    match = difflib.get_close_matches(word, choices, n=1)
    return f" (did you mean {match[0]!r}?)" if match else ""


def _unknown_keys(obj: dict[str, Any], allowed: tuple[str, ...], what: str, source: str, line: int | None) -> None:
    for key in obj:
        if key not in allowed:
            raise RecordingError(
                source,
                f"unknown {what} field {shown(key)}{_closest(key, allowed)}; allowed: {', '.join(allowed)}",
                line,
            )


def frame_to_json(frame: Frame) -> dict[str, Any]:
    """A Frame as the JSON object of one JSONL line / one Zenoh sensor message.

    Joints whose three coordinates are all NaN are left out; a single NaN coordinate is written null.
    """
    joints: dict[str, list[float | None]] = {}
    tracking: dict[str, str] = {}
    for index, name in enumerate(KINECT_JOINTS):
        xyz = frame.positions[index]
        finite = np.isfinite(xyz)
        if not finite.any():
            continue
        joints[name] = [float(v) if ok else None for v, ok in zip(xyz, finite, strict=True)]
        tracking[name] = TRACKING_NAMES[TrackingState(int(frame.tracking[index]))]
    obj: dict[str, Any] = {"schema": FRAME_SCHEMA, "t": frame.t, "joints": joints, "tracking": tracking}
    if frame.sensor_kind != DEFAULT_SENSOR_KIND:
        obj["sensor_kind"] = frame.sensor_kind
    return obj


def _number(value: Any) -> float | None:
    """A JSON number as a float, or None if it is not one (a bool, a string ..., an integer beyond float)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        return float(value)
    except OverflowError:  # an integer literal of hundreds of digits
        return None


def _coordinate(value: Any, source: str, line: int | None, where: str) -> float:
    if value is None:
        return math.nan
    number = _number(value)
    if number is None:
        too_long = isinstance(value, int) and not isinstance(value, bool)
        raise RecordingError(
            source, f"{where}: {shown(value)} is {'out of range' if too_long else 'not a number or null'}", line
        )
    if math.isinf(number):
        raise RecordingError(source, f"{where}: infinite coordinate", line)
    if abs(number) > MAX_ABS_VALUE:
        raise RecordingError(source, f"{where}: {number:g} is out of range {out_of_range()}", line)
    return number


_FRAME_KEY_SET = frozenset(FRAME_KEYS)
_TRACKING_CODES = {name: int(state) for name, state in TRACKING_BY_NAME.items()}
_TRACKED = int(TrackingState.TRACKED)
_NOT_TRACKED = int(TrackingState.NOT_TRACKED)
_NOWHERE = np.full((N_KINECT_JOINTS, 3), np.nan)
_IN_KINECT_ORDER = list(range(N_KINECT_JOINTS))  # a frame of every joint, in order (what the sensors send)
_KINECT_NAMES = list(KINECT_JOINTS)
_THREE, _FLOAT = {3}, {float}


def _well_formed_frame(obj: Any, unit_scale: float) -> Frame | None:
    """The frame of a well-formed object, checked wholesale; None if anything is off (or merely unusual,
    e.g. integer or null coordinates), and `frame_from_json` then checks field by field and says what.

    A live service decodes every sensor message: this path is ~6× faster than the field-by-field one. Its
    checks are C-level passes over the whole frame (the lengths, then the types of the 75 coordinates, in
    one flat list that numpy reads at a third of the cost of the 25 lists); what sensors send (every joint,
    its state named for each, both in the Kinect's order) skips the per-joint lookups.
    """
    if type(obj) is not dict or not _FRAME_KEY_SET.issuperset(obj) or obj.get("schema", FRAME_SCHEMA) != FRAME_SCHEMA:
        return None
    t, joints, tracking_obj = obj.get("t"), obj.get("joints"), obj.get("tracking", {})
    if type(t) is not float or type(joints) is not dict or type(tracking_obj) is not dict:
        return None
    names = list(joints)
    in_order = names == _KINECT_NAMES
    index = _IN_KINECT_ORDER if in_order else [KINECT_INDEX.get(name, -1) for name in names]
    if -1 in index:
        return None
    codes = _tracking_codes(names, index, joints, tracking_obj)
    if codes is None:
        return None
    tracking = np.array(codes, dtype=np.int8)
    if not index:
        return Frame.checked(t, _NOWHERE.copy(), tracking) if abs(t) <= MAX_ABS_TIME_S else None
    rows = joints.values()
    try:
        if set(map(len, rows)) != _THREE:  # (a string of three characters passes: its items are not floats)
            return None
        flat = list(chain.from_iterable(rows))
    except TypeError:  # a coordinate triple that is a number, null ...
        return None
    if set(map(type, flat)) != _FLOAT:
        return None
    values = np.array(flat, dtype=np.float64).reshape(-1, 3)
    if not (abs(t) <= MAX_ABS_TIME_S and np.abs(values).max() <= MAX_ABS_VALUE):  # NaN fails it too
        return None
    scaled = values * unit_scale if unit_scale != 1.0 else values
    if in_order:
        positions = scaled  # (a new array: every joint, in order)
    else:
        positions = _NOWHERE.copy()
        positions[index] = scaled
    if not values.all():  # a zero somewhere: is a joint the Kinect's (0, 0, 0), one it did not deliver?
        zero = np.asarray(index)[~values.any(axis=1)]
        positions[zero] = np.nan
        tracking[zero] = TrackingState.NOT_TRACKED
    return Frame.checked(t, positions, tracking)  # every joint given is finite: no NaN row is tracked


def _tracking_codes(names: list[str], index: list[int], joints: dict, tracking_obj: dict) -> list[int] | None:
    """The 25 joints' state codes (Kinect order) of a frame's `tracking` (a joint given without one is
    tracked, one not given is not); None if a state or a name is not one. (A list, made into one array:
    numpy's item assignment costs more than Python's.)"""
    if list(tracking_obj) == names:  # a state for every joint given, in the same order (what sensors send)
        try:
            looked_up = list(map(_TRACKING_CODES.get, tracking_obj.values()))
        except TypeError:  # a state that is a list or an object
            return None
        if None in looked_up:
            return None
        given = cast(list[int], looked_up)
        if index is _IN_KINECT_ORDER:
            return given
        codes = [_NOT_TRACKED] * N_KINECT_JOINTS
        for i, given_code in zip(index, given, strict=True):
            codes[i] = given_code
        return codes
    codes = [_NOT_TRACKED] * N_KINECT_JOINTS
    for i in index:
        codes[i] = _TRACKED
    for name, state in tracking_obj.items():
        code = _TRACKING_CODES.get(state) if type(state) is str else None
        if code is None or name not in KINECT_INDEX:
            return None
        if name in joints:
            codes[KINECT_INDEX[name]] = code
    return codes


def frame_from_json(
    obj: Any,
    source: str = "<message>",
    line: int | None = None,
    *,
    unit_scale: float = 1.0,
    sensor_kind: str = DEFAULT_SENSOR_KIND,
) -> Frame:
    """The JSON object of one frame -> Frame. Raises RecordingError naming `source`, `line` and the field.

    `sensor_kind`: the kind of a frame that does not name its own (a file header's)."""
    if type(obj) is dict and ("sensor_kind" in obj or "native" in obj or sensor_kind != DEFAULT_SENSOR_KIND):
        return _sensor_frame(obj, source, line, unit_scale, sensor_kind)
    frame = _well_formed_frame(obj, unit_scale)
    return frame if frame is not None else _checked_frame(obj, source, line, unit_scale)


def _kind(name: Any, source: str, line: int | None, where: str) -> SensorKind:
    if not isinstance(name, str):
        raise RecordingError(
            source, f"{where}: {shown(name)} is not a sensor kind name; known: {', '.join(kind_names())}", line
        )
    try:
        return load_sensor_kind(name)
    except ValueError as exc:
        raise RecordingError(source, f"{where}: {exc}", line) from None


def _sensor_frame(obj: dict, source: str, line: int | None, unit_scale: float, default_kind: str) -> Frame:
    """A frame that names its sensor kind: Kinect-shaped `joints` of that sensor, or its `native` joints."""
    named = obj.get("sensor_kind")  # null (a generated client's absent field) is the default too
    kind = _kind(default_kind if named is None else named, source, line, "field 'sensor_kind'")
    rest = {k: v for k, v in obj.items() if k not in ("sensor_kind", "native")}
    if obj.get("native") is None:
        frame = frame_from_json(rest, source, line, unit_scale=unit_scale)
        return Frame.checked(frame.t, frame.positions, frame.tracking, kind.kind)
    if "joints" in obj or "tracking" in obj:
        raise RecordingError(source, "a frame has either 'joints' (Kinect v2 layout) or 'native', not both", line)
    native = obj["native"]
    if not isinstance(native, dict):
        raise RecordingError(source, 'field \'native\' must be an object {"joints": ..., "confidence": ...}', line)
    _unknown_keys(native, NATIVE_KEYS, "native", source, line)
    frame = frame_from_json({**rest, "joints": {}}, source, line)  # the time and the other fields, checked
    joints, confidence = native.get("joints", {}), native.get("confidence", {})
    if not isinstance(joints, dict) or not isinstance(confidence, dict):
        raise RecordingError(source, "native.joints and native.confidence must be objects keyed by joint name", line)
    positions = np.full((1, len(kind.joints), 3), np.nan)
    levels = np.full((1, len(kind.joints)), np.nan)
    for name, xyz in joints.items():
        if name not in kind.index:
            raise RecordingError(
                source, f"native.joints: unknown {kind.kind} joint {shown(name)}{_closest(name, kind.joints)}", line
            )
        if not isinstance(xyz, list) or len(xyz) != 3:
            raise RecordingError(source, f"native.joints.{name}: expected [x, y, z], got {shown(xyz)}", line)
        positions[0, kind.index[name]] = [
            _coordinate(v, source, line, f"native.joints.{name}[{k}]") for k, v in enumerate(xyz)
        ]
    for name, value in confidence.items():
        if name not in kind.index:
            raise RecordingError(
                source, f"native.confidence: unknown {kind.kind} joint {shown(name)}{_closest(name, kind.joints)}", line
            )
        number = _number(value)
        if number is None or not math.isfinite(number):
            raise RecordingError(source, f"native.confidence.{name}: {shown(value)} is not a number", line)
        levels[0, kind.index[name]] = number
    camera, tracking = kind.kinect_frame(positions, levels)
    return Frame(frame.t, camera[0], tracking[0], kind.kind)


def _checked_frame(obj: Any, source: str, line: int | None, unit_scale: float) -> Frame:
    """`frame_from_json` field by field: the first problem raises RecordingError saying what and where."""
    if not isinstance(obj, dict):
        raise RecordingError(source, f"a frame must be a JSON object, got {type(obj).__name__}", line)
    _unknown_keys(obj, FRAME_KEYS, "frame", source, line)
    schema = obj.get("schema", FRAME_SCHEMA)
    if schema != FRAME_SCHEMA:
        raise RecordingError(
            source, f"frame schema {shown(schema)} is not supported (this SDK reads {FRAME_SCHEMA})", line
        )
    if "t" not in obj:
        raise RecordingError(source, "frame has no time field 't' (seconds)", line)
    t = _number(obj["t"])
    if t is None or not math.isfinite(t):
        raise RecordingError(source, f"field 't': {shown(obj['t'])} is not a finite number of seconds", line)
    if abs(t) > MAX_ABS_TIME_S:
        raise RecordingError(
            source, f"field 't': {t:g} s is out of range (beyond ±{MAX_ABS_TIME_S:g} s; not seconds?)", line
        )
    joints = obj.get("joints")
    if not isinstance(joints, dict):
        raise RecordingError(source, "frame needs a 'joints' object mapping joint names to [x, y, z]", line)
    tracking_obj = obj.get("tracking", {})
    if not isinstance(tracking_obj, dict):
        raise RecordingError(source, "field 'tracking' must be an object mapping joint names to states", line)

    positions = np.full((N_KINECT_JOINTS, 3), np.nan)
    tracking = np.full(N_KINECT_JOINTS, TrackingState.NOT_TRACKED, dtype=np.int8)
    for name, xyz in joints.items():
        if name not in KINECT_INDEX:
            raise RecordingError(source, f"joints: unknown joint {shown(name)}{_closest(name, KINECT_JOINTS)}", line)
        if not isinstance(xyz, list) or len(xyz) != 3:
            raise RecordingError(source, f"joints.{name}: expected [x, y, z], got {shown(xyz)}", line)
        index = KINECT_INDEX[name]
        xyz_m = [_coordinate(v, source, line, f"joints.{name}[{k}]") * unit_scale for k, v in enumerate(xyz)]
        if xyz_m != [0.0, 0.0, 0.0]:  # the Kinect's (0, 0, 0) is a joint it did not deliver
            positions[index] = xyz_m
            tracking[index] = TrackingState.TRACKED
    for name, state in tracking_obj.items():
        if name not in KINECT_INDEX:
            raise RecordingError(source, f"tracking: unknown joint {shown(name)}{_closest(name, KINECT_JOINTS)}", line)
        if not isinstance(state, str) or state not in TRACKING_BY_NAME:
            raise RecordingError(
                source,
                f"tracking.{name}: {shown(state)} is not one of {', '.join(repr(s) for s in TRACKING_BY_NAME)}",
                line,
            )
        if name in joints:
            tracking[KINECT_INDEX[name]] = TRACKING_BY_NAME[state]
    return Frame(t, positions, tracking)  # Frame makes a joint with a NaN coordinate NOT_TRACKED


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic | np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"metadata value {value!r} of type {type(value).__name__} cannot be written as JSON")


def recording_header(recording: Recording) -> dict[str, Any]:
    """The header object `write_jsonl` puts on the first line."""
    header: dict[str, Any] = {HEADER_KEY: HEADER_VERSION, "units": "m", "coordinates": COORDINATES}
    if recording.rate_hz is not None:
        header["rate_hz"] = float(recording.rate_hz)
    if recording.sensor_kind != DEFAULT_SENSOR_KIND:
        header["sensor_kind"] = recording.sensor_kind
    if recording.source:
        header["source"] = str(recording.source)
    if recording.format:
        header["source_format"] = recording.format
    if recording.metadata:
        header["metadata"] = recording.metadata
    return header


def write_jsonl(recording: Recording, path: str | Path) -> Path:
    """Write a recording as JSONL (header line + one frame per line). Reading it back is exact."""
    path = Path(path)
    lines = [json.dumps(recording_header(recording), default=_json_default, allow_nan=False)]
    lines.extend(json.dumps(frame_to_json(frame), allow_nan=False) for frame in recording.frames)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _parse_header(obj: dict[str, Any], source: str, line: int) -> tuple[float, dict[str, Any]]:
    """Validate a header line; returns the unit scale to metres and the header."""
    _unknown_keys(obj, HEADER_KEYS, "header", source, line)
    if obj[HEADER_KEY] != HEADER_VERSION:
        raise RecordingError(source, f"header version {shown(obj[HEADER_KEY])} is not supported (expected 1)", line)
    units = obj.get("units", "m")
    if not isinstance(units, str) or units not in UNIT_SCALE:
        raise RecordingError(source, f"header 'units': {shown(units)} is not one of {', '.join(UNIT_SCALE)}", line)
    coordinates = obj.get("coordinates", COORDINATES)
    if coordinates != COORDINATES:
        raise RecordingError(
            source, f"header 'coordinates': {shown(coordinates)}; only {COORDINATES!r} is supported", line
        )
    rate = obj.get("rate_hz")
    if rate is not None:
        rate = _number(rate)
        if rate is None or not 0 < rate <= MAX_RATE_HZ:
            raise RecordingError(
                source,
                f"header 'rate_hz': {shown(obj['rate_hz'])} is not a frame rate (0 < rate <= {MAX_RATE_HZ:g} Hz)",
                line,
            )
        obj = {**obj, "rate_hz": rate}
    metadata = obj.get("metadata", {})
    if not isinstance(metadata, dict):
        raise RecordingError(source, "header 'metadata' must be an object", line)
    if "sensor_kind" in obj:
        _kind(obj["sensor_kind"], source, line, "header 'sensor_kind'")
    return UNIT_SCALE[units], obj


def _reject_constant(token: str) -> float:
    raise ValueError(f"{token} is not valid JSON (write null for a missing coordinate)")


def parse_json(text: str | bytes, source: str, line: int | None = None) -> Any:
    """One JSON text (a JSONL line, a sensor message) -> its value; RecordingError saying why it is not JSON.

    NaN and Infinity are refused as in any JSON; so is nesting deeper than Python's recursion limit.
    """
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except RecursionError:
        raise RecordingError(source, "not valid JSON: nested too deeply", line) from None
    except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError, an integer of too many digits
        reason = exc.msg if isinstance(exc, json.JSONDecodeError) else str(exc)
        raise RecordingError(source, f"not valid JSON: {reason}", line) from None


def read_jsonl(path: str | Path) -> Recording:
    """Read a kinescore JSONL recording (with or without header line)."""
    source = str(path)
    lines = read_lines(path)
    frames: list[Frame] = []
    frame_lines: list[int] = []
    header: dict[str, Any] = {}
    unit_scale = 1.0
    for number, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        obj = parse_json(raw, source, number)
        if isinstance(obj, dict) and HEADER_KEY in obj:
            if frames or header:
                raise RecordingError(source, "a header line may only be the first line", number)
            unit_scale, header = _parse_header(obj, source, number)
            continue
        kind = header.get("sensor_kind", DEFAULT_SENSOR_KIND)
        frames.append(frame_from_json(obj, source, number, unit_scale=unit_scale, sensor_kind=kind))
        frame_lines.append(number)
    if not frames:
        raise RecordingError(source, "the file holds no frames")
    times = np.array([f.t for f in frames])
    check_times(source, times, frame_lines)
    check_metres(source, np.stack([f.positions for f in frames]), np.stack([f.tracking for f in frames]))

    metadata = dict(header.get("metadata", {}))
    if "sensor_kind" in header:
        metadata["sensor_kind"] = header["sensor_kind"]
    for key in ("source", "source_format"):
        if key in header:
            metadata.setdefault(f"original_{key}", header[key])
    rate = header.get("rate_hz")
    if rate is None and len(times) > 1:
        step = float(np.median(np.diff(times)))
        if step < 1.0 / MAX_RATE_HZ:
            raise RecordingError(
                source, f"frames are {step:.3g} s apart (median): faster than any skeleton sensor ({MAX_RATE_HZ:g} Hz)"
            )
        rate = 1.0 / step
        metadata["rate_hz_estimated"] = True
    return Recording(
        frames, source=source, format="jsonl", rate_hz=None if rate is None else float(rate), metadata=metadata
    )


def looks_like_jsonl(first_line: str) -> bool:
    return first_line.lstrip().startswith("{")
