"""The filter's tuning, and the tuning profile file that holds it (tuning_profiles/<id>.json).

One schema, owned by the filter: `FilterTuning` is everything the constrained EKF needs besides the model,
under the names the files use; `TuningProfile` is a file of it (schema version, id, model variant,
provenance). `kinescore tune` writes it, the session hands it to the filter as it is. Units are SI but
where people read the values: σ² in (unit/s³)² (rad or m), variances in m² and biases in m along the
model axes (X forward, Y up, Z right: the frame the joint centres arrive in), times in s, joint
limits in degrees in the file (`joint_limits_deg`) and in radians inside (`joint_limits`).
Files of schema 1 (before these names) are read by kinescore.filter.tuning_upgrade.
"""

from __future__ import annotations

import datetime as _dt
import math
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator, model_validator

from kinescore.hints import suggest
from kinescore.model import COORDINATE_NAMES, DEFAULT_VARIANT, DERIVED_NAMES, MODEL_VARIANTS
from kinescore.model.coordinates import PELVIS_POSITION
from kinescore.sensors.mapping import CAMERA_TO_MODEL, MODEL_JOINT_CENTRES, model_joint_centre

# The layout of a tuning profile file this SDK writes; files without `schema_version` are schema 1.
TUNING_SCHEMA: Literal[2] = 2

# The paper's 11 process-noise groups (§3.4.2: legs 4, arms 4, base 2, trunk 1; left and right
# shared). The clavicle elevation (θ13, θ18) is not named in the paper; it joins shoulder flexion
# because both raise the arm in the sagittal/scapular plane at the same pace. The paper's trunk group
# is named after the coordinates it covers, as the others are.
SIGMA2_GROUPS: dict[str, tuple[str, ...]] = {
    "hip_flexion": ("hip_flexion_r", "hip_flexion_l"),
    "hip_adduction": ("hip_adduction_r", "hip_adduction_l"),
    "hip_rotation": ("hip_rotation_r", "hip_rotation_l"),
    "knee": ("knee_angle_r", "knee_angle_l"),
    "shoulder_flexion": ("arm_flex_r", "arm_flex_l", "clavicle_elev_r", "clavicle_elev_l"),
    "shoulder_adduction": ("arm_add_r", "arm_add_l"),
    "shoulder_rotation": ("arm_rot_r", "arm_rot_l"),
    "elbow": ("elbow_flex_r", "elbow_flex_l"),
    "pelvis_orientation": ("pelvis_tilt", "pelvis_list", "pelvis_rotation"),
    "pelvis_translation": ("pelvis_tx", "pelvis_ty", "pelvis_tz"),
    "lumbar": ("lumbar_extension", "lumbar_bending", "lumbar_rotation"),
}
GROUP_OF_COORDINATE: dict[str, str] = {c: g for g, coords in SIGMA2_GROUPS.items() for c in coords}

# Defaults chosen on the scripted paper tasks (kinescore.synth, `paper` noise, docs/accuracy.md): one
# value for every group, at the top of the paper's search box [1e-3, 1e2] of eq. 8; the differences
# between groups mattered less than the pelvis error correlation below. Translations are in
# (m/s³)², rotations in (rad/s³)². Tuning profiles set them per task (eq. 8, kinescore.tuning).
DEFAULT_SIGMA2: dict[str, float] = {group: 100.0 for group in SIGMA2_GROUPS}

# Paper §3.4: variance of the Kinect joint-centre error along the Kinect camera x, y, z axes (m²), as
# published; the filter's default is the same along the model axes (X = -z_cam, Y = y_cam, Z = x_cam).
PAPER_R_CAMERA_XYZ: tuple[float, float, float] = (0.0019, 0.0050, 0.0009)
# Model axis k is camera axis CAMERA_AXIS_OF_MODEL[k]: variances only permute, signs drop out.
_X, _Y, _Z = (int(k) for k in abs(CAMERA_TO_MODEL).argmax(axis=1))
CAMERA_AXIS_OF_MODEL: tuple[int, int, int] = (_X, _Y, _Z)
PAPER_R_MODEL_XYZ: tuple[float, float, float] = (PAPER_R_CAMERA_XYZ[_X], PAPER_R_CAMERA_XYZ[_Y], PAPER_R_CAMERA_XYZ[_Z])

TRANSLATIONS: tuple[str, ...] = tuple(c.name for c in PELVIS_POSITION)
ROTATIONS: tuple[str, ...] = tuple(c for c in COORDINATE_NAMES if c not in TRANSLATIONS)


def _sigma2_group(name: str) -> str:
    if name not in SIGMA2_GROUPS:
        raise ValueError(
            f"unknown σ² group '{name}'{suggest(name, SIGMA2_GROUPS)}; the groups: {', '.join(SIGMA2_GROUPS)}"
        )
    return name


def _rotation(name: str) -> str:
    if name in TRANSLATIONS:
        raise ValueError(f"'{name}' is a translation of the pelvis, not a joint angle: its limits are the model's")
    if name in DERIVED_NAMES:
        raise ValueError(f"'{name}' is a derived angle: limit the coordinates it comes from instead")
    if name not in ROTATIONS:
        raise ValueError(f"'{name}' is not a joint angle of the model{suggest(name, ROTATIONS)}")
    return name


def _finite(value: float) -> float:
    if not math.isfinite(value):
        raise ValueError(f"must be finite, got {value}")
    return value


Finite = Annotated[float, AfterValidator(_finite)]
Sigma2Group = Annotated[str, AfterValidator(_sigma2_group)]
Sigma2 = Annotated[float, Field(gt=0), AfterValidator(_finite)]
RotationName = Annotated[str, AfterValidator(_rotation)]
JointCentreName = Annotated[str, AfterValidator(model_joint_centre)]
Variance = Annotated[float, Field(gt=0), AfterValidator(_finite)]
Identifier = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$", max_length=64)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class AxisValues(_Strict):
    """One value per model axis: x forward, y up, z to the subject's right."""

    x: Finite
    y: Finite
    z: Finite

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.z)


class AxisVariances(AxisValues):
    x: Variance
    y: Variance
    z: Variance


class MeasurementNoise(_Strict):
    """R: joint-centre error variances (m²) along the model axes, optionally per joint centre, and an
    optional systematic error (m) subtracted from every centre."""

    variance: AxisVariances = AxisVariances(**dict(zip("xyz", PAPER_R_MODEL_XYZ, strict=True)))
    per_joint: dict[JointCentreName, tuple[Variance, Variance, Variance]] | None = Field(
        default=None, description="every model joint centre's [x, y, z] variances (m²), replacing `variance`"
    )
    bias: AxisValues | None = None

    @field_validator("per_joint")
    @classmethod
    def _every_joint_centre(
        cls, table: dict[str, tuple[float, float, float]] | None
    ) -> dict[str, tuple[float, float, float]] | None:
        missing = [name for name in MODEL_JOINT_CENTRES if table is not None and name not in table]
        if missing:
            raise ValueError(f"needs all {len(MODEL_JOINT_CENTRES)} joint centres; missing {missing}")
        return table


class FilterTuning(_Strict):
    """Everything the constrained EKF needs besides the model. All fields have the paper's defaults."""

    sigma2: dict[Sigma2Group, Sigma2] = Field(
        default_factory=lambda: dict(DEFAULT_SIGMA2),
        description="σ² of eq. 6 by group (SIGMA2_GROUPS); groups left out keep their default",
    )
    sigma2_per_coordinate: dict[str, Finite] = Field(
        default_factory=dict, description="σ² for single coordinates (OpenSim names), overriding their group"
    )
    r: MeasurementNoise = MeasurementNoise()
    pelvis_error_correlation: float = Field(
        0.99,
        ge=0.0,
        lt=1.0,
        description="correlation of the joint-centre errors of SpineBase, HipRight and HipLeft (same axis)",
    )
    inferred_factor: float = Field(4.0, ge=1.0, description="R multiplier for joints the sensor reports INFERRED")
    length_bound_fraction: float = Field(
        0.2, gt=0.0, lt=1.0, description="segment lengths stay within ± this fraction of their initial estimate"
    )
    joint_limits_deg: dict[RotationName, tuple[Finite, Finite]] = Field(
        default_factory=dict, description="(lower, upper) in degrees, overriding the model's limits"
    )
    p0_scale: float = Field(1.0, gt=0.0, description="P0 = p0_scale · I (the paper uses I)")
    nis_quantile: float = Field(
        0.9999, gt=0.5, lt=1.0, description="a frame diverges when its NIS exceeds this chi-square quantile"
    )
    nis_floor: float = Field(
        5.0,
        gt=0.0,
        description="NIS per degree of freedom below which a frame never counts as diverging (Kinect errors are not white)",
    )
    divergence_frames: int = Field(5, ge=1, description="consecutive diverging frames that trigger a re-initialisation")
    joint_outlier: float | None = Field(
        30.0,
        gt=0.0,
        description="a frame also diverges when one joint centre's innovation, Σ v²/S over its 3 axes, exceeds "
        "this (the frame NIS averages one lost limb away over 15 centres); null: no one-joint divergence (with "
        "the robust update on, an outlying joint is down-weighted, not a reason to start again)",
    )
    joint_offset_m: float | None = Field(
        0.2,
        gt=0.0,
        description="a joint centre predicted this far (m) from its measurement for offset_frames frames in a row "
        "re-initialises: the estimate is caught in a wrong configuration that its own uncertainty covers (a large "
        "P hides it from the NIS); null: no such rule",
    )
    offset_frames: int = Field(
        8, ge=1, description="consecutive frames beyond joint_offset_m (longer than a fast movement's lag)"
    )
    nis_jump: float = Field(
        20.0, gt=0.0, description="a single frame with NIS per degree of freedom above this re-initialises at once"
    )
    reinit_holdoff_s: float = Field(
        0.5,
        ge=0.0,
        description="no divergence re-initialisation sooner than this after the last one (garbage input would "
        "otherwise cost a one-frame fit every frame)",
    )
    max_dropout_s: float = Field(1.0, gt=0.0, description="a gap without measurements longer than this re-initialises")
    restart_from: Literal["fit", "geometric"] = Field(
        "fit",
        description="where a divergence re-initialisation starts: 'fit' (one Levenberg-Marquardt fit from the "
        "frame's raw angles: ~2 ms) or 'geometric' (the frame's raw geometric angles inside the limits, no fit: "
        "~0.5 ms, and never other than the raw angles at the restart frame)",
    )
    robust_joint_threshold: float = Field(
        0.0,
        ge=0.0,
        description="per-joint robust update: a joint centre whose own normalised innovation Σ v²/S (3 axes) "
        "exceeds this has its R scaled by the excess (0 = off); a wrong Kinect knee then no longer drags the leg",
    )
    length_learning_s: float | None = Field(
        None,
        gt=0.0,
        description="segment lengths are learnt for this long after a (re)start, then held (their covariance "
        "collapses to length_settled_sd_m²): a Kinect leg folded in a squat can no longer stretch the shank",
    )
    length_short_stand_s: float | None = Field(
        None,
        gt=0.0,
        description="None = off. A first stand shorter than length_learning_s but at least this long (s) holds the "
        "lengths when it ends (the legs bend): a UI-PRMD sit-to-stand repetition may stand for 0.15 s before sitting, "
        "and without held lengths no foot is planted (filter.legs)",
    )
    length_settled_sd_m: float = Field(0.005, gt=0.0, description="SD (m) of a segment length once it is learnt")
    foot_contact: tuple[Literal["right", "left"], ...] = Field(
        (),
        description="feet that stay on the floor during the exercise ('right', 'left'): once the lengths are "
        "learnt, the ankle is measured at its standing place (the median Kinect ankle of the learning window) "
        "with contact_sd_m, instead of where the Kinect puts it",
    )
    contact_sd_m: float = Field(0.01, gt=0.0, description="SD (m) of the foot-contact pseudo-measurement, per axis")
    planted_knee_gate_m: float | None = Field(
        None,
        gt=0.0,
        description="None = off. A planted leg measured at its foot's place (foot_contact) leaves out its Kinect knee "
        "when that knee is farther than this (m) from the sphere the standing shank reaches around the foot's place: "
        "seated facing the camera, the UI-PRMD Kinect folds the legs up onto the trunk, knees 35-40 cm above the "
        "hips (filter.legs)",
    )
    spine_base_shift_m: tuple[float, float] | None = Field(
        None,
        description="(forward, up) m added to the Kinect SpineBase in the body frame (the hip line made horizontal) "
        "before the update; None = off. The Kinect's SpineBase sits off the Vicon one relative to the hips, and with "
        "a 4 cm lever each cm is ~15° of pelvis tilt, taken up by the lumbar (filter.legs.shift_spine_base)",
    )
    lost_leg_margin_deg: float | None = Field(
        None,
        ge=0.0,
        description="None = off. A Kinect leg whose raw thigh direction lies beyond the hip's flexion or abduction "
        "limits by more than this (°) has its knee and ankle left out, and its hip and knee held still, until the "
        "Kinect gives back a leg a hip can take: a leg raised towards the camera is put behind the hip or out to the "
        "side (filter.lost_legs)",
    )
    knee_angle_sd_deg: float | None = Field(
        None,
        gt=0.0,
        description="knee-angle pseudo-measurement (None = off): each update also measures each knee's flexion as "
        "the raw hip-knee-ankle angle of its tracked Kinect centres, with this SD (°); the Kinect keeps a raised leg's "
        "bend where it loses its direction (a leg pointing at the camera: filter.legs)",
    )
    bend_moves_motion: bool = Field(
        True,
        description="whether the knee and elbow bend pseudo-measurements (knee_angle_sd_deg, elbow_angle_sd_deg) also "
        "correct the velocities and accelerations, as the Kalman gain would (True), or the angles only (False: a "
        "one-frame Kinect bend spike then moves the angle for that frame but does not set the motion going; "
        "filter.hinges)",
    )
    elbow_angle_sd_deg: float | None = Field(
        None,
        gt=0.0,
        description="elbow-angle pseudo-measurement (None = off): each update also measures each elbow's flexion as "
        "the raw shoulder-elbow-wrist angle of its tracked Kinect centres, with this SD (°); an arm behind the trunk "
        "(hidden_arm_sd_deg) gets none (filter.hinges)",
    )
    lumbar_prior_sd_deg: float | None = Field(
        None,
        gt=0.0,
        description="neutral-lumbar prior (None = off): each update also measures lumbar_extension = 0 with this SD "
        "(°), so that the trunk's lean, which the Kinect tracks well, goes to the pelvis tilt, which it does not "
        "(filter.legs.LumbarPrior)",
    )
    lumbar_rhythm: float | None = Field(
        None,
        ge=0.0,
        le=1.0,
        description="None = off. With the neutral-lumbar prior (lumbar_prior_sd_deg), the lumbar is measured at "
        "-this × |hip_flexion_r - hip_flexion_l| instead of 0: a leg raised in front tilts the pelvis back (the "
        "lumbo-pelvic rhythm; UI-PRMD s01's straight leg raise: 0.23° of lumbar flexion per degree between the "
        "thighs), which the Kinect's hips do not show (filter.legs.LumbarPrior)",
    )
    hip_descent_scale: float | None = Field(
        None,
        gt=0.0,
        le=1.0,
        description="None = off. Once the lengths are held (length_learning_s) with planted feet (foot_contact), the "
        "Kinect hips' descent below their standing height above the feet is read as this fraction of itself: "
        "everything above the knees is lifted by the rest before the update (in a UI-PRMD deep squat the Kinect hips "
        "come down 20-30 % farther than the Vicon ones, and the planted leg folds to reach them: "
        "filter.pelvis_descent)",
    )
    clavicle_rhythm: float | None = Field(
        None,
        ge=0.0,
        le=1.0,
        description="scapulohumeral rhythm prior (None = off): each update also measures clavicle_elev = rest + "
        "this × the humerus elevation (rest: the (re)initialising fit's girdle), so that the clavicle no longer "
        "takes up the arm's motion (filter.girdle)",
    )
    clavicle_rhythm_sd_deg: float = Field(5.0, gt=0.0, description="SD (°) of the clavicle rhythm pseudo-measurement")
    hidden_arm_sd_deg: float | None = Field(
        None,
        gt=0.0,
        description="an arm whose elbow or wrist is behind the trunk from the camera (None = no test): its elbow and "
        "wrist are left out and its shoulder angles and elbow measured at the rest pose with this SD (°) "
        "(filter.occlusion)",
    )
    shoulder: Literal["euler", "exp"] = Field(
        "euler",
        description="the filter's shoulder parameters: 'euler' (the Z-X-Y angles, singular at ±90° adduction) or "
        "'exp' (exponential coordinates, no singularity in the range of motion; reported as the Z-X-Y angles)",
    )
    projection: Literal["euclidean", "covariance"] = Field(
        "euclidean", description="constraint projection weight: 'euclidean' (W = I, eq. 5) or 'covariance' (W = P⁻¹)"
    )

    @property
    def joint_limits(self) -> dict[str, tuple[float, float]]:
        """`joint_limits_deg` in radians, as the filter's bounds take them."""
        return {name: (math.radians(lo), math.radians(hi)) for name, (lo, hi) in self.joint_limits_deg.items()}

    @field_validator("sigma2")
    @classmethod
    def _with_defaults(cls, value: dict[str, float]) -> dict[str, float]:
        return {**DEFAULT_SIGMA2, **value}

    @field_validator("sigma2_per_coordinate")
    @classmethod
    def _non_negative(cls, value: dict[str, float]) -> dict[str, float]:
        bad = {k: v for k, v in value.items() if not v >= 0.0}
        if bad:
            raise ValueError(f"σ² must be >= 0, got {bad}")
        return value

    @field_validator("joint_limits_deg")
    @classmethod
    def _ordered_limits(cls, limits: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        for name, (lower, upper) in limits.items():
            if not lower < upper:
                raise ValueError(f"{name}: lower limit {lower} must be below the upper limit {upper}")
        return limits

    @field_validator("foot_contact")
    @classmethod
    def _once_each(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(dict.fromkeys(value))

    @model_validator(mode="after")
    def _contact_needs_lengths(self) -> FilterTuning:
        if self.foot_contact and self.length_learning_s is None:
            raise ValueError(
                "foot_contact needs length_learning_s: the ankle's standing place is learnt with the lengths"
            )
        if self.length_short_stand_s is not None and (
            self.length_learning_s is None or self.length_short_stand_s > self.length_learning_s
        ):
            raise ValueError("length_short_stand_s needs length_learning_s, and is at most length_learning_s")
        if self.lumbar_rhythm is not None and self.lumbar_prior_sd_deg is None:
            raise ValueError("lumbar_rhythm needs lumbar_prior_sd_deg: the rhythm sets that prior's value")
        return self


class Provenance(_Strict):
    """How a tuning was made: method, data, date and whatever a reader needs to trust or redo it."""

    method: str
    data: str
    date: _dt.date
    notes: str = ""


class TuningProfile(FilterTuning):
    """A tuning profile file: the filter's tuning for one exercise, what it was made for and how."""

    schema_version: Literal[2] = Field(default=TUNING_SCHEMA, description="layout of the file; 1 when absent")
    id: Identifier
    model_variant: str = DEFAULT_VARIANT
    provenance: Provenance

    @field_validator("model_variant")
    @classmethod
    def _known_variant(cls, variant: str) -> str:
        if variant not in MODEL_VARIANTS:
            raise ValueError(f"unknown model variant '{variant}'{suggest(variant, MODEL_VARIANTS)}")
        return variant

    def to_json(self) -> dict:
        """The file's content: the schema version, identity, the fields this tuning sets, provenance last."""
        values = self.model_dump(mode="json", exclude_unset=True)
        head = {"schema_version": TUNING_SCHEMA, "id": self.id, "model_variant": self.model_variant}
        body = {k: v for k, v in values.items() if k not in head and k != "provenance"}
        return {**head, **body, "provenance": values["provenance"]}


TUNING_FIELDS: tuple[str, ...] = tuple(TuningProfile.model_fields)
