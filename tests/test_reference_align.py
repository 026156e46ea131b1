"""Kinect/Vicon time alignment: a known synthetic shift is recovered; real pairs align well."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinescore.reference.align import (
    MAX_DURATION_OFFSET,
    AlignmentError,
    align_repetitions,
    duration_ratio,
    resample,
    scale_window,
    time_normalise,
)
from kinescore.reference.angles import vicon_reference_centres
from kinescore.reference.joint_centres import vicon_joint_centres_model
from kinescore.reference.pairs import kinect_joint_centres_model, load_pair
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES
from kinescore.tuning.datasets import KINECT_DURATION_TOLERANCE, KINECT_TIME_SCALES, align_kinect_to_vicon

ROOT = Path(__file__).parent / "data" / "uiprmd"
VICON = ROOT / "Segmented Movements" / "Vicon" / "Positions"
KINECT = ROOT / "Segmented Movements" / "Kinect" / "Positions"


@pytest.mark.parametrize(("trial_id", "start_s"), [("m01_s01_e01", 0.37), ("m07_s01_e01", 0.52)])
def test_recovers_a_known_shift(trial_id: str, start_s: float) -> None:
    vicon, _ = vicon_joint_centres_model(VICON / f"{trial_id}_positions.txt.gz")
    rng = np.random.default_rng(7)
    # A fake Kinect: the Vicon trial, cut to start `start_s` later, at 30 Hz, in another frame, noisy.
    n_drop = int(round(start_s * 100))
    kinect = resample(vicon[n_drop:], 100.0, 30.0)
    turn = Rotation.from_euler("y", 8.0, degrees=True).as_matrix()
    kinect = kinect @ turn.T + np.array([0.3, -1.0, 2.0]) + rng.normal(0.0, 0.01, kinect.shape)
    result = align_repetitions(kinect, vicon, kinect_rate_hz=30.0, vicon_rate_hz=100.0)
    # kinect_t = vicon_t + offset: the fake Kinect starts start_s into the Vicon trial.
    assert result.offset_s == pytest.approx(-start_s, abs=0.015)
    assert result.correlation > 0.99
    assert result.rms_m < 0.02


@pytest.mark.parametrize(("trial_id", "min_correlation"), [("m01_s01_e01", 0.85), ("m07_s01_e01", 0.8)])
def test_real_kinect_vicon_pair(trial_id: str, min_correlation: float) -> None:
    kinect, kinect_rate, vicon, vicon_rate = load_pair(ROOT, trial_id)
    result = align_repetitions(kinect, vicon, kinect_rate, vicon_rate)
    # Measured: m01_s01_e01 r = 0.91, RMS 0.17 m; m07_s01_e01 r = 0.84, RMS 0.12 m (docs/reference.md).
    assert result.correlation > min_correlation
    assert result.rms_m < 0.2
    assert result.kinect.shape == result.vicon.shape
    assert result.kinect.shape[0] >= 0.6 * min(kinect.shape[0] / kinect_rate, vicon.shape[0] / vicon_rate) * 100


def test_time_normalise_keeps_ends() -> None:
    series = np.cumsum(np.ones((37, 15, 3)), axis=0)
    normalised = time_normalise(series)
    assert normalised.shape == (101, 15, 3)
    np.testing.assert_allclose(normalised[[0, -1]], series[[0, -1]])
    np.testing.assert_allclose(normalised[50], 0.5 * (series[0] + series[-1]))


def test_bad_shapes_are_refused() -> None:
    with pytest.raises(AlignmentError, match=r"Kinect joint centres: expected an \(n_frames, n_joints, 3\)"):
        align_repetitions(np.zeros((10, 15)), np.zeros((10, 15, 3)))
    with pytest.raises(AlignmentError, match="need at least 4"):
        align_repetitions(np.zeros((2, 15, 3)), np.zeros((10, 15, 3)))


def test_kinect_time_scale_is_bounded_by_the_files_durations() -> None:
    # m08_s01_e05 (shoulder extension, side-on): 1.70 s of Kinect at 30 Hz, 1.98 s of Vicon (ratio 1.165).
    kinect, kinect_rate = kinect_joint_centres_model(KINECT / "m08_s01_e05_positions.txt.gz")
    vicon, vicon_rate = vicon_reference_centres(str(VICON / "m08_s01_e05_positions.txt.gz"))
    ratio = duration_ratio(kinect.shape[0], kinect_rate, vicon.shape[0], vicon_rate)
    assert ratio == pytest.approx(1.165, abs=0.01)
    # Unbounded, the correlation climbs as the stretched Kinect overlaps less of itself (measured: 2.5).
    unbounded = align_repetitions(kinect, vicon, kinect_rate, vicon_rate, time_scales=KINECT_TIME_SCALES)
    assert unbounded.kinect_time_scale > 2.0
    aligned = align_kinect_to_vicon(kinect, vicon, kinect_rate, vicon_rate)
    assert aligned.kinect_time_scale == pytest.approx(ratio, abs=0.02)
    # The whole Kinect file overlaps the Vicon one, and the right wrist peaks at the same time in both.
    kinect_s = aligned.kinect_time_scale * (kinect.shape[0] - 1) / kinect_rate
    assert aligned.kinect.shape[0] / aligned.rate_hz > 0.9 * kinect_s
    wrist = MODEL_JOINT_CENTRES.index("WristRight")
    peak_kinect = np.argmax(aligned.kinect[:, wrist, 1])
    peak_vicon = np.argmax(aligned.vicon[:, wrist, 1])
    assert abs(int(peak_kinect) - int(peak_vicon)) / aligned.rate_hz < 0.1


def test_durations_do_not_bound_a_pair_that_does_not_line_up_at_them() -> None:
    # m09_s01_e04: at its duration ratio (1.07) the best offset is 1.17 s of a 2.9 s repetition (the 40 %
    # the minimum overlap allows): not the same cut, so the search stays unbounded (measured 1.83 both).
    kinect, kinect_rate = kinect_joint_centres_model(KINECT / "m09_s01_e04_positions.txt.gz")
    vicon, vicon_rate = vicon_reference_centres(str(VICON / "m09_s01_e04_positions.txt.gz"))
    ratio = duration_ratio(kinect.shape[0], kinect_rate, vicon.shape[0], vicon_rate)
    at_ratio = align_repetitions(kinect, vicon, kinect_rate, vicon_rate, time_scales=(ratio, ratio))
    assert abs(at_ratio.offset_s) > MAX_DURATION_OFFSET * vicon.shape[0] / vicon_rate
    unbounded = align_repetitions(kinect, vicon, kinect_rate, vicon_rate, time_scales=KINECT_TIME_SCALES)
    assert unbounded.kinect_time_scale > ratio * (1 + KINECT_DURATION_TOLERANCE)
    aligned = align_kinect_to_vicon(kinect, vicon, kinect_rate, vicon_rate)
    assert aligned.kinect_time_scale == pytest.approx(unbounded.kinect_time_scale)


def test_scale_window_stays_inside_the_limits() -> None:
    assert scale_window(1.2, 0.4, (1.0, 2.5)) == pytest.approx((1.0, 1.68))
    assert scale_window(2.0, 0.4, (1.0, 2.5)) == pytest.approx((1.2, 2.5))
    # A Kinect file longer than the Vicon one, the Kinect no faster than nominal: the nominal rate.
    assert scale_window(0.6, 0.2, (1.0, 2.5)) == (1.0, 1.0)
    with pytest.raises(AlignmentError, match="tolerance must be >= 0"):
        scale_window(1.2, -0.1, (1.0, 2.5))
