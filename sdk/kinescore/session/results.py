"""What a Session returns: per-frame results, its status and its summary, as pydantic models.

These are what games consume (through the transport) and what `kinescore analyze` writes; angles are
in degrees and scores 0–100 because people read them. The exercise step's events are extended here
with the session's own: filter re-initialised, tracking lost and regained, clock reset.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter

from kinescore.exercise.events import (
    Cue,
    HoldAchieved,
    Progress,
    RepCompleted,
    RepStarted,
    Score,
    SetCompleted,
    Side,
    SidesMismatch,
)

SUMMARY_SCHEMA = 1


class _SessionEvent(BaseModel):
    # Open to fields it does not list, as the exercise step's events (kinescore.exercise.events._Event).
    t: float = Field(description="stream time the event was emitted (s)")


class FilterReinitialised(_SessionEvent):
    type: Literal["filter_reinitialised"] = "filter_reinitialised"
    reason: str


class TrackingLost(_SessionEvent):
    type: Literal["tracking_lost"] = "tracking_lost"
    since: float = Field(description="time of the last frame with usable joint centres (s)")


class TrackingRegained(_SessionEvent):
    type: Literal["tracking_regained"] = "tracking_regained"
    gap: float = Field(description="how long tracking was lost (s)")


class ClockReset(_SessionEvent):
    """The sensor's clock jumped (restarted, or a corrupt time stamp): from this frame on, the session's
    times are the sensor's plus `offset`, so that this frame follows the previous one by one frame step."""

    type: Literal["clock_reset"] = "clock_reset"
    sensor_t: float = Field(description="the frame's time on the sensor's clock (s)")
    jump: float = Field(description="how far the sensor's clock jumped from the previous frame (s; < 0 = back)")
    offset: float = Field(description="added to the sensor's times from this frame on (s)")


SessionEvent = Annotated[
    RepStarted
    | RepCompleted
    | SetCompleted
    | HoldAchieved
    | SidesMismatch
    | Cue
    | FilterReinitialised
    | TrackingLost
    | TrackingRegained
    | ClockReset,
    Field(discriminator="type"),
]
SESSION_EVENT_ADAPTER: TypeAdapter[SessionEvent] = TypeAdapter(SessionEvent)


class TrackingQuality(BaseModel):
    tracked: int = Field(description="model joint centres the sensor tracked")
    inferred: int = Field(description="model joint centres the sensor inferred (used with a larger R)")
    missing: int = Field(description="model joint centres missing or not tracked")
    nis: float | None = Field(default=None, description="normalised innovation squared of the update")
    predicted_only: bool = Field(default=False, description="no usable joint centre: the angles are a prediction")
    pose_held: bool = Field(
        default=False,
        description="no usable joint centre for longer than the prediction window (0.2 s): the angles, pelvis "
        "position and lengths are the last measured frame's, held, not extrapolated",
    )


class FrameResult(BaseModel):
    session_id: str
    t: float
    angles_deg: dict[str, float] = Field(
        default_factory=dict, description="joint angles (degrees) by coordinate name, derived angles included"
    )
    pelvis_position_m: dict[str, float] = Field(
        default_factory=dict,
        description="the pelvis position (m, model axes: x forward, y up, z right) by coordinate: pelvis_tx/ty/tz",
    )
    lengths_m: dict[str, float] = Field(default_factory=dict, description="segment lengths")
    active_constraints: list[str] = Field(default_factory=list, description="limits the estimate is held at")
    quality: TrackingQuality | None = None
    progress: Progress | None = Field(
        default=None,
        description="the primary signal's phase and fraction of the target (null for the first ~0.1 s: the detector "
        "smooths over 0.2 s, centred)",
    )
    events: list[SessionEvent] = Field(default_factory=list)
    skipped: bool = Field(default=False, description="the frame could not be used; see error")
    error: str | None = None


class SessionStatus(BaseModel):
    session_id: str
    exercise: str
    state: Literal["waiting", "running", "finished"]
    reps_done: int
    reps_target: int
    score: float | None = Field(default=None, description="mean score of the counted repetitions so far")
    t: float | None = None


class RepSummary(BaseModel):
    index: int
    side: Side
    t_start: float
    t_end: float
    t_peak: float
    duration: float
    rom: dict[str, float] = Field(description="max − min per joint of interest (deg)")
    partial: bool
    partial_reason: Literal["too_small", "interrupted"] | None = Field(
        default=None, description="why a partial repetition was not counted (see rep_completed); null when counted"
    )
    score: float = Field(description="0–100")
    score_parts: Score

    @classmethod
    def from_event(cls, rep: RepCompleted) -> RepSummary:
        """A repetition event as the summary lists it: the score's total, with its parts alongside."""
        same = {name: getattr(rep, name) for name in cls.model_fields if name not in ("score", "score_parts")}
        return cls(**same, score=rep.score.total, score_parts=rep.score)


class SessionSummary(BaseModel):
    schema_version: int = Field(default=SUMMARY_SCHEMA, alias="schema")
    session_id: str
    exercise: str
    frames: int = Field(description="frames pushed")
    frames_used: int = Field(description="frames that gave an estimate")
    duration_s: float
    reps_target: int
    counted: int = Field(description="repetitions counted (not partial)")
    partial: int = Field(description="repetitions reported as partial")
    reps: list[RepSummary]
    rom_mean: dict[str, float] = Field(description="mean ROM of the counted repetitions per joint (deg)")
    rom_best: dict[str, float] = Field(description="largest ROM of the counted repetitions per joint (deg)")
    target_rom: dict[str, float] = Field(description="the profile's target ROM per joint (deg)")
    score_mean: float | None
    score_best: float | None
    reinitialisations: int
    errors: int = Field(description="frames skipped with an error")

    model_config = ConfigDict(populate_by_name=True)
