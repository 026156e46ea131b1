"""`kinescore bench speed [--json]` (also `python bench/speed.py`): the time of one filter step.

The median wall time of one full CEKF step (kinematics, Jacobian, prediction, constrained update)
over a scripted squat session recorded by the simulated Kinect (kinescore.synth, `paper` noise), on
one core with single-threaded BLAS; in the same run, the same predict + update done by filterpy's
ExtendedKalmanFilter with the same F, Q, R, H and h (dense algebra, no constraints): F and Q rebuilt
from each frame's Δt, H from the model's Jacobian and h from its forward kinematics, as a filterpy
user would write it.

With `--sessions N`, also a worker's whole per-frame work outside Zenoh (`bench_worker`): N live
sessions of one exercise profile stepped in turn, as a worker's frame thread steps them, each frame
decoded from its sensor message, pushed through its Session (the profile's filter with its priors,
the repetition detector, the feedback) and its frame result encoded. CPU time per frame, split into
decoding, the filter step, the rest of the Session and encoding; and the filter step of the same
profile on one session alone, for comparison (N sessions' covariances do not fit in a core's cache).
Also the tail of one frame's whole work (p99, max, and how many frames took over 1 ms: a repetition's
report, a filter's restart from a fit), the time every other session on that thread waits behind it.
Then a second pass over the same sessions (WORKER_PARTS_FRAMES more frames each, timed apart so that its
clock calls do not weigh on the figures above) splits the rest of the Session into the camera-to-model
measurement, the repetition detector, the feedback (cues and progress) and the rest: building the
frame's result (its angles, pelvis and lengths, quality, events), with the instruments' own cost (~0.4 µs
a timed call outside what it times) taken off. They add up to that pass's rest, close to the first's.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from kinescore import messages
from kinescore.filter.cekf import ConstrainedEKF
from kinescore.model import DEFAULT_VARIANT, BodyModel
from kinescore.sensors import TrackingState, recording_measurement
from kinescore.session import Session
from kinescore.synth import synthesize
from kinescore.transport.sensor import scripted_frames

WORKER_EXERCISE = "deep_squat"
WORKER_WARM_FRAMES = 40  # each session's first frames, not timed: its filter starts (a one-frame fit)
WORKER_STAGGER = 37  # frames between two sessions' starting points in the script (as bench latency's sensors)
WORKER_PARTS_FRAMES = 100  # frames of each session in the pass that splits the rest of the Session into parts


def _median_us(samples: list[float]) -> float:
    return float(np.median(samples) * 1e6)


def benchmark_frames(
    model: BodyModel, n_frames: int, seed: int = 0
) -> tuple[str, list[tuple[float, np.ndarray, np.ndarray]]]:
    """(source, [(t, centres (15, 3), states (15,))]): a scripted squat session recorded by the
    simulated Kinect (`paper` noise: dropped and inferred joints, jittered times), n_frames long."""
    frames: list[tuple[float, np.ndarray, np.ndarray]] = []
    reps = max(3, n_frames // 100)
    while len(frames) < n_frames:
        recording = synthesize("squat_lateral_arms", reps=reps, seed=seed, noise="paper").recording
        frames = list(zip(*recording_measurement(recording.frames), strict=True))
        reps *= 2
    return "synth squat_lateral_arms (paper noise)", frames[:n_frames]


def bench_speed(n_frames: int = 3000, variant: str = DEFAULT_VARIANT, seed: int = 0) -> dict[str, float | int | str]:
    """Time the CEKF step and filterpy's EKF step on the same frames (single-threaded BLAS)."""
    from filterpy.kalman import ExtendedKalmanFilter
    from threadpoolctl import threadpool_limits

    model = BodyModel(variant)
    source, frames = benchmark_frames(model, n_frames + 1, seed)
    with threadpool_limits(1):
        cekf = ConstrainedEKF(model)
        cekf.step(*frames[0])
        start_state, start_cov = cekf.x.copy(), cekf.P.copy()
        wall, cpu = [], []
        for t, z, states in frames[1:]:
            w0, c0 = time.perf_counter(), time.thread_time()
            cekf.step(t, z, states)
            cpu.append(time.thread_time() - c0)
            wall.append(time.perf_counter() - w0)

        ekf = ExtendedKalmanFilter(dim_x=cekf.n_state, dim_z=45)
        ekf.x, ekf.P = start_state.copy(), start_cov.copy()
        rows = np.arange(45).reshape(15, 3)

        def jacobian(x: np.ndarray, usable: np.ndarray) -> np.ndarray:
            h = np.zeros((3 * int(usable.sum()), cekf.n_state))
            h[:, cekf.param_columns] = model.kinematics(x[cekf.param_columns]).jacobian[rows[usable].ravel()]
            return h

        def measure(x: np.ndarray, usable: np.ndarray) -> np.ndarray:
            return model.positions(x[cekf.param_columns])[usable].ravel()

        fp_wall, fp_cpu = [], []
        previous = frames[0][0]
        for t, z, states in frames[1:]:
            w0, c0 = time.perf_counter(), time.thread_time()
            # Δt changes every frame, so F and Q are rebuilt as any filterpy user must (eq. 2, eq. 6).
            ekf.F, ekf.Q = cekf.transition_matrix(t - previous), cekf.process_noise_matrix(t - previous)
            ekf.predict()
            usable = np.isfinite(z).all(axis=1) & (states != TrackingState.NOT_TRACKED)
            if usable.any():
                r = cekf.measurement_covariance(usable, states == TrackingState.INFERRED)
                ekf.update(z[usable].ravel(), jacobian, measure, R=r, args=(usable,), hx_args=(usable,))
            fp_cpu.append(time.thread_time() - c0)
            fp_wall.append(time.perf_counter() - w0)
            previous = t
    cekf_us, filterpy_us = _median_us(wall), _median_us(fp_wall)
    return {
        "cekf_us_per_frame": round(cekf_us, 1),
        "filterpy_us_per_frame": round(filterpy_us, 1),
        "speedup": round(filterpy_us / cekf_us, 2),
        "cekf_cpu_us_per_frame": round(_median_us(cpu), 1),
        "filterpy_cpu_us_per_frame": round(_median_us(fp_cpu), 1),
        "frames": n_frames,
        "input": source,
        "variant": variant,
        "n_state": cekf.n_state,
        "load_average_1min": round(os.getloadavg()[0], 2),
    }


class _Timed:
    """A call that adds its CPU time to a total (a bench's instrument, put on an instance or a module)."""

    def __init__(self, call: Any) -> None:
        self.call, self.cpu_s, self.count = call, 0.0, 0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        start = time.thread_time()
        out = self.call(*args, **kwargs)
        self.cpu_s += time.thread_time() - start
        self.count += 1
        return out


def _instrument_cost_s(calls: int = 2000) -> float:
    """CPU time one `_Timed` call adds outside the time it measures (its clock calls, its bookkeeping): what
    the parts pass takes off the rest it splits, so that the instruments' own cost is nobody's part."""

    def nothing() -> None:
        return None

    timed, clock = _Timed(nothing), time.thread_time
    start = clock()
    for _ in range(calls):
        timed()
    wrapped = clock() - start
    start = clock()
    for _ in range(calls):
        nothing()
    bare = clock() - start
    return max(0.0, (wrapped - timed.cpu_s - bare) / calls)


def _timed_step(session: Session) -> _Timed:
    """The session's filter step, timed (the filter's `step` replaced on the instance)."""
    timed = _Timed(session.filter.step)
    setattr(session.filter, "step", timed)  # noqa: B010 (an instrument on the instance, not the class)
    return timed


def _session_rest_parts(
    sessions: list[Session], payloads: list[bytes], starts: list[int], first: int, steps: list[_Timed]
) -> dict[str, float]:
    """CPU µs per frame of the rest of the Session (push minus the filter step) by part, over
    WORKER_PARTS_FRAMES more frames of each session from sample `first` on (the module's doc)."""
    import kinescore.session.session as session_module

    measurement = _Timed(session_module.model_measurement)
    detectors = [_Timed(session.detector.update) for session in sessions]
    feedbacks = [(_Timed(session.feedback.cues), _Timed(session.feedback.progress)) for session in sessions]
    for session, detector, (cues, progress) in zip(sessions, detectors, feedbacks, strict=True):
        setattr(session.detector, "update", detector)  # noqa: B010 (instruments on the instances)
        setattr(session.feedback, "cues", cues)  # noqa: B010
        setattr(session.feedback, "progress", progress)  # noqa: B010
    step_before = sum(timed.cpu_s for timed in steps)
    push_s, clock = 0.0, time.thread_time
    setattr(session_module, "model_measurement", measurement)  # noqa: B010 (an instrument in the module)
    try:
        for k in range(first, first + WORKER_PARTS_FRAMES):
            for session, start in zip(sessions, starts, strict=True):
                frame = messages.decode_sensor_frame(payloads[start + k], source="bench")
                c0 = clock()
                session.push(frame)
                push_s += clock() - c0
    finally:
        setattr(session_module, "model_measurement", measurement.call)  # noqa: B010
    count = len(sessions) * WORKER_PARTS_FRAMES
    calls = measurement, *detectors, *(timed for pair in feedbacks for timed in pair)
    instruments_s = _instrument_cost_s() * sum(timed.count for timed in calls)
    rest_s = push_s - (sum(timed.cpu_s for timed in steps) - step_before) - instruments_s
    parts = {
        "model_measurement": measurement.cpu_s,
        "detector": sum(timed.cpu_s for timed in detectors),
        "feedback": sum(cues.cpu_s + progress.cpu_s for cues, progress in feedbacks),
    }
    parts["result"] = rest_s - sum(parts.values())
    return {name: round(cpu_s / count * 1e6, 1) for name, cpu_s in parts.items()}


def bench_worker(n_sessions: int, n_frames: int = 200, exercise: str = WORKER_EXERCISE) -> dict[str, Any]:
    """CPU µs per frame of a worker's work on `n_sessions` sessions stepped in turn, `n_frames` each (the module's doc)."""
    from threadpoolctl import threadpool_limits

    needed = WORKER_STAGGER * n_sessions % 600 + WORKER_WARM_FRAMES + n_frames + WORKER_PARTS_FRAMES + 600
    payloads = [messages.encode_sensor_frame(f) for f in scripted_frames(exercise, reps=10, seed=0, min_frames=needed)]
    starts = [WORKER_STAGGER * j % 600 for j in range(n_sessions)]
    parts = {"decode": 0.0, "session": 0.0, "encode": 0.0}
    whole: list[float] = []  # each frame's decode + push + encode (s)
    clock = time.thread_time
    with threadpool_limits(1):
        sessions = [Session(exercise, overrides={"reps": 10_000}) for _ in range(n_sessions)]
        for session, start in zip(sessions, starts, strict=True):
            for payload in payloads[start : start + WORKER_WARM_FRAMES]:
                session.push(messages.decode_sensor_frame(payload))
        steps = [_timed_step(session) for session in sessions]
        for k in range(WORKER_WARM_FRAMES, WORKER_WARM_FRAMES + n_frames):
            for session, start in zip(sessions, starts, strict=True):
                c0 = clock()
                frame = messages.decode_sensor_frame(payloads[start + k], source="bench")
                c1 = clock()
                result = session.push(frame)
                c2 = clock()
                messages.encode_frame(result)
                _ = session.progress  # what Live.process compares for a status after every frame
                c3 = clock()
                parts["decode"] += c1 - c0
                parts["session"] += c2 - c1
                parts["encode"] += c3 - c2
                whole.append(c3 - c0)
        step_s = sum(timed.cpu_s for timed in steps)
        rest_parts = _session_rest_parts(sessions, payloads, starts, WORKER_WARM_FRAMES + n_frames, steps)
        alone = Session(exercise, overrides={"reps": 10_000})
        for payload in payloads[:WORKER_WARM_FRAMES]:
            alone.push(messages.decode_sensor_frame(payload))
        alone_step = _timed_step(alone)
        for payload in payloads[WORKER_WARM_FRAMES : WORKER_WARM_FRAMES + n_frames]:
            alone.push(messages.decode_sensor_frame(payload))
    count = n_sessions * n_frames
    per_frame = {name: round(cpu_s / count * 1e6, 1) for name, cpu_s in parts.items()}
    return {
        "sessions": n_sessions,
        "frames_per_session": n_frames,
        "exercise": exercise,
        "cpu_us_per_frame": round(sum(parts.values()) / count * 1e6, 1),
        "decode_us": per_frame["decode"],
        "filter_step_us": round(step_s / count * 1e6, 1),
        "session_rest_us": round((parts["session"] - step_s) / count * 1e6, 1),
        "session_rest_parts_us": rest_parts,
        "encode_us": per_frame["encode"],
        "filter_step_one_session_us": round(alone_step.cpu_s / n_frames * 1e6, 1),
        "frame_p99_us": round(float(np.percentile(whole, 99)) * 1e6, 1),
        "frame_max_us": round(max(whole) * 1e6, 1),
        "frames_over_1ms": sum(1 for cpu_s in whole if cpu_s > 1e-3),
        "reinitialisations": sum(session.summary().reinitialisations for session in sessions),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
