"""The Pinocchio tree of a BodyModel: its joints and frames, and the index arrays its kinematics read.

Every coordinate is a 1-DoF joint (revolute for angles, prismatic for the pelvis position), every
segment length a prismatic joint along its segment, every joint at the end of the previous segment
with no fixed offset; a shoulder in exponential coordinates is one spherical joint
(kinescore.model.shoulder). `build_tree` makes the tree once per model; everything in it is read-only
afterwards, so that one tree serves every thread (Pinocchio never writes its `Model`: what an
algorithm computes goes to a `Data`, kinescore.model.body.Workspace).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, sin
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from kinescore.model.coordinates import COORDINATES_BY_NAME, HIP_FORWARD_ANGLE_RAD, MODEL_VARIANTS
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

if TYPE_CHECKING:
    from kinescore.model.body import BodyModel

ARM_TRIPLE = ("arm_flex", "arm_add", "arm_rot")
_AXES = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]), "Z": np.array([0.0, 0.0, 1.0])}


def _axis(spec: str) -> np.ndarray:
    return (-1.0 if spec[0] == "-" else 1.0) * _AXES[spec[1]]


def read_only(array: np.ndarray) -> np.ndarray:
    """`array`, no longer writeable (what a shared model holds)."""
    array.flags.writeable = False
    return array


def arm_triple(model: BodyModel, side: str) -> tuple[np.ndarray, np.ndarray]:
    """A shoulder's (flexion, adduction, rotation) parameter indices and its axes' signs against Z, X, Y."""
    names = [f"{name}_{side}" for name in ARM_TRIPLE]
    return (
        read_only(np.array([model.index(n) for n in names], dtype=np.intp)),
        read_only(np.array([_axis(COORDINATES_BY_NAME[n].axis).sum() for n in names])),
    )


@dataclass(frozen=True, eq=False)
class PinocchioTree:
    """A model's Pinocchio `Model` and the index arrays of its kinematics (all read-only)."""

    model: pin.Model
    source: np.ndarray  # parameter of each velocity column; a spherical shoulder's: temporary columns
    single_q: np.ndarray  # the 1-DoF joints' configuration indices,
    single_v: np.ndarray  # velocity indices,
    single_param: np.ndarray  # and parameters (q = params there)
    ball_q: np.ndarray  # each spherical shoulder's configuration index,
    ball_params: np.ndarray  # (flexion, adduction, rotation) parameters (b, 3),
    ball_signs: np.ndarray  # axis signs (b, 3),
    ball_columns: np.ndarray  # and first temporary column
    n_columns: int  # parameters + the spherical shoulders' temporary columns
    pin_to_params: np.ndarray  # d q_pin / d params (0/1; two ones for a shared length); zero with spheres
    frame_ids: tuple[int, ...]  # the joint centres' frames, in MODEL_JOINT_CENTRES order
    support: np.ndarray  # (centres, nv) bool: which velocity columns move each centre
    prismatic: np.ndarray  # (nv,) bool: the velocity columns of prismatic joints

    @property
    def spherical(self) -> bool:
        return self.ball_q.size > 0


def build_tree(body: BodyModel) -> PinocchioTree:
    """The Pinocchio tree of `body` (its coordinates, lengths, variant and shoulder chart)."""
    model = pin.Model()
    model.name = f"kinescore_{body.variant}" + ("" if body.shoulder == "euler" else f"_{body.shoulder}")
    # Parameter of each Pinocchio velocity column, in order; a spherical shoulder's three columns
    # (local angular velocity x, y, z) get temporary columns after the parameters, mapped to the
    # parameters by the exponential map's Jacobian in `BodyModel.kinematics`.
    source: list[int] = []
    spherical: list[tuple[int, np.ndarray, np.ndarray, int]] = []
    frames: dict[str, int] = {}
    identity = pin.SE3.Identity()
    n_c = body.n_coords

    def joint(parent: int, kind: str, axis: np.ndarray, name: str, param: int) -> int:
        revolute = kind == "R"
        jmodel = pin.JointModelRevoluteUnaligned(axis) if revolute else pin.JointModelPrismaticUnaligned(axis)
        jid = model.addJoint(parent, jmodel, identity, name)
        source.append(param)
        return jid

    def coord(parent: int, name: str) -> int:
        c = COORDINATES_BY_NAME[name]
        return joint(parent, "R" if c.is_rotation else "P", _axis(c.axis), name, body.index(name))

    def length(parent: int, axis: np.ndarray, name: str, segment: str) -> int:
        return joint(parent, "P", axis, name, n_c + body.length_index(segment))

    def ball(parent: int, suffix: str) -> int:
        """The shoulder as one spherical joint (exponential coordinates of the Z-X-Y triple's axes)."""
        jid = model.addJoint(parent, pin.JointModelSpherical(), identity, f"shoulder_{suffix}")
        params, signs = arm_triple(body, suffix)
        temporary = body.n_params + 3 * len(spherical)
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
        if ball_names == ARM_TRIPLE and body.shoulder == "exp":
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
    for name in MODEL_VARIANTS[body.variant]:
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
            ARM_TRIPLE,
            "upper_arm",
            f"Elbow{side}",
            "elbow_flex",
            "forearm",
            f"Wrist{side}",
        )

    pin_source = np.array(source, dtype=np.intp)
    single = [j for j in range(1, model.njoints) if model.joints[j].nq == 1]
    single_v = np.array([model.joints[j].idx_v for j in single], dtype=np.intp)
    # d q_pin / d params: 0/1, with two ones in the columns of shared lengths (Euler shoulders).
    pin_to_params = np.zeros((model.nv, body.n_params))
    if not spherical:
        pin_to_params[np.arange(model.nv), pin_source] = 1.0
    frame_ids = tuple(frames[n] for n in MODEL_JOINT_CENTRES)
    # Which Pinocchio joints move each joint centre, and which of those are prismatic (positions are
    # sums of prismatic steps, because every joint sits at the end of the previous segment).
    support = np.zeros((len(frame_ids), model.nv), dtype=np.bool_)
    for k, f in enumerate(frame_ids):
        for jid in model.supports[model.frames[f].parentJoint]:
            if jid > 0:
                first = model.joints[jid].idx_v
                support[k, first : first + model.joints[jid].nv] = True
    prismatic = np.zeros(model.nv, dtype=np.bool_)  # by velocity column
    for j in range(1, model.njoints):
        if model.joints[j].shortname().startswith("JointModelP"):
            prismatic[model.joints[j].idx_v] = True
    arrays = PinocchioTree(
        model=model,
        source=pin_source,
        single_q=np.array([model.joints[j].idx_q for j in single], dtype=np.intp),
        single_v=single_v,
        single_param=pin_source[single_v],
        ball_q=np.array([model.joints[b[0]].idx_q for b in spherical], dtype=np.intp),
        ball_params=np.array([b[1] for b in spherical], dtype=np.intp).reshape(-1, 3),
        ball_signs=np.array([b[2] for b in spherical], dtype=float).reshape(-1, 3),
        ball_columns=np.array([b[3] for b in spherical], dtype=np.intp),
        n_columns=body.n_params + 3 * len(spherical),
        pin_to_params=pin_to_params,
        frame_ids=frame_ids,
        support=support,
        prismatic=prismatic,
    )
    for value in vars(arrays).values():
        if isinstance(value, np.ndarray):
            read_only(value)
    return arrays
