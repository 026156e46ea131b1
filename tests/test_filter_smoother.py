"""RTS smoothing over a recording: constrained, and closer to the scripted truth than the filter."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from kinescore.filter import ConstrainedEKF
from kinescore.filter.smoother import smooth_outputs
from kinescore.model import BodyModel

from conftest import synthetic_session

WELL_OBSERVED = ("knee_angle_r", "knee_angle_l", "arm_flex_r", "elbow_flex_r", "elbow_flex_l", "pelvis_ty")


@pytest.fixture(autouse=True, scope="module")
def single_threaded_blas():
    # The filter's matrices are small: BLAS threads only fight over the CI's two cores.
    with threadpool_limits(1):
        yield


def test_smoother_reduces_error_and_keeps_constraints(model: BodyModel) -> None:
    times, truth, centres = synthetic_session(model, 240, seed=4, noise_m=0.03)
    cekf = ConstrainedEKF(model, keep_history=True)
    outputs = [cekf.step(t, z) for t, z in zip(times, centres, strict=True)]
    smoothed = smooth_outputs(outputs, cekf.history, model.n_coords, model.n_lengths)
    assert len(smoothed) == len(outputs)
    columns = [model.index(n) for n in WELL_OBSERVED]
    skip = 30  # the start-up transient

    def rms(outs) -> float:
        est = np.array([o.params for o in outs])[skip:, columns]
        return float(np.sqrt(np.mean((est - truth[skip:, columns]) ** 2)))

    assert rms(smoothed) < 0.9 * rms(outputs)
    for out, record in zip(smoothed, cekf.history, strict=True):
        state = record.x_post.copy()
        state[cekf.param_columns] = out.params
        assert record.bounds.satisfied(state, 1e-9)
        assert np.isfinite(out.params).all()
    # The last frame has nothing after it: smoothing leaves it as filtered.
    np.testing.assert_allclose(smoothed[-1].params, outputs[-1].params)


def test_smoother_handles_reinitialisations(model: BodyModel) -> None:
    times, _, centres = synthetic_session(model, 90, seed=8)
    cekf = ConstrainedEKF(model, keep_history=True)
    outputs = [cekf.step(t, z) for t, z in zip(times[:40], centres[:40], strict=True)]
    outputs += [cekf.step(t + 3.0, z) for t, z in zip(times[40:], centres[40:], strict=True)]  # a dropout
    assert outputs[40].reinitialised.startswith("dropout")
    smoothed = smooth_outputs(outputs, cekf.history, model.n_coords, model.n_lengths)
    np.testing.assert_allclose(smoothed[39].params, outputs[39].params)  # segment ends are kept
    assert all(np.isfinite(o.params).all() for o in smoothed)
