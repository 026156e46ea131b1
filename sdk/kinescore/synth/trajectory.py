"""Joint-angle trajectories of a scripted session: the repetition plan, the lead-in, sway, the walk into view.

`plan_session` turns an exercise script and a list of repetition specs into a timeline of
`PlannedRep`s (each with its own ROM scale, tempo, hold and pause); `coordinate_trajectories` samples
every model coordinate on the frame times: the rest pose, plus each repetition's smooth profile
(minimum-jerk ramps, see synth.exercises), plus slow postural sway, plus a walk into view if asked.
The pelvis translation is left at zero here: synth.render places the body so the feet stay on the floor.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import radians

import numpy as np

from kinescore.model.body import BodyModel
from kinescore.synth.exercises import SIDES, STANDING_REST_DEG, ExerciseScript, Motion, rep_sides

PARTIAL_FRACTION = 0.4  # a repetition below this fraction of the nominal ROM is partial
DEFAULT_PARTIAL_SCALE = 0.3
MAX_ROM_SCALE = 1.3
STARTS = ("rest", "mid", "walk_in")
DEFAULT_LEAD_IN_S = 1.5
DEFAULT_TAIL_S = 1.0
WALK_S = 2.6  # walking into view ...
WALK_SETTLE_S = 0.7  # ... of which the last part slows down and turns to face the camera
SIT_DOWN_S = 1.4  # after walking in, sitting down for an exercise that starts seated
WALK_SPEED_M_S = 1.0
STEP_PERIOD_S = 1.1  # one gait cycle (two steps)
# Random per-repetition variation when only a number of repetitions is asked for.
ROM_SCALE_RANGE = (0.85, 1.1)
TEMPO_RANGE = (0.85, 1.2)
PAUSE_RANGE = (0.7, 1.4)
# Postural sway: (coordinate, amplitude in degrees); each a sum of slow random sinusoids.
SWAY_DEG: tuple[tuple[str, float], ...] = (
    ("pelvis_tilt", 0.8),
    ("pelvis_list", 0.6),
    ("pelvis_rotation", 1.5),
    ("lumbar_extension", 1.0),
    ("lumbar_bending", 0.6),
    ("lumbar_rotation", 1.0),
    ("arm_flex_r", 2.0),
    ("arm_flex_l", 2.0),
    ("elbow_flex_r", 2.0),
    ("elbow_flex_l", 2.0),
)
SWAY_FREQUENCY_HZ = (0.08, 0.5)


@dataclass(frozen=True)
class RepSpec:
    """One repetition as asked for; None takes the exercise's nominal value (or a seeded variation of it)."""

    rom_scale: float | None = None  # peak as a fraction of the nominal ROM
    duration_s: float | None = None  # rest -> rest, hold included
    pause_s: float | None = None  # at rest after the repetition
    hold_s: float | None = None  # at the peak
    side: str | None = None  # "left" / "right" / "both"; None follows the exercise's side mode
    partial: bool = False  # a partial repetition (ROM scale below PARTIAL_FRACTION; 0.3 unless given)


@dataclass(frozen=True)
class PlannedRep:
    index: int  # 0-based; -1 for the half repetition a "mid" start opens with
    side: str
    rom_scale: float
    partial: bool
    t_start: float
    up_s: float
    hold_s: float
    pause_s: float
    motions: dict[str, Motion] = field(repr=False)

    @property
    def t_peak(self) -> float:
        return self.t_start + self.up_s + 0.5 * self.hold_s

    @property
    def t_end(self) -> float:
        return self.t_start + 2.0 * self.up_s + self.hold_s

    def phase(self, times: np.ndarray) -> np.ndarray:
        """0 at rest, rising linearly to 1 at the peak, 1 during the hold, back to 0."""
        rising = (times - self.t_start) / self.up_s
        falling = (self.t_end - times) / self.up_s
        return np.clip(np.minimum(rising, falling), 0.0, 1.0)


@dataclass(frozen=True)
class SessionPlan:
    script: ExerciseScript
    style: str
    start: str
    reps: list[PlannedRep]
    lead: PlannedRep | None  # the half repetition of a "mid" start
    walk_end_s: float | None  # end of the walk into view (the subject then faces the camera, standing)
    settle_end_s: float | None  # end of the move from standing to the exercise's rest pose after a walk
    walk_direction: float  # +1: walking toward the subject's right (+Z), -1: toward the left
    duration_s: float


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """The minimum-jerk profile 10s³ - 15s⁴ + 6s⁵ on [0, 1] (zero velocity and acceleration at both ends)."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 + s * (-15.0 + 6.0 * s))


def motion_profile(motion: Motion, phase: np.ndarray) -> np.ndarray:
    """A motion's course (degrees from rest, at ROM scale 1) along a repetition phase."""
    ramp = minimum_jerk((phase - motion.onset) / (motion.offset - motion.onset))
    return (motion.peak - motion.rest) * ramp + motion.bump * np.sin(np.pi * phase) ** 2


def _resolve(spec: RepSpec, script: ExerciseScript, rng: np.random.Generator, vary: bool, index: int):
    where = f"repetition {index + 1}"
    tempo = float(rng.uniform(*TEMPO_RANGE)) if vary else 1.0
    pause_factor = float(rng.uniform(*PAUSE_RANGE)) if vary else 1.0
    rom_draw = float(rng.uniform(*ROM_SCALE_RANGE)) if vary else 1.0
    rom_scale = spec.rom_scale
    if rom_scale is None:
        rom_scale = DEFAULT_PARTIAL_SCALE if spec.partial else rom_draw
    if not (0.0 < rom_scale <= MAX_ROM_SCALE):
        raise ValueError(f"{where}: rom_scale must be in (0, {MAX_ROM_SCALE}], got {rom_scale}")
    if spec.partial and rom_scale >= PARTIAL_FRACTION:
        raise ValueError(f"{where}: a partial repetition needs rom_scale < {PARTIAL_FRACTION}, got {rom_scale}")
    duration = spec.duration_s if spec.duration_s is not None else script.duration_s * tempo
    hold = spec.hold_s if spec.hold_s is not None else script.hold_s * tempo
    pause = spec.pause_s if spec.pause_s is not None else script.pause_s * pause_factor
    if hold < 0 or pause < 0:
        raise ValueError(f"{where}: hold_s and pause_s must not be negative (got {hold}, {pause})")
    if duration - hold < 0.3:
        raise ValueError(f"{where}: duration_s ({duration} s) must exceed hold_s ({hold} s) by at least 0.3 s")
    return float(rom_scale), float(duration), float(hold), float(pause)


def _check_side(side: str, script: ExerciseScript, index: int) -> str:
    allowed = {"both"} if script.allowed_sides == ("both",) else {s for s in SIDES if s in script.allowed_sides}
    if "alternating" in script.allowed_sides:
        allowed |= {"left", "right"}
    if side not in allowed:
        raise ValueError(
            f"repetition {index + 1}: side {side!r} is not possible for {script.id!r}; allowed: {', '.join(sorted(allowed))}"
        )
    return side


def plan_session(
    script: ExerciseScript,
    reps: int | list[RepSpec],
    rng: np.random.Generator,
    *,
    sides: str | None = None,
    style: str | None = None,
    start: str = "rest",
    lead_in_s: float = DEFAULT_LEAD_IN_S,
    tail_s: float = DEFAULT_TAIL_S,
) -> SessionPlan:
    """The timeline of a session: lead-in, repetitions with their tempo, ROM and pauses, tail."""
    if start not in STARTS:
        raise ValueError(f"unknown start {start!r}; known: {', '.join(STARTS)}")
    style = style or script.styles[0]
    if style not in script.styles:
        raise ValueError(f"exercise {script.id!r} has no style {style!r}; styles: {', '.join(script.styles)}")
    if lead_in_s < 0 or tail_s < 0:
        raise ValueError(f"lead_in_s and tail_s must not be negative (got {lead_in_s}, {tail_s})")
    vary = isinstance(reps, int)
    if isinstance(reps, int):
        if reps < 0:
            raise ValueError(f"the number of repetitions must not be negative, got {reps}")
        specs = [RepSpec() for _ in range(reps)]
    else:
        specs = list(reps)
    default_sides = rep_sides(script, sides, len(specs))
    t = 0.0
    lead: PlannedRep | None = None
    walk_end = settle_end = None
    direction = 1.0 if rng.uniform() < 0.5 else -1.0
    if start == "mid":
        side = (specs[0].side if specs and specs[0].side else None) or (default_sides[0] if specs else "both")
        if (sides or script.default_sides) == "alternating" and side in ("left", "right"):
            side = "left" if side == "right" else "right"  # the half repetition before the first one
        up = 0.5 * (script.duration_s - script.hold_s)
        motions = script.motions(side, style)
        lead = PlannedRep(-1, side, 1.0, False, -(up + 0.5 * script.hold_s), up, script.hold_s, 0.0, motions)
        t = lead.t_end
    elif start == "walk_in":
        walk_end = WALK_S
        sits = script.rest_pose != STANDING_REST_DEG
        settle_end = walk_end + (SIT_DOWN_S if sits else 0.0)
        t = settle_end
    t += lead_in_s

    planned: list[PlannedRep] = []
    for i, spec in enumerate(specs):
        rom_scale, duration, hold, pause = _resolve(spec, script, rng, vary, i)
        side = _check_side(spec.side, script, i) if spec.side else default_sides[i]
        rep = PlannedRep(
            i,
            side,
            rom_scale,
            rom_scale < PARTIAL_FRACTION,
            t,
            0.5 * (duration - hold),
            hold,
            pause,
            script.motions(side, style),
        )
        planned.append(rep)
        t = rep.t_end + pause
    end = planned[-1].t_end + max(planned[-1].pause_s, tail_s) if planned else t + tail_s
    return SessionPlan(script, style, start, planned, lead, walk_end, settle_end, direction, end)


def _sway(times: np.ndarray, rng: np.random.Generator, amplitude: float) -> np.ndarray:
    """A smooth random signal of RMS `amplitude`: three sinusoids of random slow frequency and phase."""
    freqs = rng.uniform(*SWAY_FREQUENCY_HZ, size=3)
    phases = rng.uniform(0.0, 2.0 * np.pi, size=3)
    weights = rng.uniform(0.5, 1.0, size=3)
    weights *= np.sqrt(2.0) / np.linalg.norm(weights)  # RMS of the sum = amplitude
    return amplitude * (weights[:, None] * np.sin(2.0 * np.pi * freqs[:, None] * times + phases[:, None])).sum(0)


def _walk_angles_deg(times: np.ndarray, envelope: np.ndarray) -> dict[str, np.ndarray]:
    """Gait in the sagittal plane while walking; `envelope` (1 walking, 0 standing) fades it out."""
    w = 2.0 * np.pi * times / STEP_PERIOD_S
    swing_r = np.maximum(0.0, np.cos(w)) ** 2  # the knee bends while the hip swings forward
    swing_l = np.maximum(0.0, -np.cos(w)) ** 2
    gait = {
        "hip_flexion_r": 5.0 + 20.0 * np.sin(w),
        "hip_flexion_l": 5.0 - 20.0 * np.sin(w),
        "knee_angle_r": 5.0 + 40.0 * swing_r,
        "knee_angle_l": 5.0 + 40.0 * swing_l,
        "arm_flex_r": -15.0 * np.sin(w),
        "arm_flex_l": 15.0 * np.sin(w),
    }
    return {name: envelope * (value - STANDING_REST_DEG.get(name, 0.0)) for name, value in gait.items()}


@dataclass(frozen=True)
class Trajectories:
    coordinates: np.ndarray  # (n, n_coords) rad (pelvis translation zero: placed by synth.render)
    stance: np.ndarray  # (n, 2) bool: right, left foot on the floor
    walk_z: np.ndarray | None  # (n,) the pelvis' lateral path while walking in (m, relative to the rest spot)
    walking: np.ndarray  # (n,) bool: frames placed by the walk path rather than by the feet
    rest: np.ndarray  # (n_coords,) rad: the exercise's rest pose, without sway


def _moving_legs(motions: dict[str, Motion]) -> set[str]:
    """Legs lifted in a one-legged repetition (hip flexion scripted on that side only)."""
    flexed = {s for s in "rl" if f"hip_flexion_{s}" in motions}
    return flexed if len(flexed) == 1 else set()


def coordinate_trajectories(
    model: BodyModel, plan: SessionPlan, times: np.ndarray, rng: np.random.Generator, sway: float = 1.0
) -> Trajectories:
    """Every coordinate on `times` (radians), with the feet that carry the body in each frame."""
    script = plan.script
    n = times.size
    degrees = np.zeros((n, model.n_coords))
    names = set(model.coordinate_names)
    for name, value in script.rest_pose.items():
        degrees[:, model.index(name)] = value
    stance = np.ones((n, 2), dtype=bool)
    for rep in ([plan.lead] if plan.lead else []) + plan.reps:
        missing = [c for c in rep.motions if c not in names]
        if missing:
            raise ValueError(
                f"exercise {script.id!r} moves {', '.join(missing)}, which model variant {model.variant!r} lacks"
            )
        phase = rep.phase(times)
        for name, motion in rep.motions.items():
            degrees[:, model.index(name)] += rep.rom_scale * motion_profile(motion, phase)
        active = (times >= rep.t_start) & (times <= rep.t_end)
        for leg in _moving_legs(rep.motions):
            stance[active, 0 if leg == "r" else 1] = False
    for name, amplitude in SWAY_DEG:
        # Drawn for every name, so that the random stream does not depend on the model variant.
        values = _sway(times, rng, amplitude * sway)
        if name in names:
            degrees[:, model.index(name)] += values
        if name == "pelvis_list":
            # The feet stay flat: the hips take up the pelvis' sway (mirrored axes on the left).
            degrees[:, model.index("hip_adduction_r")] -= values
            degrees[:, model.index("hip_adduction_l")] += values

    walk_z: np.ndarray | None = None
    walking = np.zeros(n, dtype=bool)
    if plan.walk_end_s is not None and plan.settle_end_s is not None:
        walk_start_fade = plan.walk_end_s - WALK_SETTLE_S
        envelope = 1.0 - minimum_jerk((times - walk_start_fade) / WALK_SETTLE_S)
        for name, offset in _walk_angles_deg(times, envelope).items():
            degrees[:, model.index(name)] += offset
        # Turned sideways while walking, facing the camera at the end (rotation -90°: facing +Z).
        degrees[:, model.index("pelvis_rotation")] += -90.0 * plan.walk_direction * envelope
        # Standing before sitting down for an exercise that starts seated.
        if plan.settle_end_s > plan.walk_end_s:
            to_rest = minimum_jerk((times - plan.walk_end_s) / (plan.settle_end_s - plan.walk_end_s))
        else:
            to_rest = (times >= plan.walk_end_s).astype(float)
        for name in set(script.rest_pose) | set(STANDING_REST_DEG):
            standing, rest = STANDING_REST_DEG.get(name, 0.0), script.rest_pose.get(name, 0.0)
            degrees[:, model.index(name)] += (standing - rest) * (1.0 - to_rest)
        dt = np.diff(times, prepend=times[0])
        speed = WALK_SPEED_M_S * envelope
        travelled = np.cumsum(speed * dt)
        walk_z = plan.walk_direction * (travelled - travelled[-1])
        walking = times < plan.walk_end_s
    rest_coordinates = np.zeros(model.n_coords)
    for name, value in script.rest_pose.items():
        rest_coordinates[model.index(name)] = radians(value)
    coordinates = np.radians(degrees)
    rotations = model.rotation_mask
    coordinates[:, rotations] = np.clip(coordinates[:, rotations], model.lower[rotations], model.upper[rotations])
    return Trajectories(coordinates, stance, walk_z, walking, rest_coordinates)


def rom_by_coordinate(
    model: BodyModel, coordinates: np.ndarray, times: np.ndarray, rep: PlannedRep
) -> dict[str, float]:
    """Range of motion (degrees, max - min over the repetition) of the coordinates the repetition moves."""
    inside = (times >= rep.t_start) & (times <= rep.t_end)
    result: dict[str, float] = {}
    for name in rep.motions:
        i = model.index(name)
        if not model.rotation_mask[i] or not inside.any():
            continue
        values = coordinates[inside, i]
        result[name] = float(np.degrees(values.max() - values.min()))
    return result


def nominal_rom_deg(motion: Motion, scale: float = 1.0) -> float:
    """The scripted ROM of a motion (degrees) at a ROM scale, from its profile (bumps included)."""
    phase = np.linspace(0.0, 1.0, 2001)
    values = scale * motion_profile(motion, phase)
    return float(max(values.max(), 0.0) - min(values.min(), 0.0))


__all__ = [
    "DEFAULT_LEAD_IN_S",
    "PARTIAL_FRACTION",
    "STARTS",
    "PlannedRep",
    "RepSpec",
    "SessionPlan",
    "Trajectories",
    "coordinate_trajectories",
    "minimum_jerk",
    "nominal_rom_deg",
    "plan_session",
]
