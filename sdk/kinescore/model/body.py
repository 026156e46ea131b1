"""The whole-body kinematic model on Pinocchio: coordinates and segment lengths -> the 15 joint centres.

Every coordinate is a 1-DoF Pinocchio joint (revolute for angles, prismatic for the pelvis position),
and every segment length is a prismatic joint along the segment's axis, so that one call to
Pinocchio's Jacobian gives the derivative of the joint centres with respect to angles and lengths
alike. Two lengths are shared by the left and right sides (pelvis half-width, clavicle); the
parameter -> Pinocchio configuration map `q_pin = params[pin_source]` takes care of that, and the
Jacobian columns of a shared length are summed.

Parameters are ordered [coordinates (n_coords), lengths (n_lengths)]; positions are (15, 3) in the
model's world frame (kinescore.sensors.mapping).

`BodyModel(shoulder="exp")` is the filter's model: each shoulder is one Pinocchio spherical joint whose
three parameters are exponential coordinates (kinescore.model.shoulder), not the Z-X-Y angles, so
that the shoulder has no singularity in its range of motion; `reported(params)` gives the OpenSim
angles. The parameter vector keeps its size, order and names.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, sin

import numpy as np
import pinocchio as pin
from numba import njit

from kinescore.model.coordinates import (
    COORDINATES_BY_NAME,
    DEFAULT_HEIGHT_M,
    DEFAULT_VARIANT,
    HIP_FORWARD_ANGLE_RAD,
    LENGTH_NAMES,
    LUMBAR_EXTENSIONS,
    MODEL_VARIANTS,
    PAPER_COORDINATES,
    PELVIS_POSITION,
    SEGMENTS,
    THETA_ALIASES,
    Coordinate,
)
from kinescore.model.shoulder import (
    configuration,
    euler_from_rotation,
    parameter_jacobian,
    report,
    rotation_from_euler,
    vector_from_rotation,
)
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

SHOULDER_CHARTS = ("euler", "exp")
ARM_TRIPLE = ("arm_flex", "arm_add", "arm_rot")


@njit(cache=True)
def _centres_and_jacobian(
    joint_jacobian: np.ndarray,
    q: np.ndarray,
    support: np.ndarray,
    prismatic: np.ndarray,
    source: np.ndarray,
    n_params: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint centres (c, 3) and their Jacobian (3c, n_params) from Pinocchio's world-frame joint twists.

    A centre is the sum of the prismatic steps that support it (every joint sits at the end of the
    previous segment, with no fixed offset); its velocity is v_O + ω × p summed over the supporting
    joints; a shared length's two Pinocchio columns add up in its parameter column. Compiled (numba):
    as numpy this was ~10 small calls and 15 µs of Python overhead for ~7 k flops.
    """
    n_centres, nv = support.shape
    positions = np.zeros((n_centres, 3))
    for k in range(n_centres):
        for j in range(nv):
            if support[k, j] and prismatic[j]:
                for a in range(3):
                    positions[k, a] += joint_jacobian[a, j] * q[j]
    jacobian = np.zeros((3 * n_centres, n_params))
    for k in range(n_centres):
        x, y, z = positions[k, 0], positions[k, 1], positions[k, 2]
        for j in range(nv):
            if support[k, j]:
                wx, wy, wz = joint_jacobian[3, j], joint_jacobian[4, j], joint_jacobian[5, j]
                column = source[j]
                jacobian[3 * k, column] += joint_jacobian[0, j] + wy * z - wz * y
                jacobian[3 * k + 1, column] += joint_jacobian[1, j] + wz * x - wx * z
                jacobian[3 * k + 2, column] += joint_jacobian[2, j] + wx * y - wy * x
    return positions, jacobian


_AXES = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]), "Z": np.array([0.0, 0.0, 1.0])}


def _axis(spec: str) -> np.ndarray:
    return (-1.0 if spec[0] == "-" else 1.0) * _AXES[spec[1]]


@dataclass(frozen=True)
class Kinematics:
    positions: np.ndarray  # (15, 3)
    jacobian: np.ndarray  # (45, n_params): d positions.ravel() / d params


class BodyModel:
    """The kinematic model (about 1.5 ms to build). Not thread-safe: one Pinocchio Data and scratch buffers."""

    def __init__(self, variant: str = DEFAULT_VARIANT, shoulder: str = "euler") -> None:
        if variant not in MODEL_VARIANTS:
            raise ValueError(f"unknown model variant {variant!r}; known: {', '.join(MODEL_VARIANTS)}")
        if shoulder not in SHOULDER_CHARTS:
            raise ValueError(f"unknown shoulder chart {shoulder!r}; known: {', '.join(SHOULDER_CHARTS)}")
        self.variant = variant
        self.shoulder = shoulder
        extensions = {c.name: c for c in LUMBAR_EXTENSIONS}
        self.coordinates: tuple[Coordinate, ...] = (
            PELVIS_POSITION + PAPER_COORDINATES + tuple(extensions[n] for n in MODEL_VARIANTS[variant])
        )
        self.coordinate_names: tuple[str, ...] = tuple(c.name for c in self.coordinates)
        self.length_names: tuple[str, ...] = LENGTH_NAMES
        self.n_coords = len(self.coordinates)
        self.n_lengths = len(self.length_names)
        self.n_params = self.n_coords + self.n_lengths
        self.lower = np.array([c.lower for c in self.coordinates])
        self.upper = np.array([c.upper for c in self.coordinates])
        self.rotation_mask = np.array([c.is_rotation for c in self.coordinates])
        self._index = {n: i for i, n in enumerate(self.coordinate_names)}
        self._length_index = {n: i for i, n in enumerate(self.length_names)}
        self._build()

    # --- names -----------------------------------------------------------------------------
    def index(self, name: str) -> int:
        """Index of a coordinate by OpenSim name or by the paper's alias `theta<N>` (e.g. theta7)."""
        key = THETA_ALIASES.get(name, name)
        if key not in self._index:
            if key in COORDINATES_BY_NAME:
                raise KeyError(f"coordinate {name!r} is not in model variant {self.variant!r}")
            raise KeyError(f"unknown coordinate {name!r}")
        return self._index[key]

    def length_index(self, name: str) -> int:
        return self._length_index[name]

    def default_lengths(self, height_m: float = DEFAULT_HEIGHT_M) -> np.ndarray:
        """Segment lengths from body height by the anthropometric table (model.coordinates.SEGMENTS)."""
        if not (0.5 < height_m < 2.5):
            raise ValueError(f"body height must be in metres (0.5-2.5), got {height_m}")
        return np.array([s.height_fraction * height_m for s in SEGMENTS])

    def neutral(self, height_m: float = DEFAULT_HEIGHT_M) -> np.ndarray:
        """Standing straight, arms along the body, 2 m in front of the camera: a parameter vector."""
        params = np.zeros(self.n_params)
        params[self.index("pelvis_tx")] = -2.0
        params[self.n_coords :] = self.default_lengths(height_m)
        return params

    # --- construction ----------------------------------------------------------------------
    def _build(self) -> None:
        model = pin.Model()
        model.name = f"kinescore_{self.variant}" + ("" if self.shoulder == "euler" else f"_{self.shoulder}")
        # Parameter of each Pinocchio velocity column, in order; a spherical shoulder's three columns
        # (local angular velocity x, y, z) get temporary columns after the parameters, mapped to the
        # parameters by the exponential map's Jacobian in `kinematics`.
        source: list[int] = []
        spherical: list[tuple[int, tuple[int, int, int], np.ndarray, int]] = []
        frames: dict[str, int] = {}
        identity = pin.SE3.Identity()
        n_c = self.n_coords

        def joint(parent: int, kind: str, axis: np.ndarray, name: str, param: int) -> int:
            revolute = kind == "R"
            jmodel = pin.JointModelRevoluteUnaligned(axis) if revolute else pin.JointModelPrismaticUnaligned(axis)
            jid = model.addJoint(parent, jmodel, identity, name)
            source.append(param)
            return jid

        def coord(parent: int, name: str) -> int:
            c = COORDINATES_BY_NAME[name]
            return joint(parent, "R" if c.is_rotation else "P", _axis(c.axis), name, self._index[name])

        def length(parent: int, axis: np.ndarray, name: str, segment: str) -> int:
            return joint(parent, "P", axis, name, n_c + self._length_index[segment])

        def ball(parent: int, suffix: str) -> int:
            """The shoulder as one spherical joint (exponential coordinates of the Z-X-Y triple's axes)."""
            jid = model.addJoint(parent, pin.JointModelSpherical(), identity, f"shoulder_{suffix}")
            params, signs = self._arm_triple(suffix)
            temporary = self.n_params + 3 * len(spherical)
            source.extend(range(temporary, temporary + 3))
            spherical.append((jid, params, signs, temporary))
            return jid

        def centre(jid: int, name: str) -> None:
            frames[name] = model.addFrame(pin.Frame(name, jid, identity, pin.FrameType.OP_FRAME))

        def limb(
            root: int,
            suffix: str,
            ball_names: tuple[str, str, str],
            upper: str,
            middle: str,
            hinge: str,
            lower: str,
            end: str,
        ) -> None:
            """A Z-X-Y ball joint, a hanging segment to the middle centre, a hinge, a segment to the end centre."""
            j = root
            if ball_names == ARM_TRIPLE and self.shoulder == "exp":
                j = ball(j, suffix)
            else:
                for name in ball_names:
                    j = coord(j, f"{name}_{suffix}")
            j = length(j, -_AXES["Y"], f"{upper}_length_{suffix}", f"{upper}_{suffix}")
            centre(j, middle)
            j = coord(j, f"{hinge}_{suffix}")
            j = length(j, -_AXES["Y"], f"{lower}_length_{suffix}", f"{lower}_{suffix}")
            centre(j, end)

        j = 0
        for name in ("pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_tilt", "pelvis_list", "pelvis_rotation"):
            j = coord(j, name)
        pelvis = j
        centre(pelvis, "SpineBase")

        mirror = np.array([1.0, 1.0, -1.0])
        for side, suffix in (("Right", "r"), ("Left", "l")):
            flip = mirror if suffix == "l" else np.ones(3)
            hip_dir = np.array([sin(HIP_FORWARD_ANGLE_RAD), 0.0, cos(HIP_FORWARD_ANGLE_RAD)]) * flip
            j = length(pelvis, hip_dir, f"pelvis_width_{suffix}", "pelvis")
            centre(j, f"Hip{side}")
            limb(
                j,
                suffix,
                ("hip_flexion", "hip_adduction", "hip_rotation"),
                "thigh",
                f"Knee{side}",
                "knee_angle",
                "shank",
                f"Ankle{side}",
            )

        j = coord(pelvis, "lumbar_extension")
        for name in MODEL_VARIANTS[self.variant]:
            j = coord(j, name)
        thorax = length(j, _AXES["Y"], "trunk_length", "trunk")
        centre(thorax, "SpineShoulder")
        head = length(thorax, _AXES["Y"], "neck_length", "neck")
        centre(head, "Head")
        for side, suffix in (("Right", "r"), ("Left", "l")):
            flip = mirror if suffix == "l" else np.ones(3)
            j = coord(thorax, f"clavicle_elev_{suffix}")
            j = length(j, _AXES["Z"] * flip, f"clavicle_length_{suffix}", "clavicle")
            centre(j, f"Shoulder{side}")
            limb(
                j,
                suffix,
                ("arm_flex", "arm_add", "arm_rot"),
                "upper_arm",
                f"Elbow{side}",
                "elbow_flex",
                "forearm",
                f"Wrist{side}",
            )

        self.pin_model = model
        self.pin_data = model.createData()
        self.pin_source = np.array(source, dtype=np.intp)
        # The 1-DoF joints: their configuration index and parameter (q = params there).
        single = [j for j in range(1, model.njoints) if model.joints[j].nq == 1]
        self._single_q = np.array([model.joints[j].idx_q for j in single], dtype=np.intp)
        self._single_v = np.array([model.joints[j].idx_v for j in single], dtype=np.intp)
        self._single_param = self.pin_source[self._single_v]
        # The spherical shoulders, as arrays for the compiled kernels of kinescore.model.shoulder: each one's
        # configuration index, (flexion, adduction, rotation) parameters, axis signs, temporary columns.
        self._spherical = bool(spherical)
        self._ball_q = np.array([model.joints[b[0]].idx_q for b in spherical], dtype=np.intp)
        self._ball_params = np.array([b[1] for b in spherical], dtype=np.intp).reshape(-1, 3)
        self._ball_signs = np.array([b[2] for b in spherical], dtype=float).reshape(-1, 3)
        self._ball_columns = np.array([b[3] for b in spherical], dtype=np.intp)
        self._n_columns = self.n_params + 3 * len(spherical)
        # Limits over all parameters (the shoulders' branch choice of `reported`), and "no previous report".
        self._lower_all = np.concatenate([self.lower, np.full(self.n_lengths, -np.inf)])
        self._upper_all = np.concatenate([self.upper, np.full(self.n_lengths, np.inf)])
        self._no_previous = np.full(self.n_params, np.nan)
        # Every shoulder's Euler triple (parameter indices) and axis signs, in either chart.
        self._arm_triples = [self._arm_triple(side) for side in ("r", "l")]
        # d q_pin / d params: 0/1, with two ones in the columns of shared lengths (Euler shoulders).
        self._pin_to_params = np.zeros((model.nv, self.n_params))
        if not spherical:
            self._pin_to_params[np.arange(model.nv), self.pin_source] = 1.0
        self.frame_ids = [frames[n] for n in MODEL_JOINT_CENTRES]
        # Joint-support masks for the vectorised kinematics below: which Pinocchio joints move each
        # joint centre, and which of those are prismatic (positions are sums of prismatic steps,
        # because every joint sits at the end of the previous segment with no fixed offset).
        support = np.zeros((len(self.frame_ids), model.nv))
        for k, f in enumerate(self.frame_ids):
            for jid in model.supports[model.frames[f].parentJoint]:
                if jid > 0:
                    first = model.joints[jid].idx_v
                    support[k, first : first + model.joints[jid].nv] = 1.0
        prismatic = np.zeros(model.nv, dtype=np.bool_)  # by velocity column
        for j in range(1, model.njoints):
            if model.joints[j].shortname().startswith("JointModelP"):
                prismatic[model.joints[j].idx_v] = True
        self._support = support.astype(np.bool_)
        self._prismatic = prismatic

    def _arm_triple(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        """A shoulder's (flexion, adduction, rotation) parameter indices and its axes' signs against Z, X, Y."""
        names = [f"{name}_{side}" for name in ARM_TRIPLE]
        return (
            np.array([self._index[n] for n in names], dtype=np.intp),
            np.array([_axis(COORDINATES_BY_NAME[n].axis).sum() for n in names]),
        )

    # --- kinematics ------------------------------------------------------------------------
    def pin_configuration(self, params: np.ndarray) -> np.ndarray:
        params = np.asarray(params, dtype=float)
        if not self._spherical:
            return params[self.pin_source]
        return configuration(
            params,
            self.pin_model.nq,
            self._single_q,
            self._single_param,
            self._ball_q,
            self._ball_params,
            self._ball_signs,
        )

    def positions(self, params: np.ndarray) -> np.ndarray:
        """Forward kinematics: (15, 3) joint centres in the world frame (Pinocchio frame placements)."""
        model, data = self.pin_model, self.pin_data
        pin.framesForwardKinematics(model, data, self.pin_configuration(params))
        return np.array([data.oMf[f].translation for f in self.frame_ids])

    # --- the shoulder's charts ----------------------------------------------------------------
    def reported(self, params: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
        """`params` with the shoulders as OpenSim Z-X-Y angles (a copy; the identity for Euler shoulders).

        `previous`: the last reported parameters, whose flexion is held where the adduction is within a
        degree of ±90° (the branch itself is always the anatomical one; kinescore.model.shoulder).
        """
        params = np.asarray(params, dtype=float)
        if not self._spherical:
            return params.copy()
        last = self._no_previous if previous is None else np.asarray(previous, dtype=float)
        return report(params, last, self._ball_params, self._ball_signs, self._lower_all, self._upper_all)

    def anatomical_shoulders(self, series: np.ndarray) -> np.ndarray:
        """(n, n_params) reported parameters (Z-X-Y shoulders) with every shoulder triple moved onto its
        anatomical Euler branch (kinescore.model.shoulder), as the filter reports them: the same
        orientation, so that two estimates compare angle by angle whichever branch each was on."""
        series = np.array(series, dtype=float)
        for triple, signs in self._arm_triples:
            lower, upper = self.lower[triple], self.upper[triple]
            previous = np.full(3, np.nan)
            for row in series:
                angles = row[triple]
                if not np.isfinite(angles).all():
                    continue
                previous = euler_from_rotation(rotation_from_euler(angles, signs), previous, lower, upper, signs)
                row[triple] = previous
        return series

    def from_reported(self, params: np.ndarray) -> np.ndarray:
        """The inverse of `reported`: OpenSim shoulder angles -> this model's parameters (NaN stays NaN)."""
        params = np.array(params, dtype=float)
        for triple, signs in zip(self._ball_params, self._ball_signs, strict=True):
            angles = params[triple]
            if not np.isfinite(angles).all():
                continue
            phi = vector_from_rotation(rotation_from_euler(angles, signs))
            params[triple] = (signs[0] * phi[2], signs[1] * phi[0], signs[2] * phi[1])
        return params

    def kinematics(self, params: np.ndarray) -> Kinematics:
        """Joint centres and their (45, n_params) Jacobian with respect to coordinates and lengths.

        One Pinocchio call (computeJointJacobians) gives every joint's world-frame twist column; the
        joint centres and their point Jacobians follow from it in one compiled loop (_centres_and_jacobian).
        That is the same result as 15 getFrameJacobian/oMf look-ups (a test holds them equal) at a
        fraction of the Python overhead, which dominates at this model size.
        """
        q = self.pin_configuration(params)
        jac = pin.computeJointJacobians(self.pin_model, self.pin_data, q)  # (6, nv), world frame
        if not self._spherical:
            return Kinematics(
                *_centres_and_jacobian(jac, q, self._support, self._prismatic, self.pin_source, self.n_params)
            )
        steps = np.zeros(self.pin_model.nv)  # the prismatic steps, by velocity column
        steps[self._single_v] = q[self._single_q]
        positions, columns = _centres_and_jacobian(
            jac, steps, self._support, self._prismatic, self.pin_source, self._n_columns
        )
        jacobian = parameter_jacobian(
            columns,
            np.asarray(params, dtype=float),
            self.n_params,
            self._ball_params,
            self._ball_signs,
            self._ball_columns,
        )
        return Kinematics(positions, jacobian)
