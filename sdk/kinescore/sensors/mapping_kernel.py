"""The compiled half of `sensors.mapping.model_measurement`: the 15 model joint centres gathered from the
Kinect's 25 joints, changed to the model's axes, with their tracking states, in one call per frame (or per
stack of frames). A module of its own so that `kinescore.sensors` imports without numba."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def centres_and_states(
    positions: np.ndarray,
    tracking: np.ndarray,
    kinect_of_centre: np.ndarray,
    rotation: np.ndarray,
    not_tracked: int,
    centres: np.ndarray,
    states: np.ndarray,
) -> None:
    """`model_measurement` of (n, 25, 3) frames in one compiled call (a live service's every frame: the
    numpy formulation was ~8 small calls), into `centres` (n, 15, 3) and `states` (n, 15), which the caller
    allocates (an array a compiled function returns costs a call back into Python to box it). The same
    numbers as `camera_to_model` of the gathered joints: `rotation` is a signed permutation, so each
    product is exact and the sum of one value and two zeros is the same in any order or with FMA, NaN
    included; the sum starts from +0 as matmul's does (three −0 products give +0)."""
    n, c = positions.shape[0], kinect_of_centre.size
    for f in range(n):
        for i in range(c):
            k = kinect_of_centre[i]
            x, y, z = positions[f, k, 0], positions[f, k, 1], positions[f, k, 2]
            finite = True
            for axis in range(3):
                value = 0.0 + x * rotation[axis, 0] + y * rotation[axis, 1] + z * rotation[axis, 2]
                centres[f, i, axis] = value
                finite = finite and np.isfinite(value)
            states[f, i] = tracking[f, k] if finite else not_tracked
