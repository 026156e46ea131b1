"""What one client or sensor may take from the service: sessions, frames per second, idle time.

`Limits` are the service's settings (`kinescore serve --max-sessions ...`); `SensorRateLimit` is a
token bucket per sensor, on the service's clock: a sensor may send `rate_hz` frames a second with a
burst of one second's worth, and the frames beyond are dropped before they are decoded (a flooding
sensor costs the service a key lookup per frame, not a frame's work). `return_freed_memory` hands the
heap that finished sessions left back to the system (glibc keeps it otherwise).
"""

from __future__ import annotations

import ctypes
import ctypes.util
from collections.abc import Callable
from dataclasses import dataclass

NOMINAL_FRAME_RATE_HZ = 30.0  # a Kinect's; the default limit is twice this


@dataclass(frozen=True)
class Limits:
    """max_sessions: running sessions on the service; max_sessions_per_client: per owner (in an open
    service every client is the one anonymous owner); idle_timeout_s: a session that has had no frame
    for this long is finished (None: never); max_frame_rate_hz: frames a second per sensor (None: any)."""

    max_sessions: int = 500
    max_sessions_per_client: int = 100
    idle_timeout_s: float | None = 300.0
    max_frame_rate_hz: float | None = 2 * NOMINAL_FRAME_RATE_HZ

    def __post_init__(self) -> None:
        for name in ("max_sessions", "max_sessions_per_client"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        for name in ("idle_timeout_s", "max_frame_rate_hz"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"{name} must be positive (or None for no limit), got {value}")


UNLIMITED = Limits(max_sessions=10**9, max_sessions_per_client=10**9, idle_timeout_s=None, max_frame_rate_hz=None)


class SensorRateLimit:
    """Token buckets, one per sensor: `allow(sensor, now)` says whether its frame may go through."""

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = rate_hz
        self.burst = max(rate_hz, 1.0)  # one second's worth
        self._buckets: dict[str, tuple[float, float]] = {}  # sensor -> (tokens, when)

    def allow(self, sensor_id: str, now: float) -> bool:
        tokens, when = self._buckets.get(sensor_id, (self.burst, now))
        tokens = min(self.burst, tokens + (now - when) * self.rate_hz)
        allowed = tokens >= 1.0
        self._buckets[sensor_id] = (tokens - 1.0 if allowed else tokens, now)
        return allowed

    def forget(self, sensor_id: str) -> None:
        self._buckets.pop(sensor_id, None)


def _malloc_trim() -> Callable[[int], int] | None:
    name = ctypes.util.find_library("c")
    if name is None:
        return None
    try:
        trim: Callable[[int], int] = ctypes.CDLL(name).malloc_trim
    except (OSError, AttributeError):  # not glibc: its allocator returns memory by itself, or never
        return None
    return trim


_TRIM = _malloc_trim()


def return_freed_memory() -> None:
    if _TRIM is not None:
        _TRIM(0)
