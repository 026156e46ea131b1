"""The filter's restart fits: model.ik's projected Levenberg-Marquardt (solver="lm") reaches the minimum trf
reaches from the same start, inside the limits, with what no centre sees left at its start; the first start
fits by trf, a restart by lm."""

from __future__ import annotations

import numpy as np
import pytest

from kinescore.filter import ConstrainedEKF, FilterTuning, restarts
from kinescore.filter.restarts import restart_fit
from kinescore.model import BodyModel
from kinescore.model.ik import LM_MAX_ITERATIONS, fit_frame
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES

from conftest import random_feasible_pose


def test_lm_reaches_trfs_minimum_on_a_noisy_frame_from_the_same_start(model: BodyModel) -> None:
    # Kinect-like noise (2 cm per axis) and held lengths, as a restart after the lengths were learnt.
    rng = np.random.default_rng(31)
    for _ in range(6):
        truth = random_feasible_pose(model, rng)
        centres = model.positions(truth) + rng.normal(0.0, 0.02, (len(MODEL_JOINT_CENTRES), 3))
        for lengths in (None, truth[model.n_coords :]):
            trf = fit_frame(model, centres, lengths=lengths)
            lm = fit_frame(model, centres, lengths=lengths, solver="lm", tolerance=1e-12)
            assert lm.rms_m == pytest.approx(trf.rms_m, abs=1e-5), lm.message
            if lengths is not None:
                np.testing.assert_allclose(lm.params[model.n_coords :], lengths, atol=1e-9)


def test_lm_holds_a_pose_beyond_a_limit_on_the_limit(model: BodyModel) -> None:
    bent = model.neutral()
    knee = model.index("knee_angle_r")
    bent[knee] = np.deg2rad(-40)  # bent backwards, beyond the -10° limit
    fit = fit_frame(model, model.positions(bent), solver="lm")
    assert fit.params[knee] == pytest.approx(model.lower[knee], abs=1e-9)
    assert np.all(fit.params[: model.n_coords] >= model.lower)
    assert np.all(fit.params[: model.n_coords] <= model.upper)


def test_lm_without_a_limbs_end_leaves_what_it_cannot_see_at_the_start() -> None:
    model = BodyModel.shared("lumbar3", "euler")
    truth = random_feasible_pose(model, np.random.default_rng(11))
    centres = model.positions(truth)
    centres[[MODEL_JOINT_CENTRES.index(n) for n in ("ElbowLeft", "WristLeft")]] = np.nan
    start = model.neutral()
    fit = fit_frame(model, centres, start=start, solver="lm")
    assert fit.rms_m < 1e-6, fit.message
    unseen = ~model.moved_parameters(np.isfinite(centres).all(axis=1))
    assert unseen.any()
    np.testing.assert_array_equal(fit.params[unseen], np.clip(start, *_bounds(model))[unseen])


def test_lm_stops_within_its_iteration_budget_and_says_how(model: BodyModel) -> None:
    truth = random_feasible_pose(model, np.random.default_rng(3))
    centres = model.positions(truth) + np.random.default_rng(4).normal(0.0, 0.05, (len(MODEL_JOINT_CENTRES), 3))
    fit = fit_frame(model, centres, start=model.neutral(), solver="lm")
    iterations = int(fit.message.split()[-2]) if "after" in fit.message else LM_MAX_ITERATIONS
    assert fit.message.startswith("lm: ") and 1 <= iterations <= LM_MAX_ITERATIONS
    with pytest.raises(ValueError, match="unknown one-frame fit solver"):
        fit_frame(model, centres, solver="gauss")  # type: ignore[arg-type]


def test_a_restarts_one_lm_fit_is_as_good_as_the_starts_pair_by_trf(model: BodyModel) -> None:
    # The filter's restart (filter.restarts.restart_fit): one LM fit from the raw angles; on a noisy frame its
    # residual is within a millimetre of the better of trf's two fits from the geometric and the neutral start.
    rng = np.random.default_rng(8)
    for _ in range(4):
        truth = random_feasible_pose(model, rng)
        centres = model.positions(truth) + rng.normal(0.0, 0.015, (len(MODEL_JOINT_CENTRES), 3))
        restart = restart_fit(model, centres, None, None)
        start = model.neutral()
        start[:3] = centres[0]
        trf = min(fit_frame(model, centres).rms_m, fit_frame(model, centres, start=start).rms_m)
        assert restart.message.startswith("lm: ")
        assert restart.rms_m < trf + 1e-3


def test_the_first_start_fits_by_trf_and_a_restart_by_lm(model: BodyModel, monkeypatch) -> None:
    solvers: list[str] = []
    real = restarts.fit_frame

    def spy(*args, **kwargs):
        solvers.append(kwargs.get("solver", "trf"))  # fit_frame's default
        return real(*args, **kwargs)

    monkeypatch.setattr(restarts, "fit_frame", spy)
    centres = model.positions(random_feasible_pose(model, np.random.default_rng(2)))
    cekf = ConstrainedEKF(model, FilterTuning())
    cekf.step(0.0, centres)
    out = cekf.step(2.0, centres)  # 2 s without a frame: above max_dropout_s (1 s), a restart
    assert out is not None and out.reinitialised and out.reinitialised.startswith("dropout")
    assert solvers == ["trf", "trf", "lm"]  # the start's pair by trf, the restart's one fit by lm


def _bounds(model: BodyModel) -> tuple[np.ndarray, np.ndarray]:
    """The fit's bounds as its start is clipped (strictly inside them)."""
    from kinescore.model.ik import parameter_bounds

    lower, upper = parameter_bounds(model)
    margin = 1e-7 * np.maximum(upper - lower, 1e-6)
    return lower + margin, upper - margin
