"""Process and measurement noise of the CEKF: eq. 6 (Q from σ²), eq. 7 (σ² from frequency content), R.

Q is block-diagonal: for each coordinate j a 3×3 block σ_j² GᵀG over (θ_j, θ̇_j, θ̈_j) with
G = [Δt³/6, Δt²/2, Δt] (eq. 6), and zero for the segment lengths so that they converge to constants.
R is diagonal: one variance per joint centre and model axis, as the tuning gives them (model axes, the
frame the joint centres arrive in).
"""

from __future__ import annotations

from math import exp, pi

import numpy as np

from kinescore.filter.tuning import GROUP_OF_COORDINATE, FilterTuning
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES, N_JOINT_CENTRES


def sigma2_per_coordinate(coordinate_names: tuple[str, ...], tuning: FilterTuning) -> np.ndarray:
    """σ² of every coordinate: its own value if given, else its group's."""
    unknown = sorted(set(tuning.sigma2_per_coordinate) - set(coordinate_names))
    if unknown:
        raise ValueError(f"sigma2_per_coordinate names unknown coordinate(s) {unknown}")
    values = []
    for name in coordinate_names:
        if name in tuning.sigma2_per_coordinate:
            values.append(tuning.sigma2_per_coordinate[name])
        elif name in GROUP_OF_COORDINATE:
            values.append(tuning.sigma2[GROUP_OF_COORDINATE[name]])
        else:
            raise ValueError(f"coordinate {name!r} belongs to no σ² group; give it in sigma2_per_coordinate")
    return np.array(values, dtype=float)


def noise_gain(dt: float) -> np.ndarray:
    """G of eq. 6: how a jerk impulse over Δt moves (θ, θ̇, θ̈)."""
    return np.array([dt**3 / 6.0, dt**2 / 2.0, dt])


def process_noise_blocks(sigma2: np.ndarray, dt: float) -> np.ndarray:
    """(n_coords, 3, 3): Q_j = σ_j² GᵀG (eq. 6)."""
    g = noise_gain(dt)
    return sigma2[:, None, None] * np.outer(g, g)[None, :, :]


def process_noise(sigma2: np.ndarray, n_lengths: int, dt: float) -> np.ndarray:
    """The dense Q over X = [θ, θ̇, θ̈, L] (for reference implementations and tests)."""
    n = sigma2.shape[0]
    q = np.zeros((3 * n + n_lengths, 3 * n + n_lengths))
    blocks = process_noise_blocks(sigma2, dt)
    idx = np.arange(n)
    for a in range(3):
        for b in range(3):
            q[a * n + idx, b * n + idx] = blocks[:, a, b]
    return q


def transition(n_coords: int, n_lengths: int, dt: float) -> np.ndarray:
    """The dense F of eq. 2 (constant acceleration per coordinate, constant lengths)."""
    n = n_coords
    f = np.eye(3 * n + n_lengths)
    eye = np.eye(n)
    f[:n, n : 2 * n] = dt * eye
    f[:n, 2 * n : 3 * n] = 0.5 * dt**2 * eye
    f[n : 2 * n, 2 * n : 3 * n] = dt * eye
    return f


def sigma2_from_frequency(amplitude: float, omega_max: float, dt: float) -> float:
    """Eq. 7 (De Groote et al. 2008): σ² = ((A ω⁴ e^{ωΔt} / 4π) Δt)² / (3Δt); ω in rad/s."""
    return ((amplitude * omega_max**4 * exp(omega_max * dt) / (4.0 * pi)) * dt) ** 2 / (3.0 * dt)


def frequency_content(trajectory: np.ndarray, dt: float, power_fraction: float = 0.99) -> tuple[float, float]:
    """Amplitude A and cut-off ω_max (rad/s) of an evenly sampled trajectory, by FFT.

    A is the largest single-sided harmonic amplitude (mean removed); ω_max is the frequency below which
    `power_fraction` of the signal power lies.
    """
    x = np.asarray(trajectory, dtype=float)
    if x.ndim != 1 or x.size < 8 or not np.isfinite(x).all():
        raise ValueError(f"need a finite 1-D trajectory of at least 8 samples, got shape {x.shape}")
    if not (0.0 < power_fraction < 1.0):
        raise ValueError(f"power_fraction must be in (0, 1), got {power_fraction}")
    spectrum = np.fft.rfft(x - x.mean())
    freqs = np.fft.rfftfreq(x.size, dt)
    amplitudes = 2.0 * np.abs(spectrum) / x.size
    power = np.abs(spectrum[1:]) ** 2
    if power.sum() <= 0.0:
        return 0.0, 0.0
    cumulative = np.cumsum(power) / power.sum()
    cut = int(np.searchsorted(cumulative, power_fraction))
    return float(amplitudes[1:].max()), float(2.0 * pi * freqs[1:][min(cut, power.size - 1)])


def sigma2_from_trajectory(trajectory: np.ndarray, dt: float, power_fraction: float = 0.99) -> float:
    """σ² of one coordinate from a reference trajectory (eq. 7 with A and ω_max from its FFT)."""
    amplitude, omega = frequency_content(trajectory, dt, power_fraction)
    return sigma2_from_frequency(amplitude, omega, dt)


def measurement_variances(tuning: FilterTuning) -> np.ndarray:
    """(15, 3) joint-centre error variances along the model axes, in the model's joint-centre order."""
    r = tuning.r
    rows = [r.per_joint[name] for name in MODEL_JOINT_CENTRES] if r.per_joint else [r.variance.as_tuple()]
    return np.broadcast_to(np.asarray(rows, dtype=float), (N_JOINT_CENTRES, 3)).copy()


def measurement_bias(tuning: FilterTuning) -> np.ndarray:
    """(3,) the systematic joint-centre error in model axes (subtracted from every centre)."""
    return np.asarray(tuning.r.bias.as_tuple() if tuning.r.bias else (0.0, 0.0, 0.0), dtype=float)
