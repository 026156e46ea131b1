"""The hinge-angle pseudo-measurement: a knee's or an elbow's flexion measured as the raw Kinect angle at it.

The Kinect may lose a limb's direction (a leg raised towards the camera: a knee put 40 cm above or beside
the hip; an arm moving across the body) and still keep its bend: the angle between the segments either side
of the hinge, from three tracked joint centres, needs neither the limb's direction nor its segment lengths.
`HingeAngles` measures each hinge coordinate towards that raw angle, a scalar Kalman update of one state
component (a soft constraint as a pseudo-measurement: Simon 2010, "Kalman filtering with state constraints:
a survey of linear and nonlinear algorithms", IET Control Theory Appl. 4:1303). `knee_angles` and
`elbow_angles` build it for the legs (FilterTuning.knee_angle_sd_deg) and the arms (elbow_angle_sd_deg).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinescore.filter.kernels import coordinates_update
from kinescore.filter.tuning import FilterTuning
from kinescore.model import BodyModel
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES, N_JOINT_CENTRES

SIDES = (("Right", "r"), ("Left", "l"))


def chain_rows(joints: tuple[str, str, str]) -> np.ndarray:
    """(2, 3) the joint-centre rows of `joints` (e.g. Hip, Knee, Ankle) on the right and the left side."""
    return np.array(
        [[MODEL_JOINT_CENTRES.index(f"{joint}{side}") for joint in joints] for side, _ in SIDES], dtype=np.intp
    )


@njit(cache=True, error_model="numpy")
def hinge_cosine(centres: np.ndarray, proximal: int, hinge: int, distal: int) -> float:
    """The cosine of the angle at centre `hinge` between the segments to `proximal` and `distal` (rows of
    `centres` (15, 3)), clipped to [-1, 1]; NaN if one of them is missing. The flexion is π − its arccos.

    The sums are in the order numpy's einsum and norm gave them (the dot product's x, z, then y terms):
    the cosine is the one the numpy formulation computed, bit for bit."""
    u0, u1, u2 = (
        centres[proximal, 0] - centres[hinge, 0],
        centres[proximal, 1] - centres[hinge, 1],
        centres[proximal, 2] - centres[hinge, 2],
    )
    l0, l1, l2 = (
        centres[distal, 0] - centres[hinge, 0],
        centres[distal, 1] - centres[hinge, 1],
        centres[distal, 2] - centres[hinge, 2],
    )
    dot = (u0 * l0 + u2 * l2) + u1 * l1
    cosine = dot / (math.sqrt(u0 * u0 + u1 * u1 + u2 * u2) * math.sqrt(l0 * l0 + l1 * l1 + l2 * l2))
    if cosine > 1.0:
        return 1.0
    if cosine < -1.0:
        return -1.0
    return cosine


@njit(cache=True)
def believed_hinge_cosines(
    centres: np.ndarray,
    usable: np.ndarray,
    inferred: np.ndarray,
    excluded: np.ndarray,
    chains: np.ndarray,
    out: np.ndarray,
) -> None:
    """`out` (n,) ← each chain's `hinge_cosine` where its three centres are usable, none inferred and none
    `excluded`; NaN elsewhere."""
    for k in range(chains.shape[0]):
        believed = True
        for j in range(3):
            c = chains[k, j]
            believed = believed and usable[c] and not inferred[c] and not excluded[c]
        out[k] = hinge_cosine(centres, chains[k, 0], chains[k, 1], chains[k, 2]) if believed else np.nan


@njit(cache=True)
def angles_only_update(
    x: np.ndarray, p: np.ndarray, coordinates: np.ndarray, values: np.ndarray, variance: float, n_coords: int
) -> None:
    """Each `coordinates[k]` measured at `values[k]` (NaN: not measured), in turn, with a gain that is the Kalman
    gain except on the motion rows (n_coords..3 n_coords: the velocities and accelerations), which get none; P by
    the Joseph form, which holds for any gain: P − K pᵀ − p Kᵀ + S K Kᵀ (p = P's column of the coordinate,
    S = p_c + variance), symmetric by construction."""
    size = x.size
    gain, column = np.empty(size), np.empty(size)
    for k in range(coordinates.size):
        if not np.isfinite(values[k]):
            continue
        c = coordinates[k]
        s = p[c, c] + variance
        innovation = values[k] - x[c]
        for i in range(size):
            column[i] = p[i, c]
            gain[i] = 0.0 if n_coords <= i < 3 * n_coords else column[i] / s
        for i in range(size):
            x[i] += gain[i] * innovation
        for i in range(size):
            for j in range(size):
                p[i, j] += s * gain[i] * gain[j] - gain[i] * column[j] - column[i] * gain[j]


class HingeAngles:
    """Per chain whose three centres are tracked (none inferred, none excluded), a scalar update of its hinge
    coordinate towards the raw angle, with SD `sd_deg`; with `moves_motion` False the angles alone are corrected
    (FilterTuning.bend_moves_motion)."""

    def __init__(
        self,
        kin: BodyModel,
        chains: np.ndarray,
        coordinates: tuple[str, ...],
        sd_deg: float,
        moves_motion: bool = True,
    ) -> None:
        if len(coordinates) != len(chains):
            raise ValueError(f"HingeAngles: {len(chains)} chains but {len(coordinates)} coordinates {coordinates}")
        self.variance = float(np.radians(sd_deg) ** 2)
        self.moves_motion = moves_motion
        self.n_coords = kin.n_coords
        self.chains = chains
        self.coordinates = np.array([kin.index(name) for name in coordinates], dtype=np.int64)
        self.measured = np.full(len(chains), np.nan)
        self._none_excluded = np.zeros(N_JOINT_CENTRES, dtype=np.bool_)
        self._cosines = np.empty(len(chains))

    def measure(
        self, centres: np.ndarray, usable: np.ndarray, inferred: np.ndarray, excluded: np.ndarray | None = None
    ) -> None:
        """This frame's raw angles (before the update) into `measured`; `excluded`: centres not to be believed
        (e.g. an ankle put at its foot's place), None = none."""
        excluded = self._none_excluded if excluded is None else excluded
        believed_hinge_cosines(centres, usable, inferred, excluded, self.chains, self._cosines)
        # numpy's arccos, not libm's: numpy's SIMD arccos (AVX-512 here) differs from libm's acos in the
        # last bit on ~10 % of inputs, and on the shoulder profiles that bit grew to 1e-8 rad over a UI-PRMD
        # recording (measured); this keeps the angles those profiles were tuned with, bit for bit.
        np.subtract(np.pi, np.arccos(self._cosines), out=self.measured)

    def update(self, x: np.ndarray, p: np.ndarray) -> None:
        """The measured hinges' pseudo-measurements, in place on the posterior (x, P): H = the coordinate's unit row.

        With moves_motion False the velocities and accelerations get no gain: on the UI-PRMD hurdle step the Kinect's
        bend jumps for one frame as the thigh passes 60-90° (71 → 140 → 95°), and the full gain gave that jump to the
        knee's speed, which carried the knee 10-24° past the raw bend for the next 4-6 frames (docs/filter.md)."""
        if self.moves_motion:
            coordinates_update(x, p, self.coordinates, self.measured, self.variance)
        else:
            angles_only_update(x, p, self.coordinates, self.measured, self.variance, self.n_coords)


def knee_angles(kin: BodyModel, tuning: FilterTuning) -> HingeAngles:
    """The knees' hip-knee-ankle pseudo-measurement (FilterTuning.knee_angle_sd_deg): the Kinect keeps a raised
    leg's bend where it loses its direction (docs/filter.md, "Real Kinect legs, round 2")."""
    if tuning.knee_angle_sd_deg is None:
        raise ValueError("knee_angles needs tuning.knee_angle_sd_deg (None turns the prior off)")
    chains = chain_rows(("Hip", "Knee", "Ankle"))
    knees = tuple(f"knee_angle_{s}" for _, s in SIDES)
    return HingeAngles(kin, chains, knees, tuning.knee_angle_sd_deg, tuning.bend_moves_motion)


def elbow_angles(kin: BodyModel, tuning: FilterTuning) -> HingeAngles:
    """The elbows' shoulder-elbow-wrist pseudo-measurement (FilterTuning.elbow_angle_sd_deg). An arm behind the
    trunk (filter.occlusion) has its elbow and wrist unusable by then, so it gets none."""
    if tuning.elbow_angle_sd_deg is None:
        raise ValueError("elbow_angles needs tuning.elbow_angle_sd_deg (None turns the prior off)")
    chains = chain_rows(("Shoulder", "Elbow", "Wrist"))
    elbows = tuple(f"elbow_flex_{s}" for _, s in SIDES)
    return HingeAngles(kin, chains, elbows, tuning.elbow_angle_sd_deg, tuning.bend_moves_motion)
