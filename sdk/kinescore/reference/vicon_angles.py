"""UI-PRMD's own Vicon joint angles (`Vicon/Angles`): the columns that are identified, read as model angles.

The files have 117 columns, 39 (x, y, z) triplets in degrees, order and meaning undocumented. The
triplets below were identified by data (docs/reference.md § UI-PRMD's Vicon angles): over all 200
shared repetitions (s01, s02, m01-m10), each component of each triplet was correlated with the
three-point angles of the marker-based joint centres (`reference.three_point`); the best match of
each angle, its Pearson r and the pooled RMSD are:

| angle | triplet.component (0-based) | r | RMSD ° |
|---|---|---|---|
| hip_flexion_l / _r | 15.0 / 16.0 | 1.000 / 0.994 | 1.2 / 4.4 |
| knee_angle_l / _r | 19.0 / 20.0 | 0.995 / 0.991 | 7.2 / 7.6 |
| shoulder (elevation-like) l / r | 27.1 / 28.1 | 0.998 / 0.992 | 13.2 / 10.6 (an Euler angle, biased) |
| elbow_flex_l / _r | 29.0 / 30.0 | 0.979 / 0.977 | 13.5 / 10.0 |

Left comes first in every pair, as in Plug-in Gait's outputs; the hip, knee and elbow angles are
Plug-in Gait's flexion (first component, positive in flexion). The shoulder triplets are Euler angles
of the humerus in the thorax, so only their correlation is used, not their values.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np

N_COLUMNS = 117
# model angle -> (triplet, component) of the file, 0-based; values in degrees, same sign as the model's.
VICON_ANGLE_COLUMNS: dict[str, tuple[int, int]] = {
    "hip_flexion_l": (15, 0),
    "hip_flexion_r": (16, 0),
    "knee_angle_l": (19, 0),
    "knee_angle_r": (20, 0),
    "elbow_flex_l": (29, 0),
    "elbow_flex_r": (30, 0),
}


def vicon_angles_from_table(table: np.ndarray) -> dict[str, np.ndarray]:
    """(n, 117) Vicon angles table (degrees) -> {model angle: (n,) radians} for the identified columns."""
    table = np.asarray(table, dtype=float)
    if table.ndim != 2 or table.shape[1] != N_COLUMNS:
        raise ValueError(f"expected (n_frames, {N_COLUMNS}) Vicon angles, got {table.shape}")
    return {name: np.radians(table[:, 3 * t + c]) for name, (t, c) in VICON_ANGLE_COLUMNS.items()}


def read_vicon_angles(path: str | Path) -> dict[str, np.ndarray]:
    """A UI-PRMD Vicon angles file (.txt or .txt.gz) -> the identified angles (radians, per frame)."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as handle:
        return vicon_angles_from_table(np.loadtxt(handle, delimiter=",", ndmin=2))
