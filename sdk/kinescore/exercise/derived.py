"""Angles the exercise step derives from the model's coordinates, beyond `kinescore.model.derived`.

`forearm_elevation_r/l`: the angle between the forearm (elbow -> wrist) and the thorax's downward axis
(0 pointing down, 90 horizontal, 180 pointing up), whichever way the forearm points around. Shoulder internal-external rotation is done with the upper arm held still (at the
side or abducted to 90°) and the elbow bent: the forearm sweeps up and down (arm abducted) or in and out
(arm at the side) while the humerus turns about its axis. `arm_rot` measures that turn, but with the arm
abducted 90° the Z-X-Y shoulder sits on its singularity (adduction −90°) and `arm_rot` trades with
`arm_flex`; the forearm's direction is the same whichever Euler branch describes it, as the humerus
elevation is (kinescore.model.derived).

With the arm's chain of kinescore.model.geometric (clavicle elevation e about the thorax's forward axis,
then the Z-X-Y ball joint f, a, r, then the elbow hinge h about +Z; the left side mirrored in Z, which
leaves the vertical component unchanged) the forearm direction in the clavicle frame is
Rz(f) Rx(a) (cos r sin h, −cos h, −sin r sin h), and its vertical component in the thorax frame is
cos e · D_y + sin e · D_z.

`trunk_tilt` and `trunk_side_tilt`: the thorax's forward-backward and sideways tilt in the room, the pelvis's
angle plus the lumbar's about the same axis (tilt + extension about +Z, list + bending about +X; positive
backward and to the right). A therapist sees the trunk lean in the room: a pelvis listing under a lumbar
bending the other way leaves the trunk upright.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

from kinescore.model.derived import DERIVED_ANGLES


def _forearm_elevation(flexion: float, adduction: float, rotation: float, elbow: float, clavicle: float) -> float:
    sf, cf = math.sin(flexion), math.cos(flexion)
    sa, ca = math.sin(adduction), math.cos(adduction)
    sr, cr = math.sin(rotation), math.cos(rotation)
    sh, ch = math.sin(elbow), math.cos(elbow)
    d_y = sf * cr * sh + cf * (-ca * ch + sa * sr * sh)
    d_z = -sa * ch - ca * sr * sh
    vertical = math.cos(clavicle) * d_y + math.sin(clavicle) * d_z
    # min/max keep NaN (a frame without an estimate) NaN, as in kinescore.model.derived
    return math.acos(min(max(-vertical, -1.0), 1.0))


def _thorax_in_the_room(pelvis: float, lumbar: float) -> float:
    # The pelvis's and the lumbar's angle about the same axis: their sum is the thorax's tilt in the room
    # about it, exact for the tilt (first in both Euler sequences) to first order in the list and bending,
    # and for the sideways tilt to first order in the lumbar extension and the pelvis rotation between them.
    return pelvis + lumbar


def _arm(suffix: str) -> tuple[str, ...]:
    return tuple(f"{n}_{suffix}" for n in ("arm_flex", "arm_add", "arm_rot", "elbow_flex", "clavicle_elev"))


# name -> (the coordinates it is computed from, the function of those coordinates in radians)
EXERCISE_DERIVED: dict[str, tuple[tuple[str, ...], Callable[..., float]]] = {
    "forearm_elevation_r": (_arm("r"), _forearm_elevation),
    "forearm_elevation_l": (_arm("l"), _forearm_elevation),
    "trunk_tilt": (("pelvis_tilt", "lumbar_extension"), _thorax_in_the_room),
    "trunk_side_tilt": (("pelvis_list", "lumbar_bending"), _thorax_in_the_room),
}
# Every derived angle a profile may name: the model's and the exercise step's.
ALL_DERIVED: dict[str, tuple[tuple[str, ...], Callable[..., float]]] = {**DERIVED_ANGLES, **EXERCISE_DERIVED}


def all_derived_angles(angles: Mapping[str, float], names: tuple[str, ...] | None = None) -> dict[str, float]:
    """The derived angles (radians) named (all by default) that are computable from `angles` (radians)."""
    out = {}
    for name in ALL_DERIVED if names is None else names:
        sources, function = ALL_DERIVED[name]
        if all(s in angles for s in sources):
            out[name] = function(*(angles[s] for s in sources))
    return out
