"""Filter a whole recording: frames in time order -> one FilterOutput per frame, optionally smoothed.

Frames that are not later than the previous one are left out (and counted), because a recording
file may repeat a timestamp; the live filter raises FrameOrderError for them instead.
`filter_measurements` does the same for measurements already stacked (sensors.recording_measurement)
and returns the parameters only: what tuning and evaluation compare with a reference.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from kinescore.filter.cekf import ConstrainedEKF, FilterOutput, FrameOrderError
from kinescore.filter.tuning import FilterTuning
from kinescore.model import BodyModel
from kinescore.sensors import Frame


@dataclass
class FilterRun:
    outputs: list[FilterOutput]
    rejected_times: list[float] = field(default_factory=list)  # frames out of order, left out
    frames_before_start: int = 0  # frames before the first one with enough joint centres


def filter_frames(
    frames: Iterable[Frame],
    model: BodyModel,
    tuning: FilterTuning | None = None,
    *,
    height_m: float | None = None,
    smooth: bool = False,
    constrained: bool = True,
) -> FilterRun:
    """Run the CEKF over frames; with `smooth` the outputs are RTS-smoothed (still constrained)."""
    cekf = ConstrainedEKF(model, tuning, height_m=height_m, constrained=constrained, keep_history=smooth)
    run = FilterRun([])
    # The matrices are small (≈ 93×93): BLAS threads cost more than they bring.
    with threadpool_limits(1):
        for frame in frames:
            try:
                out = cekf.step_frame(frame)
            except FrameOrderError:
                run.rejected_times.append(frame.t)
                continue
            if out is None:
                run.frames_before_start += 1
            else:
                run.outputs.append(out)
        if smooth:
            run.outputs = cekf.smoothed(run.outputs)
    return run


def filter_measurements(
    model: BodyModel,
    tuning: FilterTuning,
    times: np.ndarray,
    centres: np.ndarray,
    states: np.ndarray,
    *,
    height_m: float | None = None,
    constrained: bool = True,
    smooth: bool = False,
) -> np.ndarray:
    """(n, n_params) the CEKF's (with `smooth`, the RTS smoother's) parameters at each of n stacked frames
    (times (n,), centres (n, 15, 3) model frame, states (n, 15)); NaN rows before the filter initialises."""
    cekf = ConstrainedEKF(model, tuning, height_m=height_m, constrained=constrained, keep_history=smooth)
    params = np.full((len(times), model.n_params), np.nan)
    frames, outputs = [], []
    for k, (t, frame_centres, frame_states) in enumerate(zip(times, centres, states, strict=True)):
        out = cekf.step(t, frame_centres, frame_states)
        if out is not None:
            frames.append(k)
            outputs.append(out)
    if outputs:
        params[frames] = np.stack([o.params for o in (cekf.smoothed(outputs) if smooth else outputs)])
    return params
