"""kinescore: exercise scoring for rehabilitation games.

Kinect-class joint centres go in; physically consistent joint angles (a constrained extended
Kalman filter on a whole-body Pinocchio model, after Colombel et al., Sensors 2020), repetitions,
range of motion and scores come out, and are published live over Eclipse Zenoh.

The public API is re-exported here; everything else is an implementation detail. Each name is
imported on first use (kinescore._lazy), so that `import kinescore` and `kinescore --help` stay quick
(docs/architecture.md, "Start-up cost").
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from kinescore._lazy import lazy_exports

if TYPE_CHECKING:  # what _LAZY imports at run time, spelled out for type checkers and IDEs
    from kinescore.exercise import Profile, ProfileError, load_profile
    from kinescore.filter import ConstrainedEKF, FilterTuning
    from kinescore.model import BodyModel
    from kinescore.sensors import Frame, Recording, RecordingError, TrackingState, read_recording, write_jsonl
    from kinescore.session import FrameResult, Session, SessionStatus, SessionSummary
    from kinescore.synth import synthesize

__version__ = "0.1.0"

# name -> module that defines it, imported on first access (PEP 562)
_LAZY = {
    "Session": "kinescore.session",
    "FrameResult": "kinescore.session",
    "SessionStatus": "kinescore.session",
    "SessionSummary": "kinescore.session",
    "Profile": "kinescore.exercise",
    "ProfileError": "kinescore.exercise",
    "load_profile": "kinescore.exercise",
    "BodyModel": "kinescore.model",
    "ConstrainedEKF": "kinescore.filter",
    "FilterTuning": "kinescore.filter",
    "synthesize": "kinescore.synth",
    "Frame": "kinescore.sensors",
    "Recording": "kinescore.sensors",
    "RecordingError": "kinescore.sensors",
    "TrackingState": "kinescore.sensors",
    "read_recording": "kinescore.sensors",
    "write_jsonl": "kinescore.sensors",
}
__getattr__ = lazy_exports(__name__, _LAZY)


__all__ = [
    "BodyModel",
    "ConstrainedEKF",
    "FilterTuning",
    "Frame",
    "FrameResult",
    "Profile",
    "ProfileError",
    "Recording",
    "RecordingError",
    "Session",
    "SessionStatus",
    "SessionSummary",
    "TrackingState",
    "__version__",
    "load_profile",
    "read_recording",
    "synthesize",
    "write_jsonl",
]
