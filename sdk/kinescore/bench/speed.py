"""`kinescore bench speed [--json]` (also `python bench/speed.py`): the time of one filter step.

The median wall time of one full CEKF step (kinematics, Jacobian, prediction, constrained update)
over a scripted squat session recorded by the simulated Kinect (kinescore.synth, `paper` noise), on
one core with single-threaded BLAS; in the same run, the same predict + update done by filterpy's
ExtendedKalmanFilter with the same F, Q, R, H and h (dense algebra, no constraints): F and Q rebuilt
from each frame's Δt, H from the model's Jacobian and h from its forward kinematics, as a filterpy
user would write it.
"""

from __future__ import annotations

import os
import time

import numpy as np

from kinescore.filter.cekf import ConstrainedEKF
from kinescore.model import DEFAULT_VARIANT, BodyModel
from kinescore.sensors import TrackingState, recording_measurement
from kinescore.synth import synthesize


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
