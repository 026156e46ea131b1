"""What the exercise step tells games and therapists, as pydantic models that serialise to JSON.

Every event has a `type` (the discriminator of the `Event` union) and `t`, the stream time (s) at which it
was emitted. Angles are in degrees and scores in 0–100 because people read them. Later pipeline steps
(the Session) add their own event types (filter re-initialised, tracking lost/regained) to the union.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, Field, TypeAdapter

Side = Literal["left", "right", "both"]
SidesMode = Literal["both", "alternating", "left", "right"]


class _Event(BaseModel):
    # Open to fields it does not list (as clients read it, docs/protocol.md); mypy's pydantic plugin
    # (init_forbid_extra) still refuses a misspelt keyword where the service builds one.
    t: float = Field(description="stream time the event was emitted (s)")


class CompensationPenalty(BaseModel):
    name: str
    coordinate: str
    excursion: float = Field(
        description="largest departure from the start of the repetition (deg); for a `measure: level` "
        "compensation, beyond the person's own usual level"
    )
    threshold: float = Field(description="how far it was allowed to go (deg)")
    points: float = Field(description="points taken off the score")


class Score(BaseModel):
    """A repetition's score and its parts (each 0–100; None where the part does not apply)."""

    total: float
    rom: float | None = Field(description="range of motion against the target")
    tempo: float | None = Field(default=None, description="duration against the target tempo")
    symmetry: float | None = Field(default=None, description="left against right")
    hold: float | None = Field(default=None, description="time held against the target hold time")
    penalties: list[CompensationPenalty] = []


class RepStarted(_Event):
    type: Literal["rep_started"] = "rep_started"
    index: int = Field(description="1-based number of this repetition in the session (all sides, partials too)")
    side: Side
    t_start: float = Field(description="when the movement left rest (s)")


class RepCompleted(_Event):
    type: Literal["rep_completed"] = "rep_completed"
    index: int
    side: Side
    count: int = Field(description="repetitions counted on this side so far, this one included if counted")
    t_start: float
    t_end: float
    t_peak: float
    duration: float = Field(description="s")
    rom: dict[str, float] = Field(description="max − min per joint of interest (deg)")
    amplitude: float = Field(description="peak of the repetition signal above the resting level (deg)")
    held: float = Field(default=0.0, description="longest time held at the target position (s)")
    partial: bool = Field(description="too small or interrupted: reported, not counted")
    interrupted: bool = Field(default=False, description="the recording or tracking ended before the return")
    partial_reason: Literal["too_small", "interrupted"] | None = Field(
        default=None,
        description="why a partial repetition was not counted: 'too_small' (below the profile's partial_fraction "
        "of the target) or 'interrupted' (the recording or tracking ended before the return); null when counted",
    )
    score: Score


class SetCompleted(_Event):
    type: Literal["set_completed"] = "set_completed"
    set_index: int = Field(description="1-based")
    reps: int = Field(description="repetitions counted in the set (per side when sides alternate)")


class HoldAchieved(_Event):
    type: Literal["hold_achieved"] = "hold_achieved"
    index: int = Field(description="the repetition being held")
    side: Side
    hold_time: float = Field(description="s held")


class SidesMismatch(_Event):
    """The person's limbs did not do what the profile's `sides` says: one limb moved in an exercise for both
    (the repetition is judged on that limb), or both alike in one for each side in turn."""

    type: Literal["sides_mismatch"] = "sides_mismatch"
    index: int = Field(description="the repetition concerned (its rep_completed came just before)")
    side: Side = Field(description="the side the repetition was counted on")
    expected: SidesMode = Field(description="the profile's sides")
    seen: Side = Field(description="what moved: 'left' or 'right' alone, or 'both'")


class Cue(_Event):
    """Live feedback while the person moves, for a game to show or say: debounced (a code at most once per
    repetition), with a stable `code` a game can map to its own words or animation and a human `text`."""

    type: Literal["cue"] = "cue"
    code: str = Field(description="'go_deeper', 'slow_down' or 'compensation.<name>' (a profile's compensation)")
    text: str = Field(description="what to tell the person, in English")
    side: Side
    index: int | None = Field(default=None, description="the repetition in progress, once it has been announced")


Phase = Literal["rest", "moving_out", "hold", "returning"]


class Progress(BaseModel):
    """Where the person is in the repetition, every frame: what a progress bar or an avatar cue follows."""

    side: Side = Field(description="the side whose repetition this is (the one moving, for sides in turn)")
    phase: Phase
    fraction: float = Field(description="the primary signal above rest, as a fraction of the target (0-1)")
    rep: int = Field(description="the repetition in progress, or the next one at rest (1-based)")
    signal_deg: float = Field(description="the primary signal (deg), smoothed as the detector sees it")
    target_deg: float = Field(description="the signal's target above rest (deg)")


Event = Annotated[
    RepStarted | RepCompleted | SetCompleted | HoldAchieved | SidesMismatch | Cue, Field(discriminator="type")
]
EVENT_ADAPTER: TypeAdapter[Event] = TypeAdapter(Event)
