"""Reader for NTU RGB+D / NTU RGB+D 120 `.skeleton` text files (Shahroudy et al., CVPR 2016).

Layout, one item per line, whitespace-separated:
    <frame count>
    per frame:  <body count>
      per body: bodyID clipedEdges handLeftConfidence handLeftState handRightConfidence
                handRightState isResticted leanX leanY trackingState
                <joint count, 25>
                25 lines: x y z depthX depthY colorX colorY orientationW orientationX
                          orientationY orientationZ trackingState
x y z are metres in Kinect v2 camera space, joints in SDK order, 30 Hz, no timestamps.
One body is kept: the bodyID with the most tracked joints over the whole file (the person doing the
action; brief false detections lose). A frame without that body is all NOT_TRACKED.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kinescore.sensors.frame import Recording, RecordingError
from kinescore.sensors.kinect import KINECT_JOINTS, N_KINECT_JOINTS, TrackingState
from kinescore.sensors.readers._common import (
    evenly_timed_recording,
    parse_float,
    read_lines,
    shown,
    tracking_from_numbers,
    zero_joints_to_nan,
)

RATE_HZ = 30.0
BODY_FIELDS = 10
JOINT_FIELDS = 12
_JOINT_VALUE_NAMES = (
    "x",
    "y",
    "z",
    "depthX",
    "depthY",
    "colorX",
    "colorY",
    "orientationW",
    "orientationX",
    "orientationY",
    "orientationZ",
    "trackingState",
)


@dataclass
class _Body:
    body_id: str
    positions: np.ndarray
    states: np.ndarray


@dataclass
class _Cursor:
    """Walks the non-blank lines of the file, remembering the file line numbers for errors."""

    source: str
    lines: list[tuple[int, str]]
    position: int = 0
    context: list[str] = field(default_factory=list)

    def next_fields(self, expecting: str) -> tuple[int, list[str]]:
        if self.position >= len(self.lines):
            last = self.lines[-1][0] if self.lines else None
            raise RecordingError(self.source, f"the file ends early: expected {expecting}", last)
        number, text = self.lines[self.position]
        self.position += 1
        return number, text.split()

    def count(self, expecting: str, exact: int | None = None) -> tuple[int, int]:
        number, fields = self.next_fields(expecting)
        if len(fields) != 1:
            raise RecordingError(self.source, f"expected {expecting} (one integer), found {len(fields)} values", number)
        try:
            value = int(fields[0])
        except ValueError:
            raise RecordingError(self.source, f"{expecting}: {shown(fields[0])} is not an integer", number) from None
        if value < 0 or (exact is not None and value != exact):
            wanted = f" (expected {exact})" if exact is not None else ""
            raise RecordingError(self.source, f"{expecting} is {value}{wanted}", number)
        return number, value


def _always(text: str) -> Callable[[int], str]:
    """A column namer for one value: the same text whatever joint index it is asked about."""
    return lambda _: text


def _read_body(cursor: _Cursor, frame: int, body: int) -> _Body:
    where = f"frame {frame + 1}, body {body + 1}"
    number, fields = cursor.next_fields(f"the body line of {where}")
    if len(fields) != BODY_FIELDS:
        raise RecordingError(
            cursor.source, f"{where}: body line needs {BODY_FIELDS} values, found {len(fields)}", number
        )
    body_id = fields[0]
    cursor.count(f"the joint count of {where}", exact=N_KINECT_JOINTS)
    positions = np.empty((N_KINECT_JOINTS, 3))
    states = np.empty(N_KINECT_JOINTS)
    for joint, name in enumerate(KINECT_JOINTS):
        number, fields = cursor.next_fields(f"joint {joint + 1} ({name}) of {where}")
        if len(fields) != JOINT_FIELDS:
            raise RecordingError(
                cursor.source, f"{where}, joint {name}: expected {JOINT_FIELDS} values, found {len(fields)}", number
            )
        values = [
            parse_float(token, cursor.source, number, f"{where}, joint {name} {_JOINT_VALUE_NAMES[k]}")
            for k, token in enumerate(fields)
        ]
        positions[joint] = values[:3]
        column = _always(f"{where}, joint {name} trackingState")
        states[joint] = tracking_from_numbers(cursor.source, np.array([[values[11]]]), [number], column)[0, 0]
    return _Body(body_id, positions, states.astype(np.int8))


def read_ntu(path: str | Path, rate_hz: float = RATE_HZ) -> Recording:
    """Read one NTU RGB+D .skeleton file, keeping its main body."""
    source = str(path)
    numbered = [(i, line) for i, line in enumerate(read_lines(path), start=1) if line.strip()]
    cursor = _Cursor(source, numbered)
    _, n_frames = cursor.count("the frame count")
    if n_frames == 0:
        raise RecordingError(source, "the file holds no frames (frame count 0)", numbered[0][0])
    frames: list[list[_Body]] = []
    for frame in range(n_frames):
        _, n_bodies = cursor.count(f"the body count of frame {frame + 1}")
        frames.append([_read_body(cursor, frame, body) for body in range(n_bodies)])
    if cursor.position < len(numbered):
        raise RecordingError(
            source, f"unexpected content after the {n_frames} frames the file announces", numbered[cursor.position][0]
        )

    tracked_joints: dict[str, int] = {}
    for bodies in frames:
        for body in bodies:
            tracked = int((body.states == TrackingState.TRACKED).sum())
            tracked_joints[body.body_id] = tracked_joints.get(body.body_id, 0) + tracked
    main_body = max(tracked_joints, key=tracked_joints.__getitem__) if tracked_joints else None

    positions = np.full((n_frames, N_KINECT_JOINTS, 3), np.nan)
    tracking = np.full((n_frames, N_KINECT_JOINTS), TrackingState.NOT_TRACKED, dtype=np.int8)
    for index, bodies in enumerate(frames):
        for body in bodies:
            if body.body_id == main_body:
                positions[index] = body.positions
                tracking[index] = body.states
                break
    # NTU writes (0, 0, 0) for joints the sensor dropped.
    positions = zero_joints_to_nan(positions)
    metadata = {"body_id": main_body, "bodies_seen": len(tracked_joints)}
    return evenly_timed_recording(source, "ntu", positions, tracking, rate_hz, metadata)


def looks_like_ntu(path: Path, lines: list[str]) -> bool:
    if path.suffix == ".skeleton":
        return True
    content = [line.split() for line in lines[:4] if line.strip()]
    return len(content) >= 3 and len(content[0]) == 1 and len(content[1]) == 1 and len(content[2]) == BODY_FIELDS
