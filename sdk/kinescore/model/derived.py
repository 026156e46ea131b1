"""Angles derived from the model's coordinates, for exercises whose natural measure is not one coordinate.

The shoulder's Z-X-Y sequence (flexion, adduction, rotation; OpenSim's convention) has two branches,
(f, a, r) and (f + 180°, 180° − a, r + 180°), that put the upper arm in the same direction, and a
singularity at ±90° adduction. Near the arm-overhead positions of an arm raise or a shoulder abduction
either branch may be the estimate. The humerus *elevation* — the angle between the upper arm and the
thorax's downward axis, the second angle of the ISB-recommended Y-X-Y sequence (Wu et al. 2005) —
is the same on both branches and has no singularity in the range used: cos(elevation) = cos f · cos a.
Repetition signals and ROM of arm-raising exercises use it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping


def _elevation(flexion: float, adduction: float) -> float:
    # Scalars, every frame of a live session: math rather than numpy (a fifth of the cost). The clip keeps
    # the cosine first in min/max, so that NaN (a frame without an estimate) stays NaN, as np.clip did.
    return math.acos(min(max(math.cos(flexion) * math.cos(adduction), -1.0), 1.0))


# name -> (the coordinates it is computed from, the function of those coordinates in radians)
DERIVED_ANGLES: dict[str, tuple[tuple[str, ...], Callable[..., float]]] = {
    "shoulder_elevation_r": (("arm_flex_r", "arm_add_r"), _elevation),
    "shoulder_elevation_l": (("arm_flex_l", "arm_add_l"), _elevation),
}
DERIVED_NAMES: tuple[str, ...] = tuple(DERIVED_ANGLES)


def derived_angles(angles: Mapping[str, float]) -> dict[str, float]:
    """The derived angles (radians) computable from `angles` (radians, by coordinate name)."""
    out = {}
    for name, (sources, function) in DERIVED_ANGLES.items():
        if all(s in angles for s in sources):
            out[name] = function(*(angles[s] for s in sources))
    return out
