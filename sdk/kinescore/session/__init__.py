"""The session step: one person, one exercise profile, frames in, angles, repetitions and scores out."""

from kinescore.session.results import (
    ClockReset,
    FilterReinitialised,
    FrameResult,
    RepSummary,
    SessionEvent,
    SessionStatus,
    SessionSummary,
    TrackingLost,
    TrackingQuality,
    TrackingRegained,
)
from kinescore.session.session import Session

__all__ = [
    "ClockReset",
    "FilterReinitialised",
    "FrameResult",
    "RepSummary",
    "Session",
    "SessionEvent",
    "SessionStatus",
    "SessionSummary",
    "TrackingLost",
    "TrackingQuality",
    "TrackingRegained",
]
