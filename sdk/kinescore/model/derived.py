"""Angles derived from the model's coordinates, for exercises whose natural measure is not one coordinate.

The shoulder's Z-X-Y sequence (flexion, adduction, rotation; OpenSim's convention) has two branches,
(f, a, r) and (f + 180°, 180° − a, r + 180°), that put the upper arm in the same direction, and a
singularity at ±90° adduction. Near the arm-overhead positions of an arm raise or a shoulder abduction
either branch may be the estimate. The humerus *elevation* — the angle between the upper arm and the
thorax's downward axis, the second angle of the ISB-recommended Y-X-Y sequence (Wu et al. 2005) —
is the same on both branches and has no singularity in the range used. The upper arm hangs from the
clavicle (kinescore.model.tree: clavicle elevation c about the thorax's forward axis, then the ball
joint), so in the thorax frame its downward direction is Rx(∓c) Rz(f) Rx(a) (0, −1, 0) and

    cos(elevation) = cos f · cos a · cos c + sin a · sin c

(the left side mirrored in Z leaves it the same). Without c this would be the glenohumeral elevation
relative to the shoulder girdle, not the humerothoracic one that UI-PRMD's Vicon angles, the
three-point angles of `kinescore.reference.three_point` and a therapist's goniometer measure: on
UI-PRMD's scaption the ROM a repetition reports was 12.5° (median) off Vicon's with the clavicle left
out, 3.0° with it (`kinescore bench real`, 2026-12-15). Repetition signals and ROM of arm-raising
exercises use it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from operator import itemgetter


def _elevation(flexion: float, adduction: float, clavicle: float) -> float:
    # Scalars, every frame of a live session: math rather than numpy (a fifth of the cost). The clip keeps
    # the cosine first in min/max, so that NaN (a frame without an estimate) stays NaN, as np.clip did.
    cosine = math.cos(flexion) * math.cos(adduction) * math.cos(clavicle) + math.sin(adduction) * math.sin(clavicle)
    return math.acos(min(max(cosine, -1.0), 1.0))


# name -> (the coordinates it is computed from, the function of those coordinates in radians)
DERIVED_ANGLES: dict[str, tuple[tuple[str, ...], Callable[..., float]]] = {
    "shoulder_elevation_r": (("arm_flex_r", "arm_add_r", "clavicle_elev_r"), _elevation),
    "shoulder_elevation_l": (("arm_flex_l", "arm_add_l", "clavicle_elev_l"), _elevation),
}
DERIVED_NAMES: tuple[str, ...] = tuple(DERIVED_ANGLES)


def derived_angles(angles: Mapping[str, float]) -> dict[str, float]:
    """The derived angles (radians) computable from `angles` (radians, by coordinate name)."""
    out = {}
    for name, (sources, function) in DERIVED_ANGLES.items():
        if all(s in angles for s in sources):
            out[name] = function(*(angles[s] for s in sources))
    return out


def derived_angles_of(coordinates: Sequence[str]) -> Callable[[Sequence[float]], dict[str, float]]:
    """`derived_angles` for one coordinate list: a function of the values in `coordinates`' order (radians)
    that gives the derived angles computable from those coordinates, the same numbers. A live session's
    every frame: the sources' places are found once, not looked up by name each frame."""
    names = list(coordinates)
    places = []
    for name, (sources, function) in DERIVED_ANGLES.items():
        if all(s in names for s in sources):
            at = [names.index(s) for s in sources]
            pick = itemgetter(*at) if len(at) > 1 else (lambda values, i=at[0]: (values[i],))
            places.append((name, function, pick))

    def derived(values: Sequence[float]) -> dict[str, float]:
        return {name: function(*pick(values)) for name, function, pick in places}

    return derived
