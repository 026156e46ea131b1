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

import numpy as np

from kinescore.filter.kernels import coordinate_update
from kinescore.filter.tuning import FilterTuning
from kinescore.model import BodyModel
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

SIDES = (("Right", "r"), ("Left", "l"))


def chain_rows(joints: tuple[str, str, str]) -> np.ndarray:
    """(2, 3) the joint-centre rows of `joints` (e.g. Hip, Knee, Ankle) on the right and the left side."""
    return np.array(
        [[MODEL_JOINT_CENTRES.index(f"{joint}{side}") for joint in joints] for side, _ in SIDES], dtype=np.intp
    )


def raw_hinge_angles(centres: np.ndarray, chains: np.ndarray) -> np.ndarray:
    """(n,) each chain's flexion at its middle centre (rad, 0 = straight) from its three centres; NaN if one is missing."""
    proximal, hinge, distal = (centres[chains[:, k]] for k in range(3))
    upper, lower = proximal - hinge, distal - hinge
    with np.errstate(invalid="ignore", divide="ignore"):
        cosine = np.einsum("ij,ij->i", upper, lower) / (np.linalg.norm(upper, axis=1) * np.linalg.norm(lower, axis=1))
    return np.pi - np.arccos(np.clip(cosine, -1.0, 1.0))


class HingeAngles:
    """Per chain whose three centres are tracked (none inferred, none excluded), a scalar update of its hinge
    coordinate towards the raw angle, with SD `sd_deg`."""

    def __init__(self, kin: BodyModel, chains: np.ndarray, coordinates: tuple[str, ...], sd_deg: float) -> None:
        if len(coordinates) != len(chains):
            raise ValueError(f"HingeAngles: {len(chains)} chains but {len(coordinates)} coordinates {coordinates}")
        self.variance = float(np.radians(sd_deg) ** 2)
        self.chains = chains
        self.coordinates = np.array([kin.index(name) for name in coordinates], dtype=np.intp)
        self.measured = np.full(len(chains), np.nan)

    def measure(
        self, centres: np.ndarray, usable: np.ndarray, inferred: np.ndarray, excluded: np.ndarray | None = None
    ) -> None:
        """This frame's raw angles (before the update); `excluded`: centres not to be believed (e.g. an ankle put
        at its foot's place), None = none."""
        chains = self.chains
        believed = usable[chains].all(axis=1) & ~inferred[chains].any(axis=1)
        if excluded is not None:
            believed &= ~excluded[chains].any(axis=1)
        self.measured = np.where(believed, raw_hinge_angles(centres, chains), np.nan)

    def update(self, x: np.ndarray, p: np.ndarray) -> None:
        """The measured hinges' pseudo-measurements, in place on the posterior (x, P): H = the coordinate's unit row."""
        for coordinate, angle in zip(self.coordinates, self.measured, strict=True):
            if np.isfinite(angle):
                coordinate_update(x, p, int(coordinate), float(angle), self.variance)


def knee_angles(kin: BodyModel, tuning: FilterTuning) -> HingeAngles:
    """The knees' hip-knee-ankle pseudo-measurement (FilterTuning.knee_angle_sd_deg): the Kinect keeps a raised
    leg's bend where it loses its direction (docs/filter.md, "Real Kinect legs, round 2")."""
    if tuning.knee_angle_sd_deg is None:
        raise ValueError("knee_angles needs tuning.knee_angle_sd_deg (None turns the prior off)")
    chains = chain_rows(("Hip", "Knee", "Ankle"))
    return HingeAngles(kin, chains, tuple(f"knee_angle_{s}" for _, s in SIDES), tuning.knee_angle_sd_deg)


def elbow_angles(kin: BodyModel, tuning: FilterTuning) -> HingeAngles:
    """The elbows' shoulder-elbow-wrist pseudo-measurement (FilterTuning.elbow_angle_sd_deg). An arm behind the
    trunk (filter.occlusion) has its elbow and wrist unusable by then, so it gets none."""
    if tuning.elbow_angle_sd_deg is None:
        raise ValueError("elbow_angles needs tuning.elbow_angle_sd_deg (None turns the prior off)")
    chains = chain_rows(("Shoulder", "Elbow", "Wrist"))
    return HingeAngles(kin, chains, tuple(f"elbow_flex_{s}" for _, s in SIDES), tuning.elbow_angle_sd_deg)
