"""Names people read for the model's coordinates and derived angles: `knee_angle_r` → "Right knee flexion".

The code names are OpenSim's (and stay in every file and message); reports, cues and other text meant
for a therapist or a patient use these instead. A name not in the table is shown as its code name with
the underscores turned into spaces, so a new coordinate is never hidden, only less polished.
"""

from __future__ import annotations

# Code name without its side suffix -> what the angle measures (a positive value's motion).
_MOTIONS: dict[str, str] = {
    "pelvis_tx": "pelvis forward position",
    "pelvis_ty": "pelvis height",
    "pelvis_tz": "pelvis sideways position",
    "pelvis_tilt": "pelvis tilt",
    "pelvis_list": "pelvis side tilt",
    "pelvis_rotation": "pelvis rotation",
    "hip_flexion": "hip flexion",
    "hip_adduction": "hip adduction",
    "hip_rotation": "hip rotation",
    "knee_angle": "knee flexion",
    "ankle_angle": "ankle dorsiflexion",
    "lumbar_extension": "trunk extension",
    "lumbar_bending": "trunk side bending",
    "lumbar_rotation": "trunk rotation",
    "clavicle_elev": "shoulder girdle elevation",
    "arm_flex": "shoulder flexion",
    "arm_add": "shoulder adduction",
    "arm_rot": "shoulder rotation",
    "elbow_flex": "elbow flexion",
    "shoulder_elevation": "arm elevation",
    "forearm_elevation": "forearm elevation",
}
_SIDES = {"_r": "Right", "_l": "Left"}
_TRANSLATIONS = ("pelvis_tx", "pelvis_ty", "pelvis_tz")


def side_of(name: str) -> str | None:
    """'right' / 'left' for a sided coordinate, None for a midline one."""
    for suffix, side in _SIDES.items():
        if name.endswith(suffix) and name[: -len(suffix)] in _MOTIONS:
            return side.lower()
    return None


def human_name(name: str) -> str:
    """A coordinate or derived angle as a therapist reads it, capitalised: "Right knee flexion"."""
    for suffix, side in _SIDES.items():
        base = name[: -len(suffix)]
        if name.endswith(suffix) and base in _MOTIONS:
            return f"{side} {_MOTIONS[base]}"
    text = _MOTIONS.get(name, name.replace("_", " "))
    return text[:1].upper() + text[1:]


def unit_of(name: str) -> str:
    """The unit people read a coordinate in: metres for the pelvis position, degrees for every angle."""
    return "m" if name in _TRANSLATIONS else "°"
