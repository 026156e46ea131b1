"""Benchmarks of the filter, run by `kinescore bench speed|accuracy [--json]` (bench/*.py are thin wrappers).

accuracy: kinescore.filter.accuracy (scripted sessions, five methods, docs/accuracy.md).

speed: the median wall time of one full CEKF step (kinematics, Jacobian, prediction, constrained
update) over a scripted squat session recorded by the simulated Kinect (kinescore.synth; a moving
pose through model.positions plus white noise when synth is not installed), on one core with
single-threaded BLAS; in the same run, the same predict + update done by filterpy's
ExtendedKalmanFilter with the same F, Q, R, H and h (dense algebra, no constraints): F and Q rebuilt
from each frame's Δt, H from the model's Jacobian and h from its forward kinematics, as a filterpy
user would write it.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from kinescore.filter.cekf import ConstrainedEKF
from kinescore.model import DEFAULT_VARIANT, BodyModel
from kinescore.sensors import TrackingState, recording_measurement

# Coordinates moved by the synthetic pose: (name, mean rad, amplitude rad, frequency Hz).
SYNTHETIC_MOTION: tuple[tuple[str, float, float, float], ...] = (
    ("hip_flexion_r", 0.5, 0.4, 0.5),
    ("hip_flexion_l", 0.5, 0.4, 0.5),
    ("knee_angle_r", 0.8, 0.6, 0.5),
    ("knee_angle_l", 0.8, 0.6, 0.5),
    ("arm_flex_r", 0.9, 0.7, 0.4),
    ("arm_add_l", -0.5, 0.3, 0.4),
    ("elbow_flex_r", 0.7, 0.4, 0.6),
    ("elbow_flex_l", 0.5, 0.3, 0.6),
    ("lumbar_extension", -0.2, 0.15, 0.25),
)


def synthetic_session(
    model: BodyModel, n_frames: int, seed: int = 0, noise_m: float = 0.015, rate_hz: float = 30.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times (n,), true params (n, n_params), noisy centres (n, 15, 3)): a scripted moving pose."""
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.8, 1.2, n_frames) / rate_hz)
    truth = np.tile(model.neutral(), (n_frames, 1))
    for name, mean, amplitude, freq in SYNTHETIC_MOTION:
        if name in model.coordinate_names:
            truth[:, model.index(name)] = mean + amplitude * np.sin(2.0 * np.pi * freq * times)
    truth[:, model.index("pelvis_ty")] = -0.1 + 0.1 * np.sin(2.0 * np.pi * 0.5 * times)
    centres = np.stack([model.positions(p) for p in truth]) + rng.normal(0.0, noise_m, (n_frames, 15, 3))
    return times, truth, centres


def _median_us(samples: list[float]) -> float:
    return float(np.median(samples) * 1e6)


def benchmark_frames(
    model: BodyModel, n_frames: int, seed: int = 0
) -> tuple[str, list[tuple[float, np.ndarray, np.ndarray]]]:
    """(source, [(t, centres (15, 3), states (15,))]): a scripted squat session recorded by the
    simulated Kinect (kinescore.synth, `paper` noise: dropped and inferred joints, jittered times), or,
    without the synth package, `synthetic_session` (white noise, every joint tracked)."""
    try:
        from kinescore.synth import synthesize
    except ImportError:
        times, _, centres = synthetic_session(model, n_frames, seed)
        tracked = np.full(15, int(TrackingState.TRACKED), dtype=np.int8)
        return "synthetic_session", [(t, c, tracked) for t, c in zip(times, centres, strict=True)]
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


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("bench", help="benchmarks of the filter (speed, accuracy)", description=__doc__)
    parser.add_argument("which", choices=["speed", "accuracy"], help="which benchmark")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--frames", type=int, default=3000, help="speed: frames to time (default 3000)")
    parser.add_argument("--variant", default=DEFAULT_VARIANT, help="model variant")
    parser.add_argument("--markdown", default=None, help="accuracy: also write the tables to this file")
    parser.set_defaults(func=_run)


def _print(result: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:28s} {value}")


def _run(args: argparse.Namespace) -> int:
    if args.which == "accuracy":
        from kinescore.filter.accuracy import bench_accuracy, markdown

        result = bench_accuracy(args.variant)
        if args.markdown:
            command = f"kinescore bench accuracy --variant {args.variant} --markdown {args.markdown}"
            with open(args.markdown, "w", encoding="utf-8") as handle:
                handle.write(markdown(result, command))
        _print(result, args.json)
        return 0
    if args.frames < 1:
        raise ValueError(f"--frames must be positive, got {args.frames}")
    _print(bench_speed(args.frames, args.variant), args.json)
    return 0
