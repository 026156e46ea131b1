"""The names `kinescore.exercise.profile` has always offered, from where they live now.

The exercise schema is kinescore.exercise.schema, reading files and overrides kinescore.exercise.loading
and kinescore.exercise.overrides, and the tuning schema the filter's (kinescore.filter.tuning). Code that
imports from here keeps working; new code imports from those modules.
"""

from kinescore.exercise.loading import builtin_ids, load_exercise_file, load_profile, load_tuning_file
from kinescore.exercise.overrides import Overrides, override_path, parse_assignments
from kinescore.exercise.schema import (
    PENDING_TUNING,
    SIDES_OF_MODE,
    Compensation,
    CoordinateName,
    Exercise,
    Level,
    Profile,
    ProfileError,
    RepetitionSpec,
    ScoreWeights,
    Side,
    SidesMode,
    SignalSpec,
    SignedCoordinate,
    default_tuning,
    variant_coordinates,
)
from kinescore.filter.tuning import AxisValues, Identifier, MeasurementNoise, Provenance, TuningProfile
from kinescore.hints import suggest

__all__ = [
    "PENDING_TUNING",
    "SIDES_OF_MODE",
    "AxisValues",
    "Compensation",
    "CoordinateName",
    "Exercise",
    "Identifier",
    "Level",
    "MeasurementNoise",
    "Overrides",
    "Profile",
    "ProfileError",
    "Provenance",
    "RepetitionSpec",
    "ScoreWeights",
    "Side",
    "SidesMode",
    "SignalSpec",
    "SignedCoordinate",
    "TuningProfile",
    "builtin_ids",
    "default_tuning",
    "load_exercise_file",
    "load_profile",
    "load_tuning_file",
    "override_path",
    "parse_assignments",
    "suggest",
    "variant_coordinates",
]
