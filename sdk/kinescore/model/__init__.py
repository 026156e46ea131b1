"""The whole-body biomechanical model (Pinocchio): coordinates, segment lengths, kinematics, fitting."""

from kinescore.model.body import BodyModel, Kinematics, Workspace
from kinescore.model.coordinates import (
    COORDINATE_NAMES,
    DEFAULT_VARIANT,
    LENGTH_NAMES,
    MODEL_VARIANTS,
    SEGMENTS,
    THETA_ALIASES,
)
from kinescore.model.derived import DERIVED_NAMES, derived_angles

# Everything an exercise may name: the coordinates and the derived angles.
ANGLE_NAMES: tuple[str, ...] = COORDINATE_NAMES + DERIVED_NAMES

__all__ = [
    "ANGLE_NAMES",
    "COORDINATE_NAMES",
    "DERIVED_NAMES",
    "DEFAULT_VARIANT",
    "LENGTH_NAMES",
    "MODEL_VARIANTS",
    "SEGMENTS",
    "THETA_ALIASES",
    "BodyModel",
    "Kinematics",
    "Workspace",
    "derived_angles",
]
