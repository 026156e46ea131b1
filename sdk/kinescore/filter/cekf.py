"""The constrained extended Kalman filter (paper §3.2, eq. 1–5): joint centres in, joint angles out.

State X = [θ, θ̇, θ̈, L]: every model coordinate (the pelvis position pelvis_tx/ty/tz included, with its
own velocity and acceleration), then the segment lengths. Each frame is predicted with its own Δt
(eq. 2–3), updated with the joint centres it actually carries, and put back inside the joint
limits and length bounds with the restricted gain (eq. 4–5, corrected: docs/filter.md).

The implementation uses the structure rather than dense algebra: F is identity plus Δt blocks (P is
predicted block-row by block-row), H is zero in every velocity and acceleration column (P Hᵀ comes
from the θ and L columns of P only), and all solves go through a Cholesky factor of S. The inner
loops are compiled (kinescore.filter.kernels); the dense F, Q, H and filterpy are the tests' reference.
This module is the predict/update core; beside it: the frame's measurement and R (filter.measurement),
the starts and restarts (filter.restarts), the legs' priors (filter.legs), the outputs (filter.records).

Threads: a filter is one caller's at a time. It holds no Pinocchio Data: its model is shared and
immutable, and each step computes the kinematics in the stepping thread's workspace (model.body), so a
filter may be stepped from one thread and later from another.
"""

from __future__ import annotations

from dataclasses import replace
from math import isfinite

import numpy as np
from scipy.linalg import LinAlgError

from kinescore.filter import kernels
from kinescore.filter.constraints import coordinate_bounds
from kinescore.filter.girdle import ClavicleRhythm
from kinescore.filter.hinges import elbow_angles, knee_angles
from kinescore.filter.legs import LegPriors, LumbarPrior, shift_spine_base
from kinescore.filter.lost_legs import LostLegs
from kinescore.filter.measurement import Measurement
from kinescore.filter.noise import process_noise, sigma2_per_coordinate, transition
from kinescore.filter.occlusion import HiddenArms
from kinescore.filter.pelvis_descent import PelvisDescent
from kinescore.filter.records import FilterOutput, FrameOrderError, StepRecord
from kinescore.filter.restarts import (
    MIN_CENTRES_TO_INITIALISE,
    Divergence,
    anatomical_fit,
    ball_joint_indices,
    geometric_start,
    nearest_positive_definite,
    prefer_anatomical_branches,
    restart_fit,
)
from kinescore.filter.smoother import smooth_outputs
from kinescore.filter.tuning import FilterTuning
from kinescore.model import BodyModel
from kinescore.sensors import Frame, model_measurement
from kinescore.sensors.kinect import N_KINECT_JOINTS
from kinescore.sensors.mapping import N_JOINT_CENTRES

__all__ = ["ConstrainedEKF", "FilterOutput", "FrameOrderError", "StepRecord", "warm_up"]

# A full Cholesky of P costs as much as the update itself: P is checked every this many updates (and
# whenever a diagonal element is not positive) and repaired if round-off made it indefinite.
SPD_CHECK_EVERY = 30
# While a constraint is active, the ball joints' Euler branches are checked every this many updates
# (a third of a second at 30 Hz: a wrong branch does not last, and the check costs ~25 µs).
BRANCH_CHECK_EVERY = 10


def warm_up() -> None:
    """Compile the filter's kernels (or load them from numba's cache) now: every kernel a step may call.

    A live service calls this before it takes frames, so that its first sessions do not stall for the
    seconds a first compilation takes on a fresh installation, nor a worker's frame thread for the
    ~0.1 s of loading a shoulder profile's kernels from the cache at its first frame. A few steps on a
    neutral pose with the default tuning, and with the exponential-coordinate shoulders and the
    pseudo-measurement priors on (scalar updates, the occlusion test, the legs); the restricted-gain term, which
    only a clamp after an update calls, with the types a step gives it.
    """
    model = BodyModel.shared()
    model_measurement(np.zeros((N_KINECT_JOINTS, 3)), np.zeros(N_KINECT_JOINTS, dtype=np.int8))  # its kernel too
    priors = FilterTuning(
        shoulder="exp",
        knee_angle_sd_deg=10.0,
        clavicle_rhythm=0.25,
        hidden_arm_sd_deg=5.0,
        length_learning_s=0.3,
        foot_contact=("right", "left"),
        planted_knee_gate_m=0.05,
        lumbar_prior_sd_deg=10.0,
        spine_base_shift_m=(-0.01, 0.005),
    )
    centres = model.positions(model.neutral())
    for tuning in (FilterTuning(), priors):
        cekf = ConstrainedEKF(model, tuning)
        for k in range(3):
            frame = centres + 0.001 * k
            if k == 2:
                frame[0] = np.nan  # a missing centre: the measurement's masked copy
            cekf.step(k / 30.0, frame)
    kernels.add_restricted_gain_term(
        cekf.P.copy(), np.zeros(cekf.n_state, dtype=np.int64), np.zeros(cekf.n_state), 1, 1.0
    )


class ConstrainedEKF:
    """The CEKF on one `BodyModel`. Feed frames in time order with `step` (model-frame centres) or
    `step_frame` (a sensors.Frame); set `constrained=False` for the plain EKF baseline."""

    def __init__(
        self,
        model: BodyModel,
        tuning: FilterTuning | None = None,
        *,
        height_m: float | None = None,
        constrained: bool = True,
        keep_history: bool = False,
    ) -> None:
        self.model = model
        self.tuning = tuning or FilterTuning()
        # The model the filter's state lives on: the caller's, or the shared one with exponential-coordinate
        # shoulders (kinescore.model.shoulder); outputs are always in the caller's model's coordinates.
        self.kin = (
            model if model.shoulder == self.tuning.shoulder else BodyModel.shared(model.variant, self.tuning.shoulder)
        )
        self._reported: np.ndarray | None = None  # the last output's parameters (the singular hold)
        self.height_m = height_m
        self.constrained = constrained
        self.keep_history = keep_history
        nc, nl = model.n_coords, model.n_lengths
        self.n_coords, self.n_lengths, self.n_state = nc, nl, 3 * nc + nl
        self.param_columns = np.concatenate([np.arange(nc), 3 * nc + np.arange(nl)])  # params -> state
        self.sigma2 = sigma2_per_coordinate(model.coordinate_names, self.tuning)
        self._measurement = Measurement(self.tuning)
        self._ball_joints = ball_joint_indices(model, self.kin)
        self.bounds = coordinate_bounds(model, self.tuning.joint_limits, self.n_state)
        self._euclidean = self.tuning.projection == "euclidean"
        self.x = np.zeros(self.n_state)
        self.P = np.eye(self.n_state) * self.tuning.p0_scale
        self._variances = np.empty(3 * N_JOINT_CENTRES)  # R's diagonal of the frame being updated
        # Scratch of the compiled clamp: which components moved, by how much, to which side.
        self._moved = np.empty(self.n_state, dtype=np.int64)
        self._delta = np.empty(self.n_state)
        self._below = np.empty(self.n_state, dtype=np.bool_)
        self._clamp_scratch = (self._moved, self._delta, self._below)
        self._contact_variance = self.tuning.contact_sd_m**2
        self.t: float | None = None
        self.history: list[StepRecord] = []
        self._last_measured_t = -np.inf  # read once the filter has started (then set)
        self._divergence = Divergence(self.tuning)
        self._worst_joint = 0.0
        self._worst_offset = 0.0
        self._updates = 0
        self._legs = LegPriors(self.tuning)
        self._descent = PelvisDescent(self.tuning) if self.tuning.hip_descent_scale is not None else None
        self._knees = knee_angles(self.kin, self.tuning) if self.tuning.knee_angle_sd_deg is not None else None
        self._elbows = elbow_angles(self.kin, self.tuning) if self.tuning.elbow_angle_sd_deg is not None else None
        self._lost_legs = LostLegs(self.kin, self.tuning) if self.tuning.lost_leg_margin_deg is not None else None
        self._lumbar = LumbarPrior(self.kin, self.tuning) if self.tuning.lumbar_prior_sd_deg is not None else None
        self._girdle = ClavicleRhythm(self.kin, self.tuning) if self.tuning.clavicle_rhythm is not None else None
        self._hidden_arms = HiddenArms(self.kin, self.tuning) if self.tuning.hidden_arm_sd_deg is not None else None
        # The clamps in the prediction's and the update's calls (kernels.predict_clamped, update_clamped),
        # unless a prior runs in between: a lost leg's recovery after the prediction, the pseudo-measurements
        # after the update (then the clamps and the restricted-gain term are called one by one).
        posterior_priors = (self._knees, self._elbows, self._lost_legs, self._lumbar, self._girdle, self._hidden_arms)
        self._clamp_with_predict = self._lost_legs is None
        self._clamp_with_update = all(prior is None for prior in posterior_priors)
        # (usable, inferred) joint centres of the last frame given to `step`, also when it returned None.
        self.measured: tuple[int, int] = (0, 0)

    # --- the model of eq. 1-3, exposed for reference implementations (tests, benchmarks) -------
    def transition_matrix(self, dt: float) -> np.ndarray:
        return transition(self.n_coords, self.n_lengths, dt)

    def process_noise_matrix(self, dt: float) -> np.ndarray:
        return process_noise(self.sigma2, self.n_lengths, dt)

    def measurement_covariance(self, usable: np.ndarray, inferred: np.ndarray) -> np.ndarray:
        """R (3m × 3m) for the usable centres: the diagonal of `measurement_noise`, plus the correlation
        of the rigid pelvis triangle's errors (tuning.pelvis_error_correlation) between its centres."""
        return self._measurement.covariance(usable, inferred, self._legs.contact_now)

    def measurement_noise(self, usable: np.ndarray, inferred: np.ndarray) -> np.ndarray:
        """Diagonal of R for the usable centres (rows in model order), inferred ones inflated."""
        return self._measurement.noise(usable, inferred, self._legs.contact_now)

    def measurement_jacobian(self, state: np.ndarray, usable: np.ndarray | None = None) -> np.ndarray:
        """H = ∂h/∂X (3m × n_state): the kinematic Jacobian in the θ and L columns, zero elsewhere."""
        kin = self.kin.kinematics(state[self.param_columns])
        jac = kin.jacobian if usable is None else kin.jacobian[self._measurement.rows[usable].ravel()]
        h = np.zeros((jac.shape[0], self.n_state))
        h[:, self.param_columns] = jac
        return h

    def measurement_function(self, state: np.ndarray, usable: np.ndarray | None = None) -> np.ndarray:
        positions = self.kin.kinematics(state[self.param_columns]).positions
        return (positions if usable is None else positions[usable]).ravel()

    # --- state -------------------------------------------------------------------------------
    @property
    def initialised(self) -> bool:
        return self.t is not None

    @property
    def params(self) -> np.ndarray:
        return self.x[self.param_columns].copy()

    def set_state(self, t: float, state: np.ndarray, covariance: np.ndarray | None = None) -> None:
        """Start from a given state (e.g. a test's); length bounds are set around its lengths."""
        state = np.asarray(state, dtype=float)
        if state.shape != (self.n_state,) or not np.isfinite(state).all():
            raise ValueError(f"state must be {self.n_state} finite values, got shape {state.shape}")
        self.x = state.copy()
        self.P = np.eye(self.n_state) * self.tuning.p0_scale if covariance is None else np.array(covariance, float)
        self._set_length_bounds(state[3 * self.n_coords :])
        self.t = float(t)
        self._last_measured_t = float(t)
        self._divergence.started(float(t))
        self.history.clear()

    def _set_length_bounds(self, lengths: np.ndarray) -> None:
        fraction = self.tuning.length_bound_fraction
        self.bounds = self.bounds.with_bounds(
            3 * self.n_coords + np.arange(self.n_lengths), lengths * (1.0 - fraction), lengths * (1.0 + fraction)
        )

    def _initialise(self, t: float, centres: np.ndarray, keep_lengths: bool, refit: bool = True) -> None:
        """The paper's §3.4 start: one-frame kinematic fit (or without `refit`, the frame's geometric
        parameters: filter.restarts.geometric_start), zero velocities and accelerations, P0."""
        nc = self.n_coords
        lengths = self.x[3 * nc :].copy() if keep_lengths else None
        # The first start: the pair of trf fits (filter.restarts.anatomical_fit); a restart: one Levenberg-Marquardt
        # fit from the frame's raw angles (filter.restarts.restart_fit, ~2 ms: it runs on a worker's frame thread).
        # Inside the filter's own joint limits (a profile's joint_limits_deg), not only the model's: a start on a
        # limit the profile has widened stays there (UI-PRMD m08 s02: the clavicle held at -15°, docs/filter.md).
        limits = (self.bounds.lower_full[:nc], self.bounds.upper_full[:nc])
        start = (
            (
                anatomical_fit(self.kin, centres, self.height_m, lengths, limits)
                if self.t is None
                else restart_fit(self.kin, centres, self.height_m, lengths, limits)
            ).params
            if refit
            else geometric_start(self.kin, centres, self.height_m, lengths)
        )
        x = np.zeros(self.n_state)
        x[:nc] = start[:nc]
        x[3 * nc :] = start[nc:]
        p = np.eye(self.n_state) * self.tuning.p0_scale
        if lengths is not None:
            # The same person after a dropout: what is known of the lengths (and their bounds) is kept.
            length_block = slice(3 * nc, self.n_state)
            p[length_block, length_block] = self.P[length_block, length_block]
            x[3 * nc :] = lengths
        else:
            self._set_length_bounds(x[3 * nc :])
            self._legs.forget()
            if self._descent is not None:
                self._descent.forget()
        if self.constrained:
            x = self.bounds.project(x).state
        self.x, self.P = x, p
        self._prefer_anatomical_branches()
        if self._lost_legs is not None:
            self._lost_legs.forget()
        if self._hidden_arms is not None:
            self._hidden_arms.start(self.x)
        if self._girdle is not None:
            self._girdle.start(self.x)
        self.t = self._last_measured_t = t
        self._divergence.started(t)

    def _prefer_anatomical_branches(self) -> bool:
        """Every ball joint onto its anatomical Euler twin (filter.restarts), state and covariance exactly."""
        return prefer_anatomical_branches(self.x, self.P, self._ball_joints, self.bounds, self.n_coords)

    def _settle_lengths(self) -> None:
        """End of the length-learning window: the lengths are held from now on (their covariance
        collapses and decouples), and planted feet may be measured at their places (filter.legs)."""
        block = slice(3 * self.n_coords, self.n_state)
        self.P[block, :] = 0.0
        self.P[:, block] = 0.0
        self.P[block, block] = np.eye(self.n_lengths) * self.tuning.length_settled_sd_m**2
        if self.history:
            # The smoother must start the next prediction from the covariance it really starts from.
            self.history[-1] = replace(self.history[-1], p_post=self.P.copy())

    # --- one frame ---------------------------------------------------------------------------
    def step_frame(self, frame: Frame) -> FilterOutput | None:
        centres, states = model_measurement(frame.positions, frame.tracking)
        return self.step(frame.t, centres, states)

    def step(self, t: float, centres: np.ndarray, states: np.ndarray | None = None) -> FilterOutput | None:
        """Filter one frame: `centres` (15, 3) model frame (NaN rows = missing), `states` (15,) TrackingState.

        Returns None until a frame with enough joint centres has initialised the filter.
        Raises FrameOrderError (state untouched) if t is not after the previous frame's time.
        """
        t = float(t)
        centres = np.asarray(centres, dtype=float)
        if centres.shape != (N_JOINT_CENTRES, 3):
            raise ValueError(f"expected ({N_JOINT_CENTRES}, 3) joint centres in the model frame, got {centres.shape}")
        if not isfinite(t):
            raise ValueError(f"frame time must be finite, got {t}")
        if self.t is not None and t <= self.t:
            raise FrameOrderError(
                f"frame at t={t:.6f} s is not after the previous frame (t={self.t:.6f} s): rejected, filter state unchanged"
            )
        centres, usable, inferred, self.measured = self._measurement.frame(centres, states)
        n_used = self.measured[0]
        if self._hidden_arms is not None:
            centres, hidden = self._hidden_arms.hide(centres, usable)  # an arm behind the trunk: not measured
            n_used -= hidden
        if self.tuning.spine_base_shift_m is not None:
            centres = shift_spine_base(centres, usable, self.tuning.spine_base_shift_m)
        measured_bends = usable
        if self._lost_legs is not None:
            measured_bends = usable.copy()  # a lost leg keeps its bend (filter.lost_legs)
            n_used -= self._lost_legs.leave_out(centres, usable)  # a leg no hip can take: not measured
        raw_centres = centres
        if self.tuning.length_learning_s is not None and self.t is not None:
            centres, n_used, settle = self._legs.observe(t, self.t, centres, usable, inferred, n_used)
            if self._descent is not None:
                centres = self._descent.apply(t, self.t, centres, usable, self._legs)
            if settle:
                self._settle_lengths()
        if self._knees is not None:
            self._knees.measure(raw_centres, measured_bends, inferred, self._legs.contact_now)
        if self._elbows is not None:
            self._elbows.measure(raw_centres, usable, inferred)  # a hidden arm's elbow is unusable: none

        if self.t is None:
            if n_used < MIN_CENTRES_TO_INITIALISE:
                return None
            return self._start(t, centres, False, "initial one-frame fit", n_used)
        if n_used >= MIN_CENTRES_TO_INITIALISE and t - self._last_measured_t > self.tuning.max_dropout_s:
            return self._start(t, centres, True, f"dropout of {t - self._last_measured_t:.2f} s", n_used)

        # A long gap is bridged by at most max_dropout_s of motion: beyond that the re-initialisation
        # (at the next frame with enough centres) takes over, and P stays bounded meanwhile.
        dt = min(t - self.t, self.tuning.max_dropout_s)
        # The prior's clamp in the prediction's call, unless a lost leg's recovery comes between them.
        clamp_prior = self.constrained and self._euclidean and self._clamp_with_predict
        bounds = self.bounds
        k = kernels.predict_clamped(
            self.x, self.P, self.sigma2, dt, bounds.lower_full, bounds.upper_full, *self._clamp_scratch, clamp_prior
        )
        if self._lost_legs is not None:
            self._lost_legs.recover(self.x, self.P, centres, usable)  # a lost leg seen again: from its raw angles
        active: tuple[str, ...] = ()
        if self.constrained:
            if clamp_prior:
                active = bounds.clamped_names(k, self._moved, self._below)
            elif self._euclidean:
                active = self._clamp(self.x)[1]
            else:
                prior = self.bounds.project(self.x, self.P)
                self.x, active = prior.state, prior.active
        # The smoother gets the prior the update started from (the projected one).
        x_prior, p_prior = (self.x.copy(), self.P.copy()) if self.keep_history else (None, None)
        nis, reason = None, None
        if n_used > 0:
            try:
                nis, active = self._update(centres, usable, inferred, active, n_used)
            except LinAlgError:
                # S (hence P) lost positive definiteness: keep the estimate, restart its uncertainty.
                self.P = np.eye(self.n_state) * self.tuning.p0_scale
                reason = "covariance reset (not positive definite)"
            if nis is not None:
                self._last_measured_t = t
                restart = self._divergence.check(t, nis, n_used, self._worst_joint, self._worst_offset)
                if restart is not None:
                    # Held lengths belong to this person: only a jump (a person swap) forgets them.
                    keep_lengths = self._legs.lengths_settled and not restart[1]
                    refit = self.tuning.restart_from == "fit"
                    return self._start(t, centres, keep_lengths, restart[0], n_used, nis, refit)
        if active and self.constrained and self._updates % BRANCH_CHECK_EVERY == 0:
            # At a limit the estimate may be on the far Euler branch of a ball joint (a singular pass).
            self._prefer_anatomical_branches()
        self.t = t
        self._record(t, dt, x_prior, p_prior)
        return self._output(t, active, nis, n_used, reason, predicted_only=n_used == 0)

    def _start(
        self,
        t: float,
        centres: np.ndarray,
        keep_lengths: bool,
        reason: str,
        n_used: int,
        nis: float | None = None,
        refit: bool = True,
    ) -> FilterOutput:
        """(Re)initialise at this frame (`_initialise`) and report it."""
        self._initialise(t, centres, keep_lengths, refit)
        self._record(t, 0.0, None, None)
        return self._output(t, (), nis, n_used, reason, predicted_only=False)

    def _output(
        self,
        t: float,
        active: tuple[str, ...],
        nis: float | None,
        n_used: int,
        reason: str | None,
        predicted_only: bool,
    ) -> FilterOutput:
        nc = self.n_coords
        params, velocities = self.params, self.x[nc : 2 * nc].copy()
        if self.kin is not self.model:
            params, velocities = self._report(params, velocities)
        n_inferred = self.measured[1]
        return FilterOutput(t, params, velocities, active, nis, n_used, n_inferred, reason, predicted_only)

    def _report(self, params: np.ndarray, velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        params, velocities = self.report_state(params, velocities, self._reported)
        self._reported = params
        return params, velocities

    def report_state(
        self, params: np.ndarray, velocities: np.ndarray, previous: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Parameters and velocities of the filter's state in the caller's model's coordinates: the
        shoulders' Z-X-Y angles (BodyModel.reported_motion; `previous`: the last report). The identity
        when the filter's model is the caller's."""
        if self.kin is self.model:
            return params, velocities
        return self.kin.reported_motion(params, velocities, previous)

    def smoothed(self, outputs: list[FilterOutput]) -> list[FilterOutput]:
        """`outputs` (this filter's, run with keep_history) RTS-smoothed, in the caller's coordinates."""
        report = None if self.kin is self.model else self.report_state
        return smooth_outputs(outputs, self.history, self.n_coords, self.n_lengths, report)

    def _record(self, t: float, dt: float, x_prior: np.ndarray | None, p_prior: np.ndarray | None) -> None:
        if self.keep_history:
            self.history.append(StepRecord(t, dt, x_prior, p_prior, self.x.copy(), self.P.copy(), self.bounds))

    def _clamp(self, x: np.ndarray) -> tuple[int, tuple[str, ...]]:
        """Clamp `x` into the bounds in place, limits inelastic (Bounds.clamp, into this filter's scratch)."""
        return self.bounds.clamp(x, self.n_coords, self._moved, self._delta, self._below)

    def _update(
        self,
        centres: np.ndarray,
        usable: np.ndarray,
        inferred: np.ndarray,
        prior_active: tuple[str, ...],
        n_used: int,
    ) -> tuple[float, tuple[str, ...]]:
        """The measurement update with the usable rows; returns (NIS, active constraint names).

        With H = J Eᵀ (E selects the θ and L columns) and S = L Lᵀ (Cholesky):
        A = L⁻¹ H P⁻ = (L⁻¹ J) P⁻[:, E]ᵀ, K v = Aᵀ L⁻¹ v, P = P⁻ − AᵀA (= (I − K H) P⁻ for the optimal K,
        exactly symmetric). No inverse is formed; A costs one GEMM instead of a solve with 3n+nL columns.
        """
        cols, p, measurement, tuning, bounds = self.param_columns, self.P, self._measurement, self.tuning, self.bounds
        kin = self.kin.kinematics(self.x[cols])
        clamp_posterior = self.constrained and self._euclidean and self._clamp_with_update
        status, nis_sum, self._worst_joint, self._worst_offset, k = kernels.update_clamped(
            self.x,
            p,
            cols,
            kin.jacobian,
            kin.positions,
            centres,
            usable,
            measurement.variance,
            inferred,
            self._legs.contact_now,
            tuning.inferred_factor,
            self._contact_variance,
            self._variances,
            measurement.pelvis_pairs,
            tuning.pelvis_error_correlation,
            tuning.robust_joint_threshold,
            self._legs.monitored,
            bounds.lower_full,
            bounds.upper_full,
            self.n_coords,
            *self._clamp_scratch,
            clamp_posterior,
        )
        if status == kernels.UPDATE_NOT_POSITIVE_DEFINITE:
            raise LinAlgError("innovation covariance not positive definite")
        # A non-finite A or v shows in X̃ and in vᵀS⁻¹v; P itself is checked periodically below.
        if status == kernels.UPDATE_NOT_FINITE:
            raise LinAlgError("non-finite update")
        x_new = self.x  # X̃: the kernel wrote it over the prior (clamped already with clamp_posterior)
        if self._knees is not None:
            self._knees.update(x_new, p)  # the Kinect's knee bend, before the bounds
        if self._elbows is not None:
            self._elbows.update(x_new, p)  # the Kinect's elbow bend, before the bounds
        if self._lost_legs is not None:
            self._lost_legs.hold(x_new, p)  # a lost leg held still, before the bounds
        if self._lumbar is not None:
            self._lumbar.update(x_new, p)  # the lumbar held near neutral, before the bounds
        if self._girdle is not None:
            self._girdle.update(x_new, p)  # the clavicles' rhythm pseudo-measurement, before the bounds
        if self._hidden_arms is not None:
            self._hidden_arms.update(x_new, p)  # an arm behind the trunk relaxes to rest
        active = prior_active
        if self.constrained:
            if clamp_posterior:
                names = bounds.clamped_names(k, self._moved, self._below)
            elif self._euclidean:
                k, names = self._clamp(x_new)  # only the clamped components move
                if k and nis_sum > 0.0:
                    # Joseph form of the restricted gain: P = P_opt + δδᵀ / (vᵀS⁻¹v), δ = X̃ − X̂.
                    kernels.add_restricted_gain_term(p, self._moved, self._delta, k, nis_sum)
            else:
                projection = self.bounds.project(x_new, p)
                x_new, moved, names = projection.state, projection.moved, projection.active
                if names and nis_sum > 0.0:
                    delta = projection.correction[moved]
                    p[moved[:, None], moved] += np.outer(delta, delta / nis_sum)
            if names:
                active = names if not prior_active else tuple(dict.fromkeys(prior_active + names))
        self.x = x_new
        self._updates += 1
        if self._updates % SPD_CHECK_EVERY == 0:
            if not np.isfinite(p).all():
                raise LinAlgError("non-finite covariance")
            self.P = nearest_positive_definite(p)
        return nis_sum / (3 * n_used), active
