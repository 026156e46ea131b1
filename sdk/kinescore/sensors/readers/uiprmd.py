"""Reader for UI-PRMD Kinect recordings (Vakanski et al., Data 2018), segmented repetitions.

A repetition is two comma-separated files of 22 joints x 3 values per frame (30 Hz, no header):
- .../Kinect/Positions/mXX_sYY_eZZ_positions[_inc].txt[.gz]: joint 0 (Waist) is the absolute
  position in cm; every other joint is its bone offset from the parent, in the parent's frame (cm);
- .../Kinect/Angles/mXX_sYY_eZZ_angles[_inc].txt[.gz]: per joint, Euler angles in degrees relative
  to the parent, R = Rz(c3) Ry(c2) Rx(c1).
Absolute positions follow the full chain: pos[j] = Rchain[parent] offset[j] + pos[parent],
Rchain[j] = Rchain[parent] R(angle[j]), Rchain[root] = R(angle[root]).

The data's world frame has the subject at z ~ -2.4 m facing +z, left on +x; Kinect camera space has
the subject at +z facing the sensor (-z) with their right on +x, so positions are turned 180 degrees
about y: (x, y, z) -> (-x, y, -z). How the 22 joints were matched to the 25 Kinect joints, and the
check against the Vicon markers of the same repetitions, is written down in docs/formats.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kinescore.sensors.frame import Recording, RecordingError
from kinescore.sensors.kinect import KINECT_INDEX, N_KINECT_JOINTS, TrackingState
from kinescore.sensors.readers._common import (
    evenly_timed_recording,
    parse_numeric_rows,
    read_lines,
)
from kinescore.sensors.readers.uiprmd_layout import EXTENSIONS, parse_file_name

RATE_HZ = 30.0
CM_TO_M = 0.01
UIPRMD_JOINTS: tuple[str, ...] = (
    "Waist", "Spine", "Chest", "Neck", "Head", "Head tip",
    "Left collar", "Left upper arm", "Left forearm", "Left hand",
    "Right collar", "Right upper arm", "Right forearm", "Right hand",
    "Left upper leg", "Left lower leg", "Left foot", "Left toes",
    "Right upper leg", "Right lower leg", "Right foot", "Right toes",
)  # fmt: skip
N_UIPRMD_JOINTS = len(UIPRMD_JOINTS)
PARENTS: tuple[int, ...] = (-1, 0, 1, 2, 3, 4, 2, 6, 7, 8, 2, 10, 11, 12, 0, 14, 15, 16, 0, 18, 19, 20)
N_COLUMNS = 3 * N_UIPRMD_JOINTS
# (x, y, z) of the data's world frame -> Kinect camera space: a half turn about the vertical.
WORLD_TO_CAMERA = np.diag([-1.0, 1.0, -1.0])

# Kinect v2 joint <- UI-PRMD joint. Each UI-PRMD joint sits at the start of its named segment
# ("upper arm" = shoulder centre, "forearm" = elbow, "hand" = wrist, "upper leg" = hip, ...).
# The per-frame bone lengths show which joints are measured: Head tip's offset varies frame to
# frame and sits ~23 cm above the chest (Kinect's Head ~20 cm above SpineShoulder), while Neck and
# Head are template joints at fixed 0.7 cm and 7.1 cm above the chest (Kinect's Neck ~6 cm).
KINECT_FROM_UIPRMD: dict[str, str] = {
    "SpineBase": "Waist",
    "SpineMid": "Spine",
    "SpineShoulder": "Chest",
    "Neck": "Head",
    "Head": "Head tip",
    "ShoulderLeft": "Left upper arm",
    "ElbowLeft": "Left forearm",
    "WristLeft": "Left hand",
    "ShoulderRight": "Right upper arm",
    "ElbowRight": "Right forearm",
    "WristRight": "Right hand",
    "HipLeft": "Left upper leg",
    "KneeLeft": "Left lower leg",
    "AnkleLeft": "Left foot",
    "FootLeft": "Left toes",
    "HipRight": "Right upper leg",
    "KneeRight": "Right lower leg",
    "AnkleRight": "Right foot",
    "FootRight": "Right toes",
}
# Joints placed by a fixed template offset rather than a per-frame measured bone.
INFERRED_JOINTS: frozenset[str] = frozenset({"Neck", "FootLeft", "FootRight"})
_KINECT_ROWS = np.array([KINECT_INDEX[k] for k in KINECT_FROM_UIPRMD], dtype=np.intp)
_UIPRMD_ROWS = np.array([UIPRMD_JOINTS.index(u) for u in KINECT_FROM_UIPRMD.values()], dtype=np.intp)


def _column_name(column: int) -> str:
    joint, axis = divmod(column, 3)
    return f"column {column + 1} ({UIPRMD_JOINTS[joint]} {'xyz'[axis]})"


def angles_path_for(positions_path: str | Path) -> Path:
    """The Angles file of a repetition, given its Positions file (plain or .gz, either accepted)."""
    positions_path = Path(positions_path)
    parsed = parse_file_name(positions_path.name)
    if parsed is None or parsed.kind != "positions":
        if parsed is not None:
            raise RecordingError(str(positions_path), "this is a UI-PRMD angles file; give the positions file")
        raise RecordingError(
            str(positions_path), "not a UI-PRMD positions file name (mXX_sYY_eZZ_positions[_inc].txt[.gz])"
        )
    folder = positions_path.parent
    angles_folder = folder.parent / "Angles" if folder.name == "Positions" else folder
    name = parsed.repetition.file_stem("angles")
    candidates = [angles_folder / f"{name}{ext}" for ext in (parsed.extension, *EXTENSIONS)]
    for candidate in dict.fromkeys(candidates):
        if candidate.is_file():
            return candidate
    raise RecordingError(str(positions_path), f"the matching angles file {candidates[0]} does not exist")


def _read_table(path: Path) -> tuple[np.ndarray, list[int]]:
    source = str(path)
    table, line_numbers = parse_numeric_rows(
        source, read_lines(path), N_COLUMNS, delimiter=",", column_name=_column_name
    )
    bad = ~np.isfinite(table)
    if bad.any():
        row, column = (int(i) for i in np.argwhere(bad)[0])
        raise RecordingError(
            source,
            f"{_column_name(column)}: NaN is not allowed in UI-PRMD data (it would spread to every joint below it)",
            line_numbers[row],
        )
    return table.reshape(len(table), N_UIPRMD_JOINTS, 3), line_numbers


def chain_positions(offsets_cm: np.ndarray, angles_deg: np.ndarray) -> np.ndarray:
    """(n, 22, 3) root position + bone offsets and (n, 22, 3) Euler angles -> (n, 22, 3) absolute, cm.

    The full chain: every joint's offset is turned by the accumulated rotation of all its ancestors.
    """
    # Imported here: scipy.spatial costs 0.2 s, and `import kinescore` reaches this module.
    from scipy.spatial.transform import Rotation

    n = len(offsets_cm)
    # scipy's intrinsic "ZYX" with angles (c3, c2, c1) is Rz(c3) Ry(c2) Rx(c1).
    local = Rotation.from_euler("ZYX", angles_deg[:, :, ::-1].reshape(-1, 3), degrees=True)
    local_matrices = local.as_matrix().reshape(n, N_UIPRMD_JOINTS, 3, 3)
    chained = np.empty_like(local_matrices)
    absolute = np.empty_like(offsets_cm)
    for joint, parent in enumerate(PARENTS):
        if parent < 0:
            chained[:, joint] = local_matrices[:, joint]
            absolute[:, joint] = offsets_cm[:, joint]
        else:
            chained[:, joint] = chained[:, parent] @ local_matrices[:, joint]
            absolute[:, joint] = np.einsum("nij,nj->ni", chained[:, parent], offsets_cm[:, joint]) + absolute[:, parent]
    return absolute


def read_uiprmd(path: str | Path, angles_path: str | Path | None = None, rate_hz: float = RATE_HZ) -> Recording:
    """Read one UI-PRMD Kinect repetition from its positions file (the angles file is found beside it)."""
    positions_path = Path(path)
    angles_file = Path(angles_path) if angles_path is not None else angles_path_for(positions_path)
    offsets, _ = _read_table(positions_path)
    angles, angle_lines = _read_table(angles_file)
    if len(angles) != len(offsets):
        raise RecordingError(
            str(angles_file),
            f"has {len(angles)} frames but the positions file {positions_path.name} has {len(offsets)}",
            angle_lines[-1] if len(angles) > len(offsets) else None,
        )
    absolute_m = chain_positions(offsets, angles) @ WORLD_TO_CAMERA.T * CM_TO_M
    n = len(offsets)
    positions = np.full((n, N_KINECT_JOINTS, 3), np.nan)
    positions[:, _KINECT_ROWS] = absolute_m[:, _UIPRMD_ROWS]
    tracking = np.full((n, N_KINECT_JOINTS), TrackingState.NOT_TRACKED, dtype=np.int8)
    for kinect_name in KINECT_FROM_UIPRMD:
        inferred = kinect_name in INFERRED_JOINTS
        tracking[:, KINECT_INDEX[kinect_name]] = TrackingState.INFERRED if inferred else TrackingState.TRACKED
    metadata = {"angles_file": str(angles_file), "units_in_file": "cm"}
    return evenly_timed_recording(str(positions_path), "uiprmd", positions, tracking, rate_hz, metadata)


def looks_like_uiprmd(path: Path, first_line: str) -> bool:
    parsed = parse_file_name(path.name)
    return (parsed is not None and parsed.kind == "positions") or len(first_line.split(",")) == N_COLUMNS
