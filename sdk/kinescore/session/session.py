"""The Session: one person doing one exercise, frame by frame.

A Session bundles a profile (exercise + filter tuning), the constrained EKF on the whole-body model
and the repetition detector. `push(frame)` filters the frame, feeds the joint angles to the detector
and returns everything a game needs about that frame; `summary()` returns the whole session. A bad
frame (out of order, no usable joint, anything the filter or detector refuses) is reported in its
result and skipped: a live session never dies on a frame. A jump of the sensor's clock (a restarted
sensor, a corrupt time stamp) re-bases the session's clock instead of refusing every later frame.
"""

from __future__ import annotations

import math
import uuid
from pathlib import Path
from typing import Literal

import numpy as np

from kinescore.exercise import (
    Overrides,
    OwnHistory,
    Profile,
    RepCompleted,
    RepetitionDetector,
    SetCompleted,
    load_profile,
)
from kinescore.exercise.events import Progress
from kinescore.exercise.feedback import Feedback
from kinescore.filter import ConstrainedEKF
from kinescore.filter.sensor_noise import tuning_for_sensor
from kinescore.filter.threads import single_threaded_blas
from kinescore.model import BodyModel
from kinescore.model.derived import derived_angles_of
from kinescore.sensors import Frame
from kinescore.sensors.frame import DEFAULT_SENSOR_KIND
from kinescore.sensors.mapping import N_JOINT_CENTRES, model_measurement
from kinescore.session.results import (
    ClockReset,
    FilterReinitialised,
    FrameResult,
    RepSummary,
    SessionStatus,
    SessionSummary,
    TrackingLost,
    TrackingQuality,
    TrackingRegained,
)
from kinescore.trusted import trusted

# Without a usable joint centre for this long, tracking is reported lost (a game may pause).
TRACKING_LOST_AFTER_S = 0.5
# A frame without a usable joint centre gets the filter's prediction for this long; after that the frame
# holds the last measured pose (an avatar driven by a constant-acceleration prediction flies off: the
# pelvis 6 m down and a knee on its limit after a 2 s gap) and says so (quality.pose_held).
PREDICTION_WINDOW_S = 0.2
# A frame this far from the previous one, either way, is a jump of the sensor's clock, not time that
# passed: one frame with t = 1e15 would otherwise make every later frame "not after the previous one".
CLOCK_JUMP_S = 10.0
# After a jump the frame is placed one frame step after the previous one: the last step seen (at most
# MAX_FRAME_STEP_S), or a Kinect's 1/30 s before two frames have given one.
DEFAULT_FRAME_STEP_S = 1.0 / 30.0
MAX_FRAME_STEP_S = 1.0


class Session:
    """Runs one exercise profile on a stream of skeleton frames. Not thread-safe: one caller at a time."""

    def __init__(
        self,
        profile: str | Path | Profile,
        *,
        height_m: float | None = None,
        session_id: str | None = None,
        overrides: Overrides | None = None,
        sensor_kind: str | None = None,
        own_history: OwnHistory | None = None,
    ) -> None:
        """`overrides`: {dotted field path: value} applied to the profile id or file (kinescore.exercise.loading).
        `sensor_kind` (kinescore/sensors/kinds): whose R the filter uses; None takes it from the first frame.
        `own_history`: this person's counted repetitions before this session (an earlier session's
        `detector.history`, or the checkpoint of a session taken over): a profile that judges tempo or
        compensations against the person's own (`tempo_own_reps`, `compensation_own_reps`) starts from them."""
        if isinstance(profile, Profile):
            if overrides:
                raise ValueError("overrides apply to a profile id or file, not to a Profile object")
            self.profile = profile
        else:
            self.profile = load_profile(profile, overrides)
        single_threaded_blas()  # the filter's matrices are small: BLAS threads made a frame ~20x slower
        variant = self.profile.tuning.model_variant
        # One model per variant for every session (immutable): what a filter step writes is the stepping
        # thread's Pinocchio Data (kinescore.model.body, "Model and workspace").
        self.model = BodyModel.shared(variant)
        self.session_id = session_id or uuid.uuid4().hex
        self.height_m = height_m
        # A session reads one sensor kind: the given one, or that of its first frame (its R replaces a Kinect profile's).
        self.sensor_kind = sensor_kind or DEFAULT_SENSOR_KIND
        self._sensor_kind_fixed = sensor_kind is not None
        self.filter = ConstrainedEKF(
            self.model, tuning_for_sensor(self.profile.tuning, self.sensor_kind), height_m=height_m
        )
        self.detector = RepetitionDetector(self.profile, earlier=own_history)
        self.feedback = Feedback(self.detector)
        self._coordinates = self.model.coordinate_names
        # The angles go out in degrees, the pelvis position (the translations) in metres, each in its own field.
        self._rotations = np.flatnonzero(self.model.rotation_mask)
        self._translations = np.flatnonzero(~self.model.rotation_mask)
        self._rotation_names = [self._coordinates[i] for i in self._rotations]
        self._translation_names = [self._coordinates[i] for i in self._translations]
        # What a frame result shows, in one numpy pass over the filter's parameters: the rotations (in
        # degrees) then the translations, rounded to 4 decimals, then the lengths (m), rounded to 5.
        # (np.round(x, d) is rint(x * 10**d) / 10**d: with a factor per element, the same numbers in one pass.)
        n_lengths = len(self.model.length_names)
        self._shown = np.concatenate([self._rotations, self._translations, self.model.n_coords + np.arange(n_lengths)])
        self._shown_scale = np.concatenate(
            [
                np.where(self.model.rotation_mask[self._shown[: self.model.n_coords]], math.degrees(1.0), 1.0),
                np.ones(n_lengths),
            ]
        )
        self._shown_decimals = np.concatenate([np.full(self.model.n_coords, 1e4), np.full(n_lengths, 1e5)])
        self._n_rotations = len(self._rotations)
        self._n_shown_coords = self.model.n_coords
        self._derived = derived_angles_of(self._coordinates)
        self._frames = 0
        self._frames_used = 0
        self._errors = 0
        self._reinitialisations = 0
        self._t_first: float | None = None
        self._t_last: float | None = None
        self._clock_offset = 0.0  # session time = sensor time + offset (changed by a clock jump)
        self._frame_step = DEFAULT_FRAME_STEP_S
        self._last_measured: float | None = None
        # (t, shown values (rotations in degrees, translations, lengths; rounded), derived angles in degrees)
        # of the last frame with a measurement.
        self._last_pose: tuple[float, list[float], list[tuple[str, float]]] | None = None
        self._tracking_lost = False
        self._reps: list[RepCompleted] = []
        self._reps_target = self.profile.exercise.reps
        self._counted = 0  # counted (not partial) repetitions and the sum of their scores, for status()
        self._score_sum = 0.0
        self._set_done = False
        self._finished = False

    # --- identity ----------------------------------------------------------------------------
    @property
    def exercise(self) -> str:
        return self.profile.id

    @property
    def reps_target(self) -> int:
        return self._reps_target

    @property
    def done(self) -> bool:
        return self._finished or self._set_done

    # --- frames ------------------------------------------------------------------------------
    def push(self, frame: Frame) -> FrameResult:
        """Filter one frame and detect repetitions. Never raises on a bad frame: see `skipped`/`error`."""
        t = float(getattr(frame, "t", math.nan))
        if self._finished:
            return self._skip(t, "the session is finished; frame ignored", count_error=False)
        if not isinstance(frame, Frame):
            return self._skip(t, f"not a kinescore Frame: {type(frame).__name__}")
        if frame.sensor_kind != self.sensor_kind:
            refused = self._adopt_sensor_kind(frame.sensor_kind)
            if refused:
                return self._skip(t, refused)
        reset = None
        if self._t_last is not None:
            t += self._clock_offset
            step = t - self._t_last
            if abs(step) > CLOCK_JUMP_S:
                reset = self._reset_clock(frame.t, step)
                t = self._t_last + self._frame_step
            elif step <= 0.0:
                return self._skip(t, f"frame at t={t:.4f} s is not after the previous frame (t={self._t_last:.4f} s)")
            else:
                self._frame_step = min(step, MAX_FRAME_STEP_S)
        if t != frame.t:
            frame = frame.at(t)
        try:
            result = self._push(frame)
        except Exception as exc:  # a frame must never kill a live session
            return self._skip(t, f"frame at t={t:.4f} s could not be used: {exc}")
        if reset is not None:
            result.events.insert(0, reset)
        return result

    def _adopt_sensor_kind(self, kind: str) -> str | None:
        """Take the first frame's sensor kind (and its R); None, or why a frame of that kind is refused."""
        if self._sensor_kind_fixed or self._frames:
            return f"a {kind} frame in a session of {self.sensor_kind} frames; frame ignored"
        try:
            tuning = tuning_for_sensor(self.profile.tuning, kind)
        except ValueError as exc:
            return str(exc)
        self.filter = ConstrainedEKF(self.model, tuning, height_m=self.height_m)
        self.sensor_kind, self._sensor_kind_fixed = kind, True
        return None

    def _reset_clock(self, sensor_t: float, jump: float) -> ClockReset:
        """Re-base the session's clock so that the frame at `sensor_t` follows the previous one by one step."""
        assert self._t_last is not None
        t = self._t_last + self._frame_step
        self._clock_offset = t - sensor_t
        return ClockReset(t=t, sensor_t=sensor_t, jump=jump, offset=self._clock_offset)

    def _push(self, frame: Frame) -> FrameResult:
        # Results are built without validation (kinescore.trusted): every field comes from this code, already
        # of its type, and validating ~40 floats per frame again was a fifth of a live session's cost.
        t = frame.t
        centres, states = model_measurement(frame.positions, frame.tracking)
        out = self.filter.step(t, centres, states)
        self._frames += 1
        self._t_first = t if self._t_first is None else self._t_first
        self._t_last = t
        n_usable, inferred = self.filter.measured  # counted by the filter even before it initialises
        quality = trusted(
            TrackingQuality,
            {
                "tracked": n_usable - inferred,
                "inferred": inferred,
                "missing": N_JOINT_CENTRES - n_usable,
                "nis": out.nis if out is not None and out.nis is not None and math.isfinite(out.nis) else None,
                "predicted_only": out is not None and out.predicted_only,
                "pose_held": False,
            },
        )
        events: list = self._tracking_events(t, n_usable > 0)
        if out is None:  # not initialised yet (nobody in view)
            return self._result(t, {}, {}, {}, [], quality, None, events)
        self._frames_used += 1
        if out.reinitialised and self._frames_used > 1:
            self._reinitialisations += 1
            events.append(FilterReinitialised(t=t, reason=out.reinitialised))
        coords = out.params[: self.model.n_coords].tolist()
        derived = self._derived(coords)
        angles = dict(zip(self._coordinates, coords, strict=True))
        angles.update(derived)
        events.extend(self._detect(self.detector.update(t, angles, valid=not out.predicted_only)))
        events.extend(self.feedback.cues(t))
        held = out.predicted_only and self._last_pose is not None and t - self._last_pose[0] > PREDICTION_WINDOW_S
        if held:
            assert self._last_pose is not None
            _, shown, derived_deg = self._last_pose
            quality.pose_held = True
        else:
            scaled = out.params[self._shown] * self._shown_scale
            scaled *= self._shown_decimals
            np.rint(scaled, out=scaled)
            scaled /= self._shown_decimals
            shown = scaled.tolist()
            derived_deg = [(name, round(math.degrees(v), 4)) for name, v in derived.items()]
            if not out.predicted_only:
                self._last_pose = (t, shown, derived_deg)
        # Built afresh for each result (a held pose too): a caller may keep or change a result's dicts.
        n_rotations, n_coords = self._n_rotations, self._n_shown_coords
        angles_deg = dict(zip(self._rotation_names, shown[:n_rotations], strict=True))
        angles_deg.update(derived_deg)
        return self._result(
            t,
            angles_deg,
            dict(zip(self._translation_names, shown[n_rotations:n_coords], strict=True)),
            dict(zip(self.model.length_names, shown[n_coords:], strict=True)),
            list(out.active_constraints),
            quality,
            self.feedback.progress(t),
            events,
        )

    def _result(
        self,
        t: float,
        angles_deg: dict[str, float],
        pelvis: dict[str, float],
        lengths_m: dict[str, float],
        active_constraints: list[str],
        quality: TrackingQuality,
        progress: Progress | None,
        events: list,
    ) -> FrameResult:
        """The FrameResult of a frame used (every field, in FrameResult's order: kinescore.trusted)."""
        return trusted(
            FrameResult,
            {
                "session_id": self.session_id,
                "t": t,
                "angles_deg": angles_deg,
                "pelvis_position_m": pelvis,
                "lengths_m": lengths_m,
                "active_constraints": active_constraints,
                "quality": quality,
                "progress": progress,
                "events": events,
                "skipped": False,
                "error": None,
            },
        )

    def _tracking_events(self, t: float, measured: bool) -> list:
        if measured:
            events = []
            if self._tracking_lost:
                events.append(TrackingRegained(t=t, gap=t - (self._last_measured or t)))
                self._tracking_lost = False
            self._last_measured = t
            return events
        if (
            not self._tracking_lost
            and self._last_measured is not None
            and t - self._last_measured > TRACKING_LOST_AFTER_S
        ):
            self._tracking_lost = True
            return [TrackingLost(t=t, since=self._last_measured)]
        return []

    def _detect(self, events: list) -> list:
        for event in events:
            if isinstance(event, RepCompleted):
                self._reps.append(event)
                if not event.partial:
                    self._counted += 1
                    self._score_sum += event.score.total
            elif isinstance(event, SetCompleted):
                self._set_done = True
        return events

    def _skip(self, t: float, error: str, count_error: bool = True) -> FrameResult:
        self._errors += int(count_error)
        return FrameResult(session_id=self.session_id, t=t if math.isfinite(t) else -1.0, skipped=True, error=error)

    # --- the end -----------------------------------------------------------------------------
    def finish(self) -> SessionSummary:
        """Close any repetition in progress; later frames are ignored. Returns the summary."""
        if not self._finished:
            self._detect(self.detector.finish(self._t_last))
            self._finished = True
        return self.summary()

    @property
    def progress(self) -> tuple[Literal["waiting", "running", "finished"], int, int, float | None]:
        """(state, reps done, reps target, mean score): what `status()` says but the time; a live service
        compares it after every frame and publishes a status when it changes."""
        state: Literal["waiting", "running", "finished"] = (
            "finished" if self.done else ("running" if self._frames_used else "waiting")
        )
        return state, self._counted, self._reps_target, self._score_sum / self._counted if self._counted else None

    def status(self) -> SessionStatus:
        """Where the session stands."""
        state, reps_done, reps_target, score = self.progress
        return SessionStatus.model_construct(
            session_id=self.session_id,
            exercise=self.exercise,
            state=state,
            reps_done=reps_done,
            reps_target=reps_target,
            score=score,
            t=self._t_last,
        )

    def summary(self) -> SessionSummary:
        reps = [RepSummary.from_event(r) for r in self._reps]
        counted = [r for r in reps if not r.partial]
        joints = sorted({j for r in counted for j in r.rom})
        rom_mean = {j: float(np.mean([r.rom[j] for r in counted if j in r.rom])) for j in joints}
        rom_best = {j: float(np.max([r.rom[j] for r in counted if j in r.rom])) for j in joints}
        scores = [r.score for r in counted]
        return SessionSummary(
            session_id=self.session_id,
            exercise=self.exercise,
            frames=self._frames,
            frames_used=self._frames_used,
            duration_s=self._t_last - self._t_first if self._t_first is not None and self._t_last is not None else 0.0,
            reps_target=self.reps_target,
            counted=len(counted),
            partial=len(reps) - len(counted),
            reps=reps,
            rom_mean=rom_mean,
            rom_best=rom_best,
            target_rom=dict(self.profile.exercise.target_rom),
            score_mean=float(np.mean(scores)) if scores else None,
            score_best=float(np.max(scores)) if scores else None,
            reinitialisations=self._reinitialisations,
            errors=self._errors,
        )
