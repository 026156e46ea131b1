"""The exercise step: profiles (what to do, how the filter is tuned), repetition detection, ROM and scores.

Fed a stream of joint angles (the filter's output), it reports repetitions as events.
"""

from kinescore.exercise.events import (
    CompensationPenalty,
    Event,
    HoldAchieved,
    RepCompleted,
    RepStarted,
    Score,
    SetCompleted,
)
from kinescore.exercise.loading import builtin_ids, load_profile
from kinescore.exercise.overrides import Overrides, parse_assignments
from kinescore.exercise.reps import OwnHistory, RepetitionDetector
from kinescore.exercise.schema import Exercise, Profile, ProfileError
from kinescore.exercise.signal import Signal
from kinescore.filter.tuning import TuningProfile

__all__ = [
    "CompensationPenalty",
    "Event",
    "Exercise",
    "HoldAchieved",
    "Overrides",
    "Profile",
    "ProfileError",
    "RepCompleted",
    "RepStarted",
    "OwnHistory",
    "RepetitionDetector",
    "Score",
    "SetCompleted",
    "Signal",
    "TuningProfile",
    "builtin_ids",
    "load_profile",
    "parse_assignments",
]
