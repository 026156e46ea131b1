"""The Session: frames in, angles, events and a summary out; it never dies on a bad frame."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kinescore.filter.threads import THREAD_VARIABLES
from kinescore.sensors import Frame, TrackingState, read_recording
from kinescore.session import Session, SessionSummary

DATA = Path(__file__).parent / "data"
KERAAL = DATA / "sensors" / "G3-Kinect-ELK-P1T1-Unknown-C-0.txt"


@pytest.fixture(scope="module")
def keraal():
    return read_recording(KERAAL)


def _blank(t: float) -> Frame:
    return Frame(t, np.full((25, 3), np.nan), np.zeros(25, dtype=np.int8))


def test_push_returns_angles_lengths_and_quality(keraal) -> None:
    session = Session("trunk_tilt_frontal")
    result = None
    for frame in keraal.frames[:30]:
        result = session.push(frame)
    assert result is not None and not result.skipped
    rotations = {n for n, r in zip(session.model.coordinate_names, session.model.rotation_mask, strict=True) if r}
    assert rotations | {"shoulder_elevation_r", "shoulder_elevation_l"} == set(result.angles_deg)
    # A degrees field holds degrees: the pelvis position is metres, in its own field.
    assert set(result.pelvis_position_m) == {"pelvis_tx", "pelvis_ty", "pelvis_tz"}
    assert 1.0 < -result.pelvis_position_m["pelvis_tx"] < 5.0  # the subject stands 1-5 m in front of the camera
    assert all(np.isfinite(v) for v in result.angles_deg.values())
    assert 0.3 < result.lengths_m["trunk"] < 0.7
    assert result.quality.tracked + result.quality.inferred + result.quality.missing == 15
    status = session.status()
    assert status.state == "running" and status.exercise == "trunk_tilt_frontal"


def test_bad_frames_are_reported_and_skipped_never_raised(keraal) -> None:
    session = Session("trunk_tilt_frontal")
    for frame in keraal.frames[:20]:
        session.push(frame)
    before = session.push(keraal.frames[20])
    # Out of order, a duplicate time, something that is not a frame: reported, state untouched.
    stale = session.push(keraal.frames[5])
    assert stale.skipped and "not after the previous frame" in stale.error
    duplicate = session.push(keraal.frames[20])
    assert duplicate.skipped
    junk = session.push("not a frame")  # type: ignore[arg-type]
    assert junk.skipped and "not a kinescore Frame" in junk.error
    after = session.push(keraal.frames[21])
    assert not after.skipped
    assert abs(after.angles_deg["lumbar_bending"] - before.angles_deg["lumbar_bending"]) < 10.0
    summary = session.summary()
    assert summary.errors == 3 and summary.frames == 22


def test_tracking_lost_and_regained_events(keraal) -> None:
    session = Session("trunk_tilt_frontal")
    for frame in keraal.frames[:30]:
        session.push(frame)
    t0 = keraal.frames[29].t
    lost = []
    for k in range(1, 31):  # one second with nobody in view: pure predictions, then "tracking lost"
        result = session.push(_blank(t0 + k / 30))
        assert not result.skipped and all(np.isfinite(v) for v in result.angles_deg.values())
        assert result.quality.predicted_only
        lost += [e for e in result.events if e.type == "tracking_lost"]
    assert len(lost) == 1
    frame = keraal.frames[30]
    back = session.push(Frame(t0 + 32 / 30, frame.positions, frame.tracking))
    assert [e.type for e in back.events if e.type.startswith("tracking")] == ["tracking_regained"]


def test_partially_tracked_frame_uses_what_is_there(keraal) -> None:
    session = Session("trunk_tilt_frontal")
    for frame in keraal.frames[:30]:
        session.push(frame)
    frame = keraal.frames[30]
    positions = frame.positions.copy()
    positions[[6, 10]] = np.nan  # both wrists missing
    tracking = frame.tracking.copy()
    tracking[[5, 9]] = TrackingState.INFERRED  # both elbows inferred
    result = session.push(Frame(frame.t, positions, tracking))
    assert not result.skipped
    assert result.quality.missing >= 2 and result.quality.inferred >= 2


def test_quality_is_counted_before_the_filter_starts(keraal) -> None:
    from kinescore.sensors.kinect import KINECT_INDEX

    frame = keraal.frames[0]
    positions = np.full((25, 3), np.nan)
    tracking = np.zeros(25, dtype=np.int8)
    for name, state in (("SpineBase", TrackingState.TRACKED), ("HipLeft", TrackingState.TRACKED)):
        positions[KINECT_INDEX[name]] = frame.positions[KINECT_INDEX[name]]
        tracking[KINECT_INDEX[name]] = state
    positions[KINECT_INDEX["HipRight"]] = frame.positions[KINECT_INDEX["HipRight"]]
    tracking[KINECT_INDEX["HipRight"]] = TrackingState.INFERRED
    result = Session("deep_squat").push(Frame(frame.t, positions, tracking))  # too few centres to start
    assert not result.skipped and result.angles_deg == {}
    quality = result.quality
    assert (quality.tracked, quality.inferred, quality.missing) == (2, 1, 12)
    assert quality.nis is None and not quality.predicted_only


def test_finish_and_summary_serialise(keraal, tmp_path) -> None:
    session = Session("trunk_tilt_frontal", session_id="abc123")
    for frame in keraal.frames:
        session.push(frame)
    summary = session.finish()
    assert session.done
    ignored = session.push(_blank(keraal.frames[-1].t + 1.0))
    assert ignored.skipped
    data = json.loads(summary.model_dump_json(by_alias=True))
    assert data["schema"] == 1 and data["session_id"] == "abc123" and data["exercise"] == "trunk_tilt_frontal"
    assert data["frames"] == len(keraal.frames)
    assert SessionSummary.model_validate(data) == summary
    for rep in data["reps"]:
        assert {"index", "side", "t_start", "t_end", "rom", "score", "partial"} <= set(rep)
        assert rep["side"] in ("left", "right", "both")
        assert 0 <= rep["score"] <= 100


def test_bad_profile_and_override_errors_name_the_field() -> None:
    with pytest.raises(ValueError, match="target_rom"):
        Session("deep_squat", overrides={"target_rom.knee_angel_r": 90})
    with pytest.raises(ValueError):
        Session("deep_sqaut")


def test_sessions_share_the_model_and_not_its_workspace(keraal) -> None:
    # The service steps sessions from several threads: they share one immutable model, and each step
    # computes in its thread's own Pinocchio Data (kinescore.model.body), so concurrent sessions agree.
    import threading

    first, second = Session("trunk_tilt_frontal"), Session("trunk_tilt_frontal")
    assert first.model is second.model and first.filter.kin is second.filter.kin
    expected = Session("trunk_tilt_frontal")
    for frame in keraal.frames:
        last_expected = expected.push(frame)
    results: dict[int, object] = {}

    def run(session: Session, key: int) -> None:
        for frame in keraal.frames:
            results[key] = session.push(frame)

    threads = [threading.Thread(target=run, args=(s, k)) for k, s in enumerate((first, second))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for result in results.values():
        assert result.angles_deg == last_expected.angles_deg


def test_a_tracking_gap_holds_the_last_measured_pose_after_the_prediction_window() -> None:
    """An avatar driven by the frames must not fly off during a 2 s gap (issue 14): predict 0.2 s, then hold."""
    from kinescore.sensors.frame import Frame
    from kinescore.session.session import PREDICTION_WINDOW_S
    from kinescore.synth import synthesize

    frames = synthesize("deep_squat", reps=2, seed=4).recording.frames
    gap = range(60, 120)  # 2 s at 30 Hz with no body
    session = Session("deep_squat")
    results = []
    for k, frame in enumerate(frames):
        if k in gap:
            frame = Frame(frame.t, np.full_like(frame.positions, np.nan), np.zeros_like(frame.tracking))
        results.append(session.push(frame))
    last_measured = results[gap.start - 1]
    t_gap = frames[gap.start - 1].t
    for result in results[gap.start : gap.stop]:
        assert result.quality.predicted_only
        if result.t - t_gap > PREDICTION_WINDOW_S:
            assert result.quality.pose_held
            assert result.angles_deg == last_measured.angles_deg
            assert result.pelvis_position_m == last_measured.pelvis_position_m
            assert result.lengths_m == last_measured.lengths_m
        else:
            assert not result.quality.pose_held
    assert sum(r.quality.pose_held for r in results) >= len(gap) - 7
    after = results[gap.stop + 5]
    assert not after.quality.pose_held and not after.quality.predicted_only


_BLAS_THREADS_AFTER_A_SESSION = """
import threadpoolctl
threadpoolctl.threadpool_limits(2, user_api="blas")  # a program whose BLAS runs 2 threads
from kinescore.session import Session
Session("deep_squat")
print(sorted({i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"}))
"""


@pytest.mark.parametrize(("environment", "threads"), [({}, "[1]"), ({"OPENBLAS_NUM_THREADS": "2"}, "[2]")])
def test_a_session_runs_blas_on_one_thread_unless_the_program_chose(environment, threads):
    # Multi-threaded BLAS made each frame ~20x slower (the filter's matrices are small: filter/threads.py).
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES} | environment
    done = subprocess.run(
        [sys.executable, "-c", _BLAS_THREADS_AFTER_A_SESSION], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == threads
