"""Shared fixtures: one model per variant (building one is not free), a random feasible pose, and a
scripted moving pose with white noise (`synthetic_session`: every joint tracked, truth known)."""

from __future__ import annotations

import numpy as np
import pytest

from kinescore.model import BodyModel


@pytest.fixture(scope="session")
def model() -> BodyModel:
    return BodyModel()


@pytest.fixture(scope="session")
def paper_model() -> BodyModel:
    return BodyModel("paper22")


def random_feasible_pose(model: BodyModel, rng: np.random.Generator, min_hinge_deg: float = 15.0) -> np.ndarray:
    """A pose strictly inside the joint limits, knees and elbows flexed at least `min_hinge_deg`.

    Ball joints stay 20° away from the Z-X-Y Euler singularity (adduction ±90°), where
    flexion and rotation are not separable from joint centres by any method.
    """
    params = model.neutral()
    lo, hi = model.lower + np.deg2rad(2.0), model.upper - np.deg2rad(2.0)
    for i, c in enumerate(model.coordinates):
        if not c.is_rotation:
            continue
        a, b = lo[i], hi[i]
        if c.name.startswith(("knee_angle", "elbow_flex")):
            a = max(a, np.deg2rad(min_hinge_deg))
        if c.name.startswith(("hip_adduction", "arm_add", "pelvis_list")):
            a, b = max(a, np.deg2rad(-70.0)), min(b, np.deg2rad(70.0))
        if c.name.startswith("pelvis_"):
            a, b = max(a, np.deg2rad(-45.0)), min(b, np.deg2rad(45.0))
        params[i] = rng.uniform(a, b)
    params[:3] = rng.uniform([-3.0, -0.5, -0.5], [-1.5, 0.5, 0.5])
    params[model.n_coords :] *= rng.uniform(0.85, 1.15, model.n_lengths)
    return params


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
