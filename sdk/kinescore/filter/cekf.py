"""The constrained extended Kalman filter (paper §3.2, eq. 1–5): joint centres in, joint angles out.

State X = [θ, θ̇, θ̈, L]: every model coordinate (the pelvis position pelvis_tx/ty/tz included, with its
own velocity and acceleration), then the segment lengths. Each frame is predicted with its own Δt
(eq. 2–3), updated with the joint centres it actually carries, and put back inside the joint
limits and length bounds with the restricted gain (eq. 4–5, corrected: docs/filter.md).

The implementation uses the structure rather than dense algebra: F is identity plus Δt blocks (P is
predicted block-row by block-row), H is zero in every velocity and acceleration column (P Hᵀ comes
from the θ and L columns of P only), and all solves go through a Cholesky factor of S. The inner
loops are compiled (kinescore.filter.kernels); the dense F, Q, H and filterpy are the tests' reference.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from math import isfinite

import numpy as np
from scipy.linalg import LinAlgError, eigh
from scipy.linalg.lapack import dpotrf
from scipy.stats import chi2

from kinescore.filter import kernels
from kinescore.filter.constraints import Bounds
from kinescore.filter.noise import (
    measurement_bias,
    measurement_variances,
    process_noise,
    sigma2_per_coordinate,
    transition,
)
from kinescore.filter.tuning import FilterTuning
from kinescore.model import BodyModel
from kinescore.model.coordinates import DEFAULT_HEIGHT_M
from kinescore.model.ik import FitResult, fit_frame
from kinescore.sensors import Frame, TrackingState, model_measurement
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES, N_JOINT_CENTRES

_NOT_TRACKED, _INFERRED = int(TrackingState.NOT_TRACKED), int(TrackingState.INFERRED)
# Ball joints as intrinsic Z-X-Y Euler triples (model.coordinates): (a, b, c) and its twin
# (a + π, π − b, c + π) put every joint centre at exactly the same place.
BALL_JOINTS: tuple[tuple[str, str, str], ...] = (
    ("pelvis_tilt", "pelvis_list", "pelvis_rotation"),
    ("hip_flexion_r", "hip_adduction_r", "hip_rotation_r"),
    ("hip_flexion_l", "hip_adduction_l", "hip_rotation_l"),
    ("arm_flex_r", "arm_add_r", "arm_rot_r"),
    ("arm_flex_l", "arm_add_l", "arm_rot_l"),
    ("lumbar_extension", "lumbar_bending", "lumbar_rotation"),
)
# The Kinect's pelvis (SpineBase and both hips) is one rigid piece of its skeleton: errors shared.
PELVIS_CENTRES = ("SpineBase", "HipRight", "HipLeft")
MIN_CENTRES_TO_INITIALISE = 5  # fewer and the one-frame fit is meaningless (model.ik.fit_frame)
# A full Cholesky of P costs as much as the update itself: P is checked every this many updates (and
# whenever a diagonal element is not positive) and repaired if round-off made it indefinite.
SPD_CHECK_EVERY = 30
# While a constraint is active, the ball joints' Euler branches are checked every this many updates
# (a third of a second at 30 Hz: a wrong branch does not last, and the check costs ~25 µs).
BRANCH_CHECK_EVERY = 10
MIN_EIGENVALUE = 1e-12
# A leg counts as standing while its raw hip-knee-ankle angle is within this of straight. The UI-PRMD
# Kinect reads standing knees at 4-44° (subject 2's sit-to-stand starts at 34-40°); chosen on subject 1
# (deep squat / sit-to-stand mean RMSD 17.5 / 20.2° at 45°, 19.1 / 21.2° at 60°). A planted foot's
# place follows its Kinect ankle over about CONTACT_FOLLOW_S while the leg stands.
CONTACT_STRAIGHT_RAD = np.radians(45.0)
# A Kinect ankle more than this above its foot's place is not believed for a planted foot (at the end of
# a UI-PRMD squat the Kinect ankles are still 10-20 cm up while the raw knees read 30-44°).
CONTACT_LIFT_M = 0.1
CONTACT_FOLLOW_S = 0.2
LEG_SIDES = ("Right", "Left")


def nearest_positive_definite(covariance: np.ndarray) -> np.ndarray:
    """`covariance` itself if its Cholesky factor exists, else its eigenvalues clipped to MIN_EIGENVALUE."""
    _, info = dpotrf(covariance, lower=1)
    if info == 0:
        return covariance
    values, vectors = eigh(covariance)
    repaired = (vectors * np.maximum(values, MIN_EIGENVALUE)) @ vectors.T
    return 0.5 * (repaired + repaired.T)


def warm_up() -> None:
    """Compile the filter's kernels (or load them from numba's cache) now: a few steps on a neutral pose.

    A live service calls this before it takes frames, so that its first sessions do not stall for the
    seconds a first compilation takes on a fresh installation.
    """
    model = BodyModel.shared()
    cekf = ConstrainedEKF(model)
    centres = model.positions(model.neutral())
    for k in range(3):
        cekf.step(k / 30.0, centres + 0.001 * k)


class FrameOrderError(ValueError):
    """A frame that is not later than the previous one: rejected, the filter state is untouched."""


@dataclass(frozen=True, eq=False)
class FilterOutput:
    """The filter's estimate after one frame; every array is finite."""

    t: float
    params: np.ndarray  # [coordinates (rad, m), lengths (m)] as BodyModel takes them
    velocities: np.ndarray  # coordinate velocities (rad/s, m/s)
    active_constraints: tuple[str, ...]  # e.g. ("knee_angle_r:upper",)
    nis: float | None  # normalised innovation squared vᵀS⁻¹v / m; None when nothing was measured
    n_used: int  # joint centres used in the update
    n_inferred: int  # of those, the ones the sensor inferred (used with R inflated)
    reinitialised: str | None  # why the filter (re)started at this frame, if it did
    predicted_only: bool  # no usable joint centre: the estimate is the prediction


@dataclass(frozen=True, eq=False)
class StepRecord:
    """What the RTS smoother needs of one frame (kept when the filter is built with keep_history)."""

    t: float
    dt: float  # the prediction step that led to this frame (0 at a (re)initialisation)
    x_prior: np.ndarray | None  # F X̂_{k-1}, before any projection; None at a (re)initialisation
    p_prior: np.ndarray | None
    x_post: np.ndarray
    p_post: np.ndarray
    bounds: Bounds  # the constraints in force at this frame


@lru_cache(maxsize=256)
def _nis_threshold(quantile: float, n_measurements: int) -> float:
    return float(chi2.ppf(quantile, n_measurements) / n_measurements)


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
        # The model the filter's state lives on: the caller's, or one with exponential-coordinate shoulders
        # (kinescore.model.shoulder); outputs are always in the caller's model's coordinates.
        # The model is shared and immutable; kinematics run in the stepping thread's workspace (model.body).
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
        self._variance = measurement_variances(self.tuning).ravel()
        self._bias = measurement_bias(self.tuning)
        self._has_bias = bool(np.any(self._bias != 0.0))
        self._rows = np.arange(3 * N_JOINT_CENTRES).reshape(N_JOINT_CENTRES, 3)
        # Row pairs (same axis, two pelvis centres) whose errors are correlated.
        pelvis = [MODEL_JOINT_CENTRES.index(n) for n in PELVIS_CENTRES]
        pairs = [(3 * a + k, 3 * b + k) for ia, a in enumerate(pelvis) for b in pelvis[ia + 1 :] for k in range(3)]
        self._pelvis_pairs = np.array(pairs if self.tuning.pelvis_error_correlation else [], dtype=np.int64).reshape(
            -1, 2
        )
        names = set(model.coordinate_names)
        euler_triples = [t for t in BALL_JOINTS if not (self.kin.shoulder == "exp" and t[0].startswith("arm_flex"))]
        self._ball_joints = np.array(
            [[model.index(n) for n in triple] for triple in euler_triples if set(triple) <= names], dtype=np.intp
        ).reshape(-1, 3)
        self.bounds = self._coordinate_bounds()
        self._euclidean = self.tuning.projection == "euclidean"
        self.x = np.zeros(self.n_state)
        self.P = np.eye(self.n_state) * self.tuning.p0_scale
        self._work = np.empty((self.n_state, self.n_state))
        # Scratch of the compiled clamp: which components moved, by how much, to which side.
        self._moved = np.empty(self.n_state, dtype=np.int64)
        self._delta = np.empty(self.n_state)
        self._below = np.empty(self.n_state, dtype=np.bool_)
        self.t: float | None = None
        self.history: list[StepRecord] = []
        self._last_measured_t: float | None = None
        self._started_t = -np.inf  # time of the last (re)initialisation
        self._diverging = 0
        self._worst_joint = 0.0
        self._worst_offset = 0.0
        self._offset_frames = 0
        self._updates = 0
        # Lengths learnt since the last full start (t of that start), then held; feet anchored then.
        self._lengths_settled = False
        # (hip, knee, ankle) rows of both legs; which of them are planted, and where those feet stand
        # (NaN until seen standing); since when both legs have been straight without a break.
        self._legs = np.array(
            [[MODEL_JOINT_CENTRES.index(f"{joint}{side}") for joint in ("Hip", "Knee", "Ankle")] for side in LEG_SIDES],
            dtype=np.intp,
        )
        self._planted = np.array([side.lower() in self.tuning.foot_contact for side in LEG_SIDES])
        self._anchors = np.full((len(LEG_SIDES), 3), np.nan)
        self._standing_since: float | None = None
        # Joint centres whose own innovation may restart the filter (kernels.update), and the ankles
        # measured at their foot's place in this frame (R = contact_sd_m² there).
        self._monitored_all = np.ones(N_JOINT_CENTRES, dtype=np.bool_)
        self._monitored = self._monitored_all
        self._contact_now = np.zeros(N_JOINT_CENTRES, dtype=np.bool_)
        # (usable, inferred) joint centres of the last frame given to `step`, also when it returned None.
        self.measured: tuple[int, int] = (0, 0)
        self._all_tracked = np.full(N_JOINT_CENTRES, int(TrackingState.TRACKED), dtype=np.int8)

    # --- set-up ------------------------------------------------------------------------------

    def _coordinate_bounds(self) -> Bounds:
        model, nc, nl = self.model, self.n_coords, self.n_lengths
        lower, upper = model.lower.copy(), model.upper.copy()
        for name, (lo, hi) in self.tuning.joint_limits.items():
            try:
                i = model.index(name)
            except KeyError as exc:
                raise ValueError(f"joint_limits[{name!r}]: {exc.args[0]}") from None
            lower[i], upper[i] = lo, hi
        # Length bounds are placeholders until the first fit sets them around the initial estimate.
        return Bounds(
            np.concatenate([np.arange(nc), 3 * nc + np.arange(nl)]),
            np.concatenate([lower, np.full(nl, 1e-3)]),
            np.concatenate([upper, np.full(nl, 10.0)]),
            tuple(model.coordinate_names) + tuple(model.length_names),
            self.n_state,
        )

    # --- the model of eq. 1-3, exposed for reference implementations (tests, benchmarks) -------
    def transition_matrix(self, dt: float) -> np.ndarray:
        return transition(self.n_coords, self.n_lengths, dt)

    def process_noise_matrix(self, dt: float) -> np.ndarray:
        return process_noise(self.sigma2, self.n_lengths, dt)

    def measurement_covariance(self, usable: np.ndarray, inferred: np.ndarray) -> np.ndarray:
        """R (3m × 3m) for the usable centres: the diagonal of `measurement_noise`, plus the correlation
        of the rigid pelvis triangle's errors (tuning.pelvis_error_correlation) between its centres."""
        variances = self.measurement_noise(usable, inferred)
        r = np.diag(variances)
        if self._pelvis_pairs.size:
            index = np.full(3 * N_JOINT_CENTRES, -1)
            index[self._rows[usable].ravel()] = np.arange(variances.size)
            i, j = index[self._pelvis_pairs[:, 0]], index[self._pelvis_pairs[:, 1]]
            keep = (i >= 0) & (j >= 0)
            i, j = i[keep], j[keep]
            r[i, j] = r[j, i] = self.tuning.pelvis_error_correlation * np.sqrt(variances[i] * variances[j])
        return r

    def measurement_noise(self, usable: np.ndarray, inferred: np.ndarray) -> np.ndarray:
        """Diagonal of R for the usable centres (rows in model order), inferred ones inflated."""
        variances = self._all_variances(inferred)
        return variances if usable.all() else variances.reshape(N_JOINT_CENTRES, 3)[usable].ravel()

    def _all_variances(self, inferred: np.ndarray) -> np.ndarray:
        """(45,) R's diagonal over every centre, inferred ones inflated, ankles measured at their foot's
        place at contact_sd_m² (the update picks the usable rows)."""
        if not inferred.any() and not self._contact_now.any():
            return self._variance
        factor = np.where(inferred, self.tuning.inferred_factor, 1.0)
        variances = self._variance.reshape(N_JOINT_CENTRES, 3) * factor[:, None]
        variances[self._contact_now] = self.tuning.contact_sd_m**2
        return variances.ravel()

    def measurement_jacobian(self, state: np.ndarray, usable: np.ndarray | None = None) -> np.ndarray:
        """H = ∂h/∂X (3m × n_state): the kinematic Jacobian in the θ and L columns, zero elsewhere."""
        kin = self.kin.kinematics(state[self.param_columns])
        jac = kin.jacobian if usable is None else kin.jacobian[self._rows[usable].ravel()]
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
        self._last_measured_t = self._started_t = float(t)
        self._diverging = self._offset_frames = 0
        self.history.clear()

    def _set_length_bounds(self, lengths: np.ndarray) -> None:
        fraction = self.tuning.length_bound_fraction
        self.bounds = self.bounds.with_bounds(
            3 * self.n_coords + np.arange(self.n_lengths), lengths * (1.0 - fraction), lengths * (1.0 + fraction)
        )

    def _initialise(self, t: float, centres: np.ndarray, keep_lengths: bool) -> None:
        """The paper's §3.4 start: one-frame kinematic fit, zero velocities and accelerations, P0."""
        nc = self.n_coords
        lengths = self.x[3 * nc :].copy() if keep_lengths else None
        fit = self._anatomical_fit(centres, lengths)
        x = np.zeros(self.n_state)
        x[:nc] = fit.params[:nc]
        x[3 * nc :] = fit.params[nc:]
        p = np.eye(self.n_state) * self.tuning.p0_scale
        if keep_lengths:
            # The same person after a dropout: what is known of the lengths (and their bounds) is kept.
            length_block = slice(3 * nc, self.n_state)
            p[length_block, length_block] = self.P[length_block, length_block]
            x[3 * nc :] = lengths
        else:
            self._set_length_bounds(x[3 * nc :])
            self._lengths_settled = False
            self._anchors[:] = np.nan
            self._standing_since = None
            self._contact_now[:] = False
            self._monitored = self._monitored_all
        if self.constrained:
            x = self.bounds.project(x).state
        self.x, self.P = x, p
        self._prefer_anatomical_branches()
        self.t = self._last_measured_t = self._started_t = t
        self._diverging = self._offset_frames = 0

    def _anatomical_fit(self, centres: np.ndarray, lengths: np.ndarray | None) -> FitResult:
        """The one-frame fit, started from the geometric solution and from the neutral pose.

        Joint centres do not pick an Euler branch (a straight arm hanging down fits as (0°, -8°, 0°)
        and as (185°, -190°, 50°)); the geometric start sometimes lands on the far one and the filter
        then stays there. The fit from the neutral pose is kept unless it fits clearly worse.
        """
        geometric = fit_frame(self.kin, centres, height_m=self.height_m, lengths=lengths)
        start = self.kin.neutral(self.height_m or DEFAULT_HEIGHT_M)
        if np.isfinite(centres[0]).all():
            start[:3] = centres[0]  # the SpineBase is the pelvis position
        neutral = fit_frame(self.kin, centres, height_m=self.height_m, start=start, lengths=lengths)
        return neutral if neutral.rms_m <= 1.1 * geometric.rms_m + 0.002 else geometric

    def _prefer_anatomical_branches(self) -> bool:
        """Move every ball joint whose Euler twin is nearer to zero (and inside the limits) onto it.

        Joint centres cannot tell the two apart; the twin nearer the neutral pose is the anatomical
        reading (an arm hanging down is (0, -8°, 0), not (185°, -190°, 50°)). The state and its
        covariance are transformed exactly: θ_a, θ_c shift by π (mod 2π), θ_b -> π − θ_b, so the
        velocity and acceleration of θ_b, and the (θ_b, θ̇_b, θ̈_b) rows and columns of P, change
        sign. Returns whether anything moved.
        """
        if not self._ball_joints.size:
            return False
        n, x = self.n_coords, self.x
        current = x[self._ball_joints]  # (joints, 3)
        # With every angle within ±π/2 the twin (each angle at least π/2 from zero) cannot be nearer.
        if np.abs(current).max() <= 0.5 * np.pi:
            return False
        twin = current + np.array([np.pi, 0.0, np.pi])
        twin[:, 1] = np.pi - current[:, 1]
        lo, hi = self.bounds.lower_full[self._ball_joints], self.bounds.upper_full[self._ball_joints]
        # For each angle, the 2π shift that lands inside its limits nearest to zero.
        shifted = twin[None] + 2.0 * np.pi * np.array([-1.0, 0.0, 1.0])[:, None, None]  # (3, joints, 3)
        inside = (shifted >= lo) & (shifted <= hi)
        best = np.where(inside, np.abs(shifted), np.inf).argmin(axis=0)[None]
        twin = np.take_along_axis(shifted, best, axis=0)[0]
        feasible = np.take_along_axis(inside, best, axis=0)[0].all(axis=1)
        better = feasible & ((twin**2).sum(axis=1) + 0.25 < (current**2).sum(axis=1))
        if not better.any():
            return False
        joints = self._ball_joints[better]
        x[joints] = twin[better]
        middle = joints[:, 1]
        x[n + middle] *= -1.0
        x[2 * n + middle] *= -1.0
        signs = np.concatenate([middle, n + middle, 2 * n + middle])
        self.P[signs, :] *= -1.0
        self.P[:, signs] *= -1.0
        return True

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
        # Fresh masks every frame (two tiny allocations): nothing downstream needs to know of reuse.
        usable, inferred = np.empty(N_JOINT_CENTRES, dtype=np.bool_), np.empty(N_JOINT_CENTRES, dtype=np.bool_)
        states = self._all_tracked if states is None else np.asarray(states, dtype=np.int8)
        if states.shape != (N_JOINT_CENTRES,):
            raise ValueError(f"expected {N_JOINT_CENTRES} tracking states, got shape {states.shape}")
        self.measured = kernels.measurement_masks(centres, states, _NOT_TRACKED, _INFERRED, usable, inferred)
        n_used = self.measured[0]
        if self._has_bias or n_used < N_JOINT_CENTRES:
            centres = np.where(usable[:, None], centres - self._bias, np.nan)
        if self.tuning.length_learning_s is not None and self.t is not None:
            centres, n_used = self._legs_on_the_floor(t, centres, usable, inferred, n_used)

        reason = None
        if self.t is None:
            if n_used < MIN_CENTRES_TO_INITIALISE:
                return None
            reason, keep_lengths = "initial one-frame fit", False
        elif n_used >= MIN_CENTRES_TO_INITIALISE and t - self._last_measured_t > self.tuning.max_dropout_s:
            reason, keep_lengths = f"dropout of {t - self._last_measured_t:.2f} s", True
        if reason is not None:
            self._initialise(t, centres, keep_lengths)
            self._record(t, 0.0, None, None)
            return self._output(t, (), None, n_used, reason, predicted_only=False)

        # A long gap is bridged by at most max_dropout_s of motion: beyond that the re-initialisation
        # (at the next frame with enough centres) takes over, and P stays bounded meanwhile.
        dt = min(t - self.t, self.tuning.max_dropout_s)
        self._predict(dt)
        active: tuple[str, ...] = ()
        if self.constrained:
            if self._euclidean:
                active = self._clamp(self.x)[1]
            else:
                prior = self.bounds.project(self.x, self.P)
                self.x, active = prior.state, prior.active
        # The smoother gets the prior the update started from (the projected one).
        x_prior, p_prior = (self.x.copy(), self.P.copy()) if self.keep_history else (None, None)
        nis = None
        if n_used > 0:
            try:
                nis, active = self._update(centres, usable, inferred, active, n_used)
            except LinAlgError:
                # S (hence P) lost positive definiteness: keep the estimate, restart its uncertainty.
                self.P = np.eye(self.n_state) * self.tuning.p0_scale
                reason = "covariance reset (not positive definite)"
            if nis is not None:
                self._last_measured_t = t
                tuning = self.tuning
                threshold = max(_nis_threshold(tuning.nis_quantile, 3 * n_used), tuning.nis_floor)
                diverging = nis > threshold or self._worst_joint > tuning.joint_outlier
                self._diverging = self._diverging + 1 if diverging else 0
                self._offset_frames = self._offset_frames + 1 if self._worst_offset > tuning.joint_offset_m else 0
                jump = nis > tuning.nis_jump
                settled = t - self._started_t >= tuning.reinit_holdoff_s
                stuck = self._offset_frames >= tuning.offset_frames
                restart = jump or stuck or self._diverging >= tuning.divergence_frames
                if restart and settled and n_used >= MIN_CENTRES_TO_INITIALISE:
                    frames = max(self._diverging, self._offset_frames)
                    # Held lengths belong to this person: only a jump (a person swap) forgets them.
                    self._initialise(t, centres, keep_lengths=self._lengths_settled and not jump)
                    self._record(t, 0.0, None, None)
                    reason = (
                        f"divergence: NIS {nis:.1f} above {tuning.nis_jump:g} (a jump: person swap or skeleton flip)"
                        if jump
                        else f"divergence for {frames} frames: NIS {nis:.1f} (threshold {threshold:.2f}), worst joint"
                        f" innovation {self._worst_joint:.1f} (threshold {tuning.joint_outlier:g}),"
                        f" {self._worst_offset:.2f} m off (threshold {tuning.joint_offset_m:g} m)"
                    )
                    return self._output(t, (), nis, n_used, reason, predicted_only=False)
        if active and self.constrained and self._updates % BRANCH_CHECK_EVERY == 0:
            # At a limit the estimate may be on the far Euler branch of a ball joint (a singular pass).
            self._prefer_anatomical_branches()
        self.t = t
        self._record(t, dt, x_prior, p_prior)
        return self._output(t, active, nis, n_used, reason, predicted_only=n_used == 0)

    def _legs_on_the_floor(
        self, t: float, centres: np.ndarray, usable: np.ndarray, inferred: np.ndarray, n_used: int
    ) -> tuple[np.ndarray, int]:
        """Held lengths and planted feet, from the legs' own Kinect centres.

        A leg is standing while its raw hip-knee-ankle angle is within CONTACT_STRAIGHT_RAD of straight
        (all three centres tracked). Once both legs have stood for length_learning_s without a break,
        the lengths are held (`_settle_lengths`): a person walking in, or starting mid-squat, does not
        fix lengths learnt from a bent leg. A planted foot's place follows its Kinect ankle while that
        leg is straight and that ankle is within CONTACT_LIFT_M of its height (an average over
        ~CONTACT_FOLLOW_S: the person may shuffle between repetitions) and stays put otherwise; once
        the lengths are held, the ankle of a planted leg that is bent, or whose Kinect ankle is raised
        or missing, is measured at that place, with contact_sd_m, instead of where the Kinect puts it
        (the Kinect ankle of a folded leg is where it is worst). A straight leg is measured as it comes:
        near full extension the knee angle that the hip, the ankle and the lengths give is
        ill-conditioned (a length 2 cm long reads a standing knee 30° bent), and there the Kinect knee
        is good.
        """
        legs = self._legs
        hip, knee, ankle = (centres[legs[:, k]] for k in range(3))
        thigh, shank = hip - knee, ankle - knee
        cosine = -np.einsum("ij,ij->i", thigh, shank) / (
            np.linalg.norm(thigh, axis=1) * np.linalg.norm(shank, axis=1) + 1e-12
        )
        tracked = usable[legs].all(axis=1) & ~inferred[legs].any(axis=1)
        straight = tracked & (cosine >= np.cos(CONTACT_STRAIGHT_RAD))  # NaN compares False
        if straight.all():
            self._standing_since = t if self._standing_since is None else self._standing_since
            if not self._lengths_settled and t - self._standing_since >= self.tuning.length_learning_s:
                self._settle_lengths()
        else:
            self._standing_since = None
        if not self._planted.any():
            return centres, n_used
        weight = min(1.0, (t - self.t) / CONTACT_FOLLOW_S)
        # Height of each Kinect ankle above its foot's place (NaN where either is unknown).
        lift = ankle[:, 1] - self._anchors[:, 1]
        with np.errstate(invalid="ignore"):
            grounded = lift <= CONTACT_LIFT_M  # not above the place (a first place taken mid-step is high)
        raised = ~grounded  # above the place, or no Kinect ankle at all
        for leg in np.flatnonzero(straight & self._planted):
            if not np.isfinite(self._anchors[leg, 0]):
                self._anchors[leg] = ankle[leg]
            elif grounded[leg]:  # the foot may land at a new place, at the same height or lower
                self._anchors[leg] += weight * (ankle[leg] - self._anchors[leg])
        known = np.isfinite(self._anchors[:, 0])
        anchored = self._planted & known & self._lengths_settled & (~straight | raised)
        self._contact_now[:] = False
        self._monitored = self._monitored_all
        if not anchored.any():
            return centres, n_used
        rows = legs[anchored, 2]
        self._contact_now[rows] = True
        # The knee of an anchored leg does not restart the filter through the one-joint rules: the hip,
        # the anchor and the held lengths fix it, and the Kinect knee of a folded leg is 20-50 cm off.
        self._monitored = self._monitored_all.copy()
        self._monitored[legs[anchored, 1]] = False
        centres = centres.copy()
        n_used += int((~usable[rows]).sum())
        centres[rows] = self._anchors[anchored]
        usable[rows] = True
        inferred[rows] = False
        return centres, n_used

    def _settle_lengths(self) -> None:
        """End of the length-learning window: the lengths are held from now on (their covariance
        collapses and decouples), and planted feet may be measured at their places."""
        block = slice(3 * self.n_coords, self.n_state)
        self.P[block, :] = 0.0
        self.P[:, block] = 0.0
        self.P[block, block] = np.eye(self.n_lengths) * self.tuning.length_settled_sd_m**2
        self._lengths_settled = True
        if self.history:
            # The smoother must start the next prediction from the covariance it really starts from.
            self.history[-1] = replace(self.history[-1], p_post=self.P.copy())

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
        return FilterOutput(
            t,
            params,
            velocities,
            active,
            nis,
            n_used,
            self.measured[1],
            reason,
            predicted_only=predicted_only,
        )

    def _report(self, params: np.ndarray, velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        params, velocities = self.report_state(params, velocities, self._reported)
        self._reported = params
        return params, velocities

    def report_state(
        self, params: np.ndarray, velocities: np.ndarray, previous: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Parameters and velocities of the filter's state in the caller's model's coordinates: the
        shoulders' Z-X-Y angles on the anatomical branch (`previous`: the last report, whose flexion is
        held at the singularity; kinescore.model.shoulder), their rates by a 1 ms step along the
        velocity. The identity when the filter's model is the caller's."""
        if self.kin is self.model:
            return params, velocities
        reported = self.kin.reported(params, previous)
        step = 1e-3
        ahead = params.copy()
        ahead[: self.n_coords] += step * velocities
        rates = (self.kin.reported(ahead, reported)[: self.n_coords] - reported[: self.n_coords]) / step
        return reported, rates

    def smoothed(self, outputs: list[FilterOutput]) -> list[FilterOutput]:
        """`outputs` (this filter's, run with keep_history) RTS-smoothed, in the caller's coordinates."""
        from kinescore.filter.smoother import smooth_outputs

        report = None if self.kin is self.model else self.report_state
        return smooth_outputs(outputs, self.history, self.n_coords, self.n_lengths, report)

    def _record(self, t: float, dt: float, x_prior: np.ndarray | None, p_prior: np.ndarray | None) -> None:
        if self.keep_history:
            self.history.append(StepRecord(t, dt, x_prior, p_prior, self.x.copy(), self.P.copy(), self.bounds))

    def _clamp(self, x: np.ndarray) -> tuple[int, tuple[str, ...]]:
        """Clamp `x` into the bounds in place, limits inelastic (kernels.clamp); (how many moved, names).

        The projection puts an angle on its bound but would leave θ̇ and θ̈ as the unconstrained update
        left them; a velocity still pointing out of the range carries every prediction back beyond the
        limit, so the estimate stayed pinned there after the real joint had come back (seen on real deep
        squats, where the Kinect knee passes its limit). Their outward parts are zeroed.
        """
        bounds = self.bounds
        k = kernels.clamp(x, bounds.lower_full, bounds.upper_full, self.n_coords, self._moved, self._delta, self._below)
        if not k:
            return 0, ()
        lower, upper = bounds.lower_names, bounds.upper_names
        below = self._below[:k].tolist()
        return k, tuple(lower[i] if b else upper[i] for i, b in zip(self._moved[:k].tolist(), below, strict=True))

    def _predict(self, dt: float) -> None:
        """X⁻ = F X, P⁻ = F P Fᵀ + Q with F = I + Δt blocks (kernels.predict, in place)."""
        kernels.predict(self.x, self.P, self.sigma2, dt)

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
        cols, p = self.param_columns, self.P
        kin = self.kin.kinematics(self.x[cols])
        status, x_new, nis_sum, self._worst_joint, self._worst_offset = kernels.update(
            self.x,
            p,
            cols,
            kin.jacobian,
            kin.positions,
            centres,
            usable,
            self._all_variances(inferred),
            self._pelvis_pairs,
            self.tuning.pelvis_error_correlation,
            self.tuning.robust_joint_threshold,
            self._monitored,
            self._work,
        )
        if status == kernels.UPDATE_NOT_POSITIVE_DEFINITE:
            raise LinAlgError("innovation covariance not positive definite")
        # A non-finite A or v shows in X̃ and in vᵀS⁻¹v; P itself is checked periodically below.
        if status == kernels.UPDATE_NOT_FINITE:
            raise LinAlgError("non-finite update")
        p_new = self._work
        active = prior_active
        if self.constrained:
            if self._euclidean:
                k, names = self._clamp(x_new)  # only the clamped components move
                if k and nis_sum > 0.0:
                    # Joseph form of the restricted gain: P = P_opt + δδᵀ / (vᵀS⁻¹v), δ = X̃ − X̂.
                    kernels.add_restricted_gain_term(p_new, self._moved, self._delta, k, nis_sum)
            else:
                projection = self.bounds.project(x_new, p_new)
                x_new, moved, names = projection.state, projection.moved, projection.active
                if names and nis_sum > 0.0:
                    delta = projection.correction[moved]
                    p_new[moved[:, None], moved] += np.outer(delta, delta / nis_sum)
            if names:
                active = names if not prior_active else tuple(dict.fromkeys(prior_active + names))
        self.x = x_new
        self.P, self._work = p_new, p  # the prior's buffer becomes the next work buffer
        self._updates += 1
        if self._updates % SPD_CHECK_EVERY == 0:
            if not np.isfinite(p_new).all():
                raise LinAlgError("non-finite covariance")
            self.P = nearest_positive_definite(p_new)
        return nis_sum / (3 * n_used), active
