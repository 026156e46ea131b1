"""The session step: one person, one exercise profile, frames in, angles, repetitions and scores out.

The names below are imported on first use (kinescore._lazy): `kinescore analyze --help` and the
other commands of this package do not load the filter and Pinocchio before they run.
"""

from typing import TYPE_CHECKING

from kinescore._lazy import lazy_exports

if TYPE_CHECKING:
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
__getattr__ = lazy_exports(
    __name__,
    {name: "kinescore.session.session" if name == "Session" else "kinescore.session.results" for name in __all__},
)
