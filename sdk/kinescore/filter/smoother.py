"""Rauch–Tung–Striebel smoothing of a whole filtered recording, for reports where latency does not matter.

The backward pass uses the filter's own posteriors, priors and transition matrices (stored when the
filter runs with keep_history=True):  C_k = P_k Fᵀ (P⁻_{k+1})⁻¹ (a Cholesky solve),
X^s_k = X_k + C_k (X^s_{k+1} − X⁻_{k+1}),  P^s_k = P_k + C_k (P^s_{k+1} − P⁻_{k+1}) C_kᵀ.
A re-initialisation starts a new segment, smoothed on its own. The smoothed states are then put back
inside the constraints of their frame with the same projection the filter uses (W = I: clamping),
because the RTS combination of two feasible estimates with different gains can leave the box.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from kinescore.filter.noise import transition
from kinescore.filter.records import FilterOutput, StepRecord


def rts_smooth(history: list[StepRecord], n_coords: int, n_lengths: int) -> np.ndarray:
    """(n_frames, n_state) smoothed states, each inside its frame's constraints."""
    n = len(history)
    if n == 0:
        return np.zeros((0, 3 * n_coords + n_lengths))
    smoothed = np.empty((n, history[0].x_post.size))
    k = n - 1
    while k >= 0:
        x_s, p_s = history[k].x_post.copy(), history[k].p_post.copy()
        smoothed[k] = x_s
        # Walk back while frame k was predicted from frame k-1 (no re-initialisation at k).
        while k > 0 and history[k].x_prior is not None:
            later, earlier = history[k], history[k - 1]
            f = transition(n_coords, n_lengths, later.dt)
            factor = cho_factor(later.p_prior, lower=True, check_finite=False)
            gain = cho_solve(factor, f @ earlier.p_post, check_finite=False).T  # P_k Fᵀ (P⁻_{k+1})⁻¹
            x_s = earlier.x_post + gain @ (x_s - later.x_prior)
            p_s = earlier.p_post + gain @ (p_s - later.p_prior) @ gain.T
            p_s = 0.5 * (p_s + p_s.T)
            k -= 1
            smoothed[k] = x_s
        k -= 1
    for i, record in enumerate(history):
        smoothed[i] = record.bounds.project(smoothed[i]).state
    return smoothed


def smooth_outputs(
    outputs: list[FilterOutput],
    history: list[StepRecord],
    n_coords: int,
    n_lengths: int,
    report: Callable[[np.ndarray, np.ndarray, np.ndarray | None], tuple[np.ndarray, np.ndarray]] | None = None,
) -> list[FilterOutput]:
    """The filter's outputs with params and velocities replaced by their smoothed values.

    `report(params, velocities, previous params)`: the state's coordinates -> the reported ones (the
    filter's `report_state`, for a filter whose shoulders are exponential coordinates), frame by frame.
    """
    if len(outputs) != len(history):
        raise ValueError(f"{len(outputs)} outputs but {len(history)} history records: run the filter with keep_history")
    states = rts_smooth(history, n_coords, n_lengths)
    columns = np.concatenate([np.arange(n_coords), 3 * n_coords + np.arange(n_lengths)])
    smoothed, previous = [], None
    for out, state in zip(outputs, states, strict=True):
        params, velocities = state[columns], state[n_coords : 2 * n_coords].copy()
        if report is not None:
            params, velocities = report(params, velocities, previous)
            previous = params
        smoothed.append(replace(out, params=params, velocities=velocities))
    return smoothed
