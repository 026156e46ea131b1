"""The continuous sessions of `kinescore bench real`: repetition files played back to back, with rests,
holds, a start in the middle or incorrect repetitions in between, and the truth spans they carry
(kinescore.bench.real has the whole method)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kinescore.bench.real_files import KINECT_RATE_HZ, RepFile, Source

MIN_STILL_FRAMES = 3  # 0.1 s at 30 Hz
REST_S = (1.0, 3.0)
HOLD_S = (1.0, 3.0)
HOLD_SPAN_S = 0.1


@dataclass
class Truth:
    t_start: float
    t_end: float
    file: RepFile
    counts: bool  # False: cut in the middle, must not be counted


@dataclass
class Built:
    """One continuous session from one device: frames, clock, truth and the inserted rests."""

    kind: str
    centres: np.ndarray
    states: np.ndarray
    geometric: np.ndarray
    times: np.ndarray
    truth: list[Truth]
    rests: list[tuple[float, float]]


def _ping_pong(indices: np.ndarray, count: int) -> np.ndarray:
    if indices.size == 1:
        return np.repeat(indices, count)
    cycle = np.concatenate([indices, indices[-2:0:-1]])
    return np.resize(cycle, count)


def plan(kind: str, files: Sequence[RepFile], rng: np.random.Generator) -> list[tuple[int, str, np.ndarray]]:
    """The pieces of a session, device-independent: (file index, 'rep'|'rest'|'cut', duration or span in s).

    For 'rest' and 'hold' the array holds one duration (s); for 'rep'/'cut' nothing (the whole file or
    its second half)."""
    pieces: list[tuple[int, str, np.ndarray]] = []
    for i, _ in enumerate(files):
        if kind == "rests":
            pieces.append((i, "rest", np.array([rng.uniform(*REST_S)])))
        if kind == "mid_start" and i == 0:
            pieces.append((i, "cut", np.array([])))
        elif kind == "hold":
            pieces.append((i, "hold", np.array([rng.uniform(*HOLD_S)])))
        else:
            pieces.append((i, "rep", np.array([])))
    return pieces


def build(kind: str, files: Sequence[RepFile], pieces, device: str) -> Built:
    """Frames of the planned session from one device ('kinect' or 'vicon')."""
    chunks: list[tuple[int, np.ndarray]] = []
    truth: list[Truth] = []
    rests: list[tuple[int, int]] = []
    spans: list[tuple[int, int, int, bool]] = []
    n = 0
    rate = getattr(files[0], device).rate
    for i, what, arg in pieces:
        source: Source = getattr(files[i], device)
        if what == "rest":
            if source.still < MIN_STILL_FRAMES * source.rate / KINECT_RATE_HZ:
                continue
            idx = _ping_pong(np.arange(source.still), int(round(arg[0] * source.rate)))
            rests.append((n, n + idx.size))
        elif what == "cut":
            idx = np.arange(source.peak, source.n)
            spans.append((n, n + idx.size, i, False))
        elif what == "hold":
            span = int(round(HOLD_SPAN_S * source.rate))
            around = np.arange(max(0, source.peak - span), min(source.n, source.peak + span + 1))
            hold = _ping_pong(around, int(round(arg[0] * source.rate)))
            idx = np.concatenate([np.arange(source.peak + 1), hold, np.arange(source.peak + 1, source.n)])
            spans.append((n, n + idx.size, i, True))
        else:
            idx = np.arange(source.n)
            spans.append((n, n + idx.size, i, True))
        chunks.append((i, idx))
        n += idx.size
    times = np.arange(n) / rate
    centres = np.concatenate([getattr(files[i], device).centres[idx] for i, idx in chunks])
    states = np.concatenate([getattr(files[i], device).states[idx] for i, idx in chunks])
    geometric = np.concatenate([getattr(files[i], device).geometric[idx] for i, idx in chunks])
    for a, b, i, counts in spans:
        truth.append(Truth(times[a], times[b - 1], files[i], counts))
    return Built(kind, centres, states, geometric, times, truth, [(times[a], times[b - 1]) for a, b in rests])
