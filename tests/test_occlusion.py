"""The arm behind the trunk (filter.occlusion, issue 11): the ray-casting test, and on a real side-on UI-PRMD
shoulder extension (tests/data/uiprmd m08 s02 e08, SOURCE.md) the still left arm that the raw Kinect reads
raised and bent is not followed."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kinescore.evaluation.baselines import geometric_series
from kinescore.exercise import load_profile
from kinescore.exercise.derived import ALL_DERIVED
from kinescore.filter.occlusion import HIDDEN_ELBOW_REST_DEG, behind_trunk, hidden_sides
from kinescore.filter.run import filter_measurements
from kinescore.model import BodyModel
from kinescore.reference.angles import derived_series
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES, recording_measurement
from kinescore.sensors.readers.uiprmd import read_uiprmd

M08 = (
    Path(__file__).parent
    / "data"
    / "uiprmd"
    / "Segmented Movements"
    / "Kinect"
    / "Positions"
    / "m08_s02_e08_positions.txt.gz"
)
I = {name: i for i, name in enumerate(MODEL_JOINT_CENTRES)}


def _standing(yaw_deg: float, distance_m: float = 2.4) -> np.ndarray:
    """Model-frame centres of a person `distance_m` in front of the camera (at the origin, X toward it),
    arms hanging, turned by `yaw_deg` about the vertical (positive: the left side away from the camera)."""
    body = {  # x forward, y up, z right, metres, about the SpineBase
        "SpineBase": (0.0, 0.0, 0.0),
        "SpineShoulder": (0.0, 0.5, 0.0),
        "Head": (0.0, 0.7, 0.0),
        "ShoulderRight": (0.0, 0.45, 0.18),
        "ElbowRight": (0.0, 0.17, 0.21),
        "WristRight": (0.02, -0.08, 0.22),
        "ShoulderLeft": (0.0, 0.45, -0.18),
        "ElbowLeft": (0.0, 0.17, -0.21),
        "WristLeft": (0.02, -0.08, -0.22),
        "HipRight": (0.0, -0.05, 0.1),
        "KneeRight": (0.0, -0.5, 0.1),
        "AnkleRight": (0.0, -0.9, 0.1),
        "HipLeft": (0.0, -0.05, -0.1),
        "KneeLeft": (0.0, -0.5, -0.1),
        "AnkleLeft": (0.0, -0.9, -0.1),
    }
    a = math.radians(yaw_deg)
    # About +Y, turning +Z (the right) toward +X (the camera): the left side goes away from it.
    turn = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])
    centres = np.array([body[n] for n in MODEL_JOINT_CENTRES]) @ turn.T
    return centres + np.array([-distance_m, 1.0, 0.0])


def test_the_far_arm_of_a_person_turned_side_on_is_behind_the_trunk():
    usable = np.ones(len(MODEL_JOINT_CENTRES), dtype=np.bool_)
    facing = _standing(0.0)
    assert hidden_sides(facing, usable).tolist() == [False, False]
    # Facing the camera (or turned 25°) nothing is hidden, even an elbow hanging within the trunk's width
    # and behind its middle (the scripted sessions' arms: 12 cm from the spine).
    for yaw in (0.0, 25.0, -25.0):
        close = _standing(yaw)
        close[I["ElbowLeft"]] = _standing(yaw)[I["SpineBase"]] + np.array([-0.04, 0.17, -0.12])
        assert hidden_sides(close, usable).tolist() == [False, False], yaw
    side_on = _standing(70.0)
    assert hidden_sides(side_on, usable).tolist() == [False, True]  # right toward the camera, left hidden
    assert behind_trunk(side_on, side_on[I["ElbowLeft"]])
    assert not behind_trunk(side_on, side_on[I["ElbowRight"]])
    assert hidden_sides(_standing(-70.0), usable).tolist() == [True, False]
    # A point in front of the trunk, or the trunk untracked, is never hidden.
    assert not behind_trunk(side_on, side_on[I["SpineBase"]] + np.array([0.4, 0.0, 0.0]))
    usable[I["SpineShoulder"]] = False
    assert hidden_sides(side_on, usable).tolist() == [False, False]


def _elevation(params: np.ndarray, model: BodyModel) -> np.ndarray:
    return np.degrees(derived_series(params, model.coordinate_names, "shoulder_elevation_l", ALL_DERIVED))


def test_a_hidden_still_arm_is_not_followed_on_a_real_side_on_recording():
    times, centres, states = recording_measurement(read_uiprmd(M08).frames)
    usable = np.isfinite(centres).all(axis=2)
    hidden = np.array([hidden_sides(c, u) for c, u in zip(centres, usable, strict=True)])
    assert hidden[:, 1].mean() > 0.9 and not hidden[:, 0].any()  # the left arm, behind the trunk
    tuning = load_profile("shoulder_extension").tuning
    assert tuning.hidden_arm_sd_deg is not None
    model = BodyModel(tuning.model_variant)
    raw = _elevation(geometric_series(model, centres), model)
    # The Kinect's guess of the hidden arm: raised 70° and down to 5° within the same second.
    assert np.nanmax(raw) > 65.0 and np.nanmin(raw) < 10.0
    shown = _elevation(filter_measurements(model, tuning, times, centres, states), model)
    followed = _elevation(
        filter_measurements(model, tuning.model_copy(update={"hidden_arm_sd_deg": None}), times, centres, states),
        model,
    )
    assert np.nanmax(followed) > 60.0  # without the test the filter follows the guess
    # With it the arm stays down (the Vicon arm of this repetition: 10-12°) from the first frame on: a
    # hidden arm starts at rest (the one-frame fit had nothing of it), so it does not jump there either.
    assert np.nanmax(shown) < 20.0 and np.nanmax(shown) - np.nanmin(shown) < 5.0


def test_a_hidden_arm_gets_no_elbow_measurement_and_a_seen_one_keeps_the_kinects_bend():
    # m08 s02 e08: the left arm behind the trunk, its raw elbow reading 2-97°; the right arm seen, moving.
    times, centres, states = recording_measurement(read_uiprmd(M08).frames)
    tuning = load_profile("shoulder_extension").tuning
    assert tuning.elbow_angle_sd_deg is not None and tuning.hidden_arm_sd_deg is not None
    model = BodyModel(tuning.model_variant)
    names = list(model.coordinate_names)
    left, right = names.index("elbow_flex_l"), names.index("elbow_flex_r")
    raw = geometric_series(model, centres)
    assert np.degrees(np.nanmax(raw[:, left])) > 80.0
    shown = filter_measurements(model, tuning, times, centres, states)
    # The hidden elbow is held at rest: the raw angle, measured, would have pulled it towards the guess.
    assert np.degrees(np.ptp(shown[:, left])) < 1.0
    assert abs(np.degrees(np.mean(shown[:, left])) - HIDDEN_ELBOW_REST_DEG) < 1.0

    # The seen elbow follows the Kinect's bend (without the measurement it drifts ~10° RMS off it, onto its limit).
    def off_raw(params: np.ndarray) -> float:
        return float(np.degrees(np.sqrt(np.nanmean((params[:, right] - raw[:, right]) ** 2))))

    without = filter_measurements(model, tuning.model_copy(update={"elbow_angle_sd_deg": None}), times, centres, states)
    assert off_raw(shown) < 3.0 < 6.0 < off_raw(without)
