"""The filter's tuning: process noise by joint group, measurement noise, constraints, monitoring.

`FilterTuning` is built from plain values (numbers, lists, dicts of names) so that a tuning profile
(tuning_profiles/<id>.json, read by a later step) maps onto it field by field; pydantic checks every
value and names the field that is wrong. Units are SI: σ² in (unit/s³)² (rad or m), variances in m²,
angles in rad, times in s.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

# The paper's 11 process-noise groups (§3.4.2: legs 4, arms 4, base 2, trunk 1; left and right
# shared). The clavicle elevation (θ13, θ18) is not named in the paper; it joins shoulder flexion
# because both raise the arm in the sagittal/scapular plane at the same pace.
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

# Paper §3.4: variance of the Kinect joint-centre error along the Kinect camera x, y, z axes (m²).
PAPER_R_CAMERA_XYZ: tuple[float, float, float] = (0.0019, 0.0050, 0.0009)


class FilterTuning(BaseModel):
    """Everything the constrained EKF needs besides the model. All fields have the paper's defaults."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    sigma2: dict[str, float] = Field(
        default_factory=lambda: dict(DEFAULT_SIGMA2),
        description="σ² of eq. 6 by group (SIGMA2_GROUPS); groups left out keep their default",
    )
    sigma2_per_coordinate: dict[str, float] = Field(
        default_factory=dict, description="σ² for single coordinates (OpenSim names), overriding their group"
    )
    r_camera_xyz: tuple[float, float, float] = Field(
        PAPER_R_CAMERA_XYZ, description="joint-centre error variance (m²) along the Kinect camera x, y, z axes"
    )
    r_per_joint_camera_xyz: list[tuple[float, float, float]] | None = Field(
        None, description="15 rows (model joint-centre order) of camera-axis variances (m²), replacing r_camera_xyz"
    )
    bias_camera_xyz: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="systematic joint-centre error (m) in camera axes, subtracted from every centre"
    )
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
    joint_limits: dict[str, tuple[float, float]] = Field(
        default_factory=dict, description="(lower, upper) in rad (m for pelvis_t*) overriding the model's limits"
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
    joint_outlier: float = Field(
        30.0,
        gt=0.0,
        description="a frame also diverges when one joint centre's innovation, Σ v²/S over its 3 axes, exceeds "
        "this (the frame NIS averages one lost limb away over 15 centres)",
    )
    joint_offset_m: float = Field(
        0.2,
        gt=0.0,
        description="a joint centre predicted this far (m) from its measurement for offset_frames frames in a row "
        "re-initialises: the estimate is caught in a wrong configuration that its own uncertainty covers (a large "
        "P hides it from the NIS)",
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
    length_settled_sd_m: float = Field(0.005, gt=0.0, description="SD (m) of a segment length once it is learnt")
    foot_contact: tuple[str, ...] = Field(
        (),
        description="feet that stay on the floor during the exercise ('right', 'left'): once the lengths are "
        "learnt, the ankle is measured at its standing place (the median Kinect ankle of the learning window) "
        "with contact_sd_m, instead of where the Kinect puts it",
    )
    contact_sd_m: float = Field(0.01, gt=0.0, description="SD (m) of the foot-contact pseudo-measurement, per axis")
    shoulder: str = Field(
        "euler",
        description="the filter's shoulder parameters: 'euler' (the Z-X-Y angles, singular at ±90° adduction) or "
        "'exp' (exponential coordinates, no singularity in the range of motion; reported as the Z-X-Y angles)",
    )
    projection: str = Field(
        "euclidean", description="constraint projection weight: 'euclidean' (W = I, eq. 5) or 'covariance' (W = P⁻¹)"
    )

    @field_validator("sigma2")
    @classmethod
    def _known_groups(cls, value: dict[str, float]) -> dict[str, float]:
        unknown = sorted(set(value) - set(SIGMA2_GROUPS))
        if unknown:
            raise ValueError(f"unknown σ² group(s) {unknown}; known: {', '.join(SIGMA2_GROUPS)}")
        return {**DEFAULT_SIGMA2, **value}

    @field_validator("sigma2", "sigma2_per_coordinate")
    @classmethod
    def _non_negative(cls, value: dict[str, float]) -> dict[str, float]:
        bad = {k: v for k, v in value.items() if not (v >= 0.0 and v < float("inf"))}
        if bad:
            raise ValueError(f"σ² must be finite and >= 0, got {bad}")
        return value

    @field_validator("r_camera_xyz", "bias_camera_xyz")
    @classmethod
    def _finite_triplet(cls, value: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(abs(v) < float("inf") for v in value):
            raise ValueError(f"values must be finite, got {value}")
        return value

    @field_validator("r_per_joint_camera_xyz")
    @classmethod
    def _fifteen_rows(cls, value: list[tuple[float, float, float]] | None) -> list[tuple[float, float, float]] | None:
        if value is not None and len(value) != 15:
            raise ValueError(f"needs 15 rows (one per model joint centre), got {len(value)}")
        return value

    @field_validator("foot_contact")
    @classmethod
    def _known_feet(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        unknown = sorted(set(value) - {"right", "left"})
        if unknown:
            raise ValueError(f"foot_contact takes 'right' and/or 'left', got {unknown}")
        return tuple(dict.fromkeys(value))

    @model_validator(mode="after")
    def _contact_needs_lengths(self) -> FilterTuning:
        if self.foot_contact and self.length_learning_s is None:
            raise ValueError(
                "foot_contact needs length_learning_s: the ankle's standing place is learnt with the lengths"
            )
        return self

    @field_validator("shoulder")
    @classmethod
    def _known_shoulder(cls, value: str) -> str:
        if value not in ("euler", "exp"):
            raise ValueError(f"shoulder must be 'euler' or 'exp', got {value!r}")
        return value

    @field_validator("projection")
    @classmethod
    def _known_projection(cls, value: str) -> str:
        if value not in ("euclidean", "covariance"):
            raise ValueError(f"projection must be 'euclidean' or 'covariance', got {value!r}")
        return value

    @model_validator(mode="after")
    def _positive_variances(self) -> FilterTuning:
        rows = self.r_per_joint_camera_xyz or [self.r_camera_xyz]
        if any(not (v > 0.0) for row in rows for v in row):
            raise ValueError("measurement variances must be > 0 (m²)")
        for name, (lo, hi) in self.joint_limits.items():
            if not lo < hi:
                raise ValueError(f"joint_limits[{name!r}]: lower {lo} must be below upper {hi}")
        return self
