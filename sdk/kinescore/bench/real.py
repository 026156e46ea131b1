"""`kinescore bench real`: repetitions, sides, ROM and event delay on real recordings (UI-PRMD, KERAAL).

UI-PRMD ships one repetition per file. Continuous sessions are built from the Kinect repetitions of one
subject and movement, played back to back at the recorded 30 Hz with the recorded frames as they are (no
smoothing of the joins). The file boundaries are the truth: how many repetitions, which side moved (the
limb whose Vicon ROM of the primary joint is larger; "both" when neither is 1.5x the other) and each
repetition's time span. Session kinds, each for every subject and movement:

- `back_to_back`: the ten correct repetitions e01..e10, nothing added (each file opens with its own
  0.1-0.5 s before the movement, as recorded);
- `rests`: before every repetition a standing rest of 1-3 s (seeded) cut from that file's own first
  frames: the leading frames where no joint centre has moved more than `STILL_M` from the first frame,
  played forwards and backwards (ping-pong) until the rest is long enough. A file with fewer than
  `MIN_STILL_FRAMES` such frames gets no rest;
- `mid_start`: the session starts at the peak of e01 (its second half only; that repetition should not
  be counted, a partial report is allowed), then e02..e10;
- `hold`: every repetition held at its peak for 1-3 s (seeded): the frames within ±`HOLD_SPAN_S` of the
  peak of the profile's signal (on the file's raw geometric angles) played ping-pong for the hold;
- `mixed`: correct and incorrect repetitions alternated (e01, e01_inc, e02, e02_inc, ...).

A session's count is exact when each truth repetition has exactly one reported repetition overlapping it
(counted or partial), every correct repetition is counted (not partial), and nothing else is counted;
incorrect repetitions may be partial (some are deliberately too small). Counted repetitions whose peak
falls inside an inserted rest are reported. The same sessions are also built from the Vicon side (the
100 Hz Vicon files, the same kinds, rests and holds cut the same way from the Vicon frames) and the
detector run on the geometric angles of the Vicon marker joint centres: when the detector fails on both,
the detector is at fault; on the CEKF only, the filter's angles are.

Per counted repetition of a correct file: its ROM of the primary joint (the profile's first target joint
of the moving side) against the Vicon ROM of the same file (UI-PRMD's Vicon/Angles where
`reference.vicon_angles` maps the joint, else the three-point angle of the Vicon marker joint centres,
`reference.three_point`), and the raw-geometric ROM (max - min of the geometric angle of the raw Kinect
joint centres over the file, `model.geometric`) against the same Vicon ROM. Event delay: the time from
the repetition's end (as the detector places it) to its rep_completed event.

Segmented files: each file alone (a fresh filter and detector), exactly one counted repetition expected
on a correct file, exactly one reported on an incorrect one. KERAAL: the three trials through the
trunk-tilt profiles, the repetitions found.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kinescore.exercise import Profile, RepCompleted, RepetitionDetector, load_profile
from kinescore.exercise.derived import all_derived_angles
from kinescore.exercise.events import Event
from kinescore.exercise.scoring import targets_for_side
from kinescore.exercise.signal import Signal
from kinescore.model import BodyModel
from kinescore.model.geometric import geometric_parameters
from kinescore.reference.three_point import angle_between, three_point_angles
from kinescore.reference.vicon_angles import VICON_ANGLE_COLUMNS, read_vicon_angles
from kinescore.sensors import read_recording, recording_measurement
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES
from kinescore.tuning.datasets import UIPRMD_MOVEMENTS

KINECT_RATE_HZ = 30.0
STILL_M = 0.03  # a joint centre within 3 cm of its first position: still (Kinect noise is 1-2 cm)
MIN_STILL_FRAMES = 3  # 0.1 s at 30 Hz
REST_S = (1.0, 3.0)
HOLD_S = (1.0, 3.0)
HOLD_SPAN_S = 0.1
SIDE_RATIO = 1.5
KINDS = ("back_to_back", "rests", "mid_start", "hold", "mixed")
FOLDERS = {False: "Segmented Movements", True: "Incorrect Segmented Movements"}
_C = {name: i for i, name in enumerate(MODEL_JOINT_CENTRES)}


# ------------------------------------------------------------------------------------------- the data


@dataclass(eq=False)
class Source:
    """One device's view of one repetition file: frames, rate, and the angles the detector is fed."""

    rate: float
    centres: np.ndarray  # (n, 15, 3) model frame
    states: np.ndarray  # (n, 15)
    geometric: np.ndarray  # (n, n_params) geometric parameters of the centres
    still: int = 0  # leading still frames
    peak: int = 0  # frame of the profile signal's peak

    @property
    def n(self) -> int:
        return len(self.centres)


@dataclass(eq=False)
class RepFile:
    """One UI-PRMD repetition: its Kinect and Vicon sources and the Vicon ROM of the primary joints."""

    name: str
    incorrect: bool
    kinect: Source
    vicon: Source
    vicon_rom: dict[str, float]  # deg, by joint: Vicon/Angles where mapped, else three-point
    kinect_geometric_rom: dict[str, float]  # deg
    side: str  # "right", "left" or "both": the limb that moved


def _paths(root: Path, movement: str, subject: int, rep: int, incorrect: bool) -> dict[str, Path]:
    folder = root / FOLDERS[incorrect]
    suffix = "_inc" if incorrect else ""
    stem = f"{movement}_s{subject:02d}_e{rep:02d}"
    out = {}
    for key, sub, kind in (
        ("kinect", "Kinect/Positions", "positions"),
        ("vicon", "Vicon/Positions", "positions"),
        ("angles", "Vicon/Angles", "angles"),
    ):
        for ext in (".txt.gz", ".txt"):
            path = folder / sub / f"{stem}_{kind}{suffix}{ext}"
            if path.is_file():
                out[key] = path
                break
    return out


def available(root: Path, movement: str, subject: int, incorrect: bool) -> list[int]:
    """Repetition numbers with Kinect and Vicon positions under root."""
    folder = root / FOLDERS[incorrect] / "Kinect" / "Positions"
    if not folder.is_dir():
        return []
    pattern = re.compile(rf"{movement}_s{subject:02d}_e(\d\d)_positions{'_inc' if incorrect else ''}\.txt(\.gz)?")
    reps = sorted({int(m.group(1)) for p in folder.iterdir() if (m := pattern.fullmatch(p.name))})
    return [r for r in reps if {"kinect", "vicon"} <= set(_paths(root, movement, subject, r, incorrect))]


def leading_still(centres: np.ndarray, threshold_m: float = STILL_M) -> int:
    """How many leading frames keep every joint centre within threshold of its first position."""
    moved = np.nanmax(np.linalg.norm(centres - centres[:1], axis=-1), axis=1)
    beyond = np.flatnonzero(~(moved <= threshold_m))
    return int(beyond[0]) if beyond.size else len(centres)


def angle_series(model: BodyModel, params: np.ndarray, names: Iterable[str]) -> dict[str, np.ndarray]:
    """(n,) radians per name, coordinates and derived angles, from (n, n_params) parameters."""
    coords = model.coordinate_names
    out = {}
    for name in names:
        if name in coords:
            out[name] = params[:, coords.index(name)]
        else:
            out[name] = np.array(
                [all_derived_angles(dict(zip(coords, row, strict=False)), (name,))[name] for row in params]
            )
    return out


def _three_point(centres: np.ndarray) -> dict[str, np.ndarray]:
    angles = three_point_angles(centres)
    down = centres[:, _C["SpineBase"]] - centres[:, _C["SpineShoulder"]]
    for side, suffix in (("Right", "r"), ("Left", "l")):
        forearm = centres[:, _C[f"Wrist{side}"]] - centres[:, _C[f"Elbow{side}"]]
        angles[f"forearm_elevation_{suffix}"] = angle_between(forearm, down)
    return angles


def _rom(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.degrees(np.ptp(finite))) if finite.size else math.nan


def primary_pair(profile: Profile) -> tuple[str, str]:
    """The primary joint of each side: the first target joint of the right side and of the left side."""
    exercise = profile.exercise
    right = next(iter(targets_for_side(exercise, "right")))
    left = next(iter(targets_for_side(exercise, "left")))
    return right, left


def _source(model: BodyModel, centres: np.ndarray, states: np.ndarray, rate: float, signal: Callable) -> Source:
    geometric = np.stack([geometric_parameters(model, frame) for frame in centres])
    source = Source(rate, centres, states, geometric, still=leading_still(centres))
    values = np.asarray(signal(geometric), dtype=float)
    width = max(1, int(round(0.2 * rate)))
    smooth = np.convolve(np.nan_to_num(values, nan=-np.inf), np.ones(width) / width, mode="same")
    source.peak = int(np.argmax(smooth))
    return source


def load_file(
    root: Path, movement: str, subject: int, rep: int, incorrect: bool, profile: Profile, model: BodyModel
) -> RepFile:
    paths = _paths(root, movement, subject, rep, incorrect)
    recording = read_recording(paths["kinect"], format="uiprmd")
    _, k_centres, k_states = recording_measurement(recording.frames)
    from kinescore.reference.angles import vicon_reference_centres

    v_centres, v_rate = vicon_reference_centres(str(paths["vicon"]))
    v_states = np.full(v_centres.shape[:2], 2, dtype=np.int8)
    right, left = primary_pair(profile)
    names = list(dict.fromkeys(profile.exercise.coordinates_used() | {right, left}))
    signal = _signal_function(profile, model, names)
    kinect = _source(model, k_centres, k_states, float(recording.rate_hz or KINECT_RATE_HZ), signal)
    vicon = _source(model, v_centres, v_states, float(v_rate), signal)
    three_point = _three_point(v_centres)
    lab = read_vicon_angles(paths["angles"]) if "angles" in paths else {}
    vicon_rom = {}
    for joint in (right, left):
        if joint in VICON_ANGLE_COLUMNS and joint in lab:
            vicon_rom[joint] = _rom(lab[joint])
        elif joint in three_point:
            vicon_rom[joint] = _rom(three_point[joint])
    geometric = angle_series(model, kinect.geometric, (right, left))
    kinect_rom = {j: _rom(v) for j, v in geometric.items()}
    r_rom, l_rom = vicon_rom.get(right, math.nan), vicon_rom.get(left, math.nan)
    if r_rom > SIDE_RATIO * l_rom:
        side = "right"
    elif l_rom > SIDE_RATIO * r_rom:
        side = "left"
    else:
        side = "both"
    name = f"{movement}_s{subject:02d}_e{rep:02d}{'_inc' if incorrect else ''}"
    return RepFile(name, incorrect, kinect, vicon, vicon_rom, kinect_rom, side)


def _signal_function(profile: Profile, model: BodyModel, names: Sequence[str]) -> Callable[[np.ndarray], np.ndarray]:
    """The profile's signal on (n, n_params) parameters: the larger of its sides' signals, frame by frame."""
    signals = [Signal(profile.exercise.signal(side)) for side in profile.exercise.repetition.signals]

    def evaluate(params: np.ndarray) -> np.ndarray:
        angles = angle_series(model, params, names)
        return np.nanmax(np.stack([np.asarray(s(angles), dtype=float) for s in signals]), axis=0)

    return evaluate


# -------------------------------------------------------------------------------------- the sessions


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


# ---------------------------------------------------------------------------------------- running


def run_detector(profile: Profile, model: BodyModel, times: np.ndarray, params: np.ndarray) -> list[Event]:
    """Every event of the detector fed (n, n_params) parameters (NaN rows: no estimate) at `times`."""
    detector = RepetitionDetector(profile)
    names = model.coordinate_names
    events: list[Event] = []
    for t, row in zip(times, params, strict=True):
        valid = bool(np.isfinite(row[: model.n_coords]).all())
        angles = dict(zip(names, row.tolist(), strict=False)) if valid else {}
        events.extend(detector.update(float(t), angles, valid=valid))
    events.extend(detector.finish(float(times[-1]) if len(times) else None))
    return events


def cekf_params(profile: Profile, model: BodyModel, times, centres, states) -> np.ndarray:
    from kinescore.filter.run import filter_measurements
    from kinescore.session import filter_tuning

    return filter_measurements(model, filter_tuning(profile.tuning), times, centres, states)


def _overlap(rep: RepCompleted, truth: Truth) -> float:
    return max(0.0, min(rep.t_end, truth.t_end) - max(rep.t_start, truth.t_start))


@dataclass
class Judged:
    exact: bool
    sides_right: bool
    in_rest: int
    reported: int
    counted: int
    expected: int
    rom: list[dict[str, float]] = field(default_factory=list)
    delays: list[float] = field(default_factory=list)
    sides_seen: list[str] = field(default_factory=list)
    events: list[str] = field(default_factory=list)


def judge(profile: Profile, built: Built, events: Sequence[Event]) -> Judged:
    reps = [e for e in events if isinstance(e, RepCompleted)]
    others = sorted({e.type for e in events if e.type not in ("rep_completed", "rep_started", "set_completed")})
    matched: dict[int, list[RepCompleted]] = {i: [] for i in range(len(built.truth))}
    unmatched_counted = 0
    for rep in reps:
        overlaps = [_overlap(rep, truth) for truth in built.truth]
        best = int(np.argmax(overlaps)) if overlaps else -1
        if best < 0 or overlaps[best] <= 0:
            unmatched_counted += int(not rep.partial)
            continue
        matched[best].append(rep)
    exact = unmatched_counted == 0
    sides_right = True
    rom: list[dict[str, float]] = []
    right, left = primary_pair(profile)
    mode = profile.exercise.sides
    for i, truth in enumerate(built.truth):
        found = matched[i]
        counted = [r for r in found if not r.partial]
        if truth.counts:
            exact &= len(found) == 1 and (truth.file.incorrect or len(counted) == 1)
        else:
            exact &= len(counted) == 0 and len(found) <= 1
        for rep in counted:
            expected_side = truth.file.side if mode == "alternating" else mode
            sides_right &= rep.side == expected_side or (mode == "alternating" and truth.file.side == "both")
            if truth.file.incorrect or not truth.counts:
                continue
            joints = (right, left) if truth.file.side == "both" else (right if truth.file.side == "right" else left,)
            for joint in joints:
                if joint in rep.rom and joint in truth.file.vicon_rom:
                    rom.append(
                        {
                            "joint": joint,
                            "rom": rep.rom[joint],
                            "vicon": truth.file.vicon_rom[joint],
                            "geometric": truth.file.kinect_geometric_rom.get(joint, math.nan),
                        }
                    )
    in_rest = sum(1 for r in reps if not r.partial and any(a <= r.t_peak <= b for a, b in built.rests))
    return Judged(
        exact=bool(exact),
        sides_right=bool(sides_right),
        in_rest=in_rest,
        reported=len(reps),
        counted=sum(not r.partial for r in reps),
        expected=sum(t.counts for t in built.truth),
        rom=rom,
        delays=[r.t - r.t_end for r in reps if not r.partial],
        sides_seen=[r.side for r in reps if not r.partial],
        events=others,
    )


def _stats(values: Sequence[float]) -> dict[str, float | int | None]:
    a = np.abs(np.asarray([v for v in values if math.isfinite(v)], dtype=float))
    if a.size == 0:
        return {"n": 0, "median": None, "p90": None}
    return {"n": int(a.size), "median": round(float(np.median(a)), 2), "p90": round(float(np.percentile(a, 90)), 2)}


def bench_movement(
    root: Path,
    exercise: str,
    subjects: Sequence[int],
    kinds: Sequence[str] = KINDS,
    devices: Sequence[str] = ("kinect", "vicon"),
    seed: int = 0,
    log=None,
) -> dict:
    """The bench of one exercise (its UI-PRMD movement) over the given subjects."""
    profile = load_profile(exercise)
    movement = UIPRMD_MOVEMENTS[exercise]
    model = BodyModel(profile.tuning.model_variant)
    rng = np.random.default_rng(seed)
    result: dict = {"exercise": exercise, "movement": movement, "sessions": [], "segmented": {}}
    per_device: dict[str, dict] = {d: {"sessions": [], "rom": [], "delays": [], "segmented": []} for d in devices}
    for subject in subjects:
        correct = [
            load_file(root, movement, subject, r, False, profile, model)
            for r in available(root, movement, subject, False)
        ]
        wrong = [
            load_file(root, movement, subject, r, True, profile, model)
            for r in available(root, movement, subject, True)
        ]
        if not correct:
            continue
        for kind in kinds:
            files = correct
            if kind == "mixed":
                if not wrong:
                    continue
                files = [f for pair in zip(correct, wrong, strict=False) for f in pair]
            pieces = plan(kind, files, rng)
            for device in devices:
                built = build(kind, files, pieces, device)
                params = (
                    cekf_params(profile, model, built.times, built.centres, built.states)
                    if device == "kinect"
                    else built.geometric
                )
                judged = judge(profile, built, run_detector(profile, model, built.times, params))
                row = {
                    "device": device,
                    "subject": subject,
                    "kind": kind,
                    "exact": judged.exact,
                    "sides_right": judged.sides_right,
                    "in_rest": judged.in_rest,
                    "counted": judged.counted,
                    "reported": judged.reported,
                    "expected": judged.expected,
                    "sides_seen": "".join(s[0] for s in judged.sides_seen),
                    "truth_sides": "".join(t.file.side[0] for t in built.truth),
                    "other_events": judged.events,
                }
                per_device[device]["sessions"].append(row)
                per_device[device]["rom"].extend(judged.rom)
                per_device[device]["delays"].extend(judged.delays)
                if log is not None:
                    print(
                        f"  {exercise} s{subject:02d} {kind:12s} {device:6s} {judged.counted}/{judged.expected} "
                        f"{'exact' if judged.exact else 'WRONG'} sides {row['sides_seen']} truth {row['truth_sides']}",
                        file=log,
                        flush=True,
                    )
        for device in devices:
            for f in correct + wrong:
                source: Source = getattr(f, device)
                times = np.arange(source.n) / source.rate
                params = (
                    cekf_params(profile, model, times, source.centres, source.states)
                    if device == "kinect"
                    else source.geometric
                )
                reps = [e for e in run_detector(profile, model, times, params) if isinstance(e, RepCompleted)]
                counted = sum(not r.partial for r in reps)
                ok = (len(reps) == 1) if f.incorrect else (counted == 1 and len(reps) == 1)
                best = max(reps, key=lambda r: r.amplitude, default=None)
                per_device[device]["segmented"].append(
                    {
                        "file": f.name,
                        "subject": subject,
                        "incorrect": f.incorrect,
                        "ok": ok,
                        "counted": counted,
                        "reported": len(reps),
                        "score": _score_parts(best),
                    }
                )
    for device, data in per_device.items():
        sessions = data["sessions"]
        exact = [s for s in sessions if s["exact"]]
        seg = data["segmented"]
        seg_correct = [s for s in seg if not s["incorrect"]]
        rom = data["rom"]
        result[device] = {
            "sessions": len(sessions),
            "exact_rate": round(len(exact) / len(sessions), 3) if sessions else None,
            "sides_right_on_exact": round(sum(s["sides_right"] for s in exact) / len(exact), 3) if exact else None,
            "counted_in_rest": sum(s["in_rest"] for s in sessions),
            "segmented_one_rate": round(sum(s["ok"] for s in seg_correct) / len(seg_correct), 3)
            if seg_correct
            else None,
            "segmented_incorrect_one_rate": (
                round(sum(s["ok"] for s in seg if s["incorrect"]) / max(1, sum(s["incorrect"] for s in seg)), 3)
            ),
            "rom_error": _stats([r["rom"] - r["vicon"] for r in rom]),
            "rom_error_geometric": _stats([r["geometric"] - r["vicon"] for r in rom]),
            "event_delay_s": {
                "median": round(float(np.median(data["delays"])), 3) if data["delays"] else None,
                "max": round(float(np.max(data["delays"])), 3) if data["delays"] else None,
            },
            "scores": score_validation([s for s in seg if s["subject"] == subjects[-1]]),
            "failed_sessions": [s for s in sessions if not s["exact"]],
            "failed_segmented": [s["file"] for s in seg if not s["ok"]],
        }
    return result


# ------------------------------------------------------------------------------------------- scores

SCORE_PARTS = ("total", "rom", "tempo", "symmetry", "hold", "penalty")


def _score_parts(rep: RepCompleted | None) -> dict[str, float | None]:
    """A repetition's score and its parts (0-100), the compensation points taken off as 'penalty' (negated,
    so that higher is better for every part); all None when no repetition was found (scored as 0 total)."""
    if rep is None:
        return {name: None for name in SCORE_PARTS} | {"flags": None}
    score = rep.score
    return {
        "total": score.total,
        "rom": score.rom,
        "tempo": score.tempo,
        "symmetry": score.symmetry,
        "hold": score.hold,
        "penalty": -sum(p.points for p in score.penalties),
        "flags": [p.name for p in score.penalties],
    }


def roc_auc(positive: Sequence[float], negative: Sequence[float]) -> float | None:
    """P(a positive scores above a negative), ties counting half (Mann-Whitney U / (n_pos n_neg))."""
    if not positive or not negative:
        return None
    pos, neg = np.asarray(positive, dtype=float)[:, None], np.asarray(negative, dtype=float)[None, :]
    return float(np.mean((pos > neg) + 0.5 * (pos == neg)))


def _part(score: dict, part: str) -> float | None:
    return 0.0 if score["total"] is None else score[part]


def score_validation(segmented: Sequence[dict]) -> dict:
    """Correct against incorrect segmented repetitions: ROC AUC of the total and of each part (a file
    without a repetition scores 0 total), and how often a correct repetition is flagged with a
    compensation (false alarms, per compensation and any)."""
    correct = [s["score"] for s in segmented if not s["incorrect"]]
    wrong = [s["score"] for s in segmented if s["incorrect"]]
    out: dict = {"n_correct": len(correct), "n_incorrect": len(wrong), "auc": {}}
    for part in SCORE_PARTS:
        a = [_part(sc, part) for sc in correct]
        b = [_part(sc, part) for sc in wrong]
        a, b = [v for v in a if v is not None], [v for v in b if v is not None]
        auc = roc_auc(a, b)
        out["auc"][part] = None if auc is None else round(auc, 3)
    flagged = [sc["flags"] for sc in correct if sc["flags"] is not None]
    names = sorted({n for flags in flagged for n in flags})
    out["false_alarm_any"] = round(sum(bool(f) for f in flagged) / len(flagged), 3) if flagged else None
    out["false_alarm"] = {n: round(sum(n in f for f in flagged) / len(flagged), 3) for n in names}
    return out


# ---------------------------------------------------------------------------------------------- KERAAL

KERAAL_PROFILES = {"ELK": "trunk_tilt_frontal", "CTK": "trunk_tilt_sagittal", "RTK": "trunk_tilt_sagittal"}


def bench_keraal(root: Path) -> list[dict]:
    """The KERAAL trials through the trunk-tilt profiles: the repetitions found (truth: one trial each)."""
    out = []
    for trial, exercise in KERAAL_PROFILES.items():
        paths = sorted(root.glob(f"G3-Kinect-{trial}-*.txt"))
        if not paths:
            continue
        profile = load_profile(exercise)
        model = BodyModel(profile.tuning.model_variant)
        recording = read_recording(paths[0])
        times, centres, states = recording_measurement(recording.frames)
        params = cekf_params(profile, model, times, centres, states)
        reps = [e for e in run_detector(profile, model, times, params) if isinstance(e, RepCompleted)]
        out.append(
            {
                "trial": paths[0].name,
                "exercise": exercise,
                "frames": len(times),
                "reps": [
                    {
                        "side": r.side,
                        "t_start": round(r.t_start, 2),
                        "t_end": round(r.t_end, 2),
                        "partial": r.partial,
                        "amplitude": r.amplitude,
                    }
                    for r in reps
                ],
            }
        )
    return out


# ------------------------------------------------------------------------------------------------- CLI


def bench_real(
    data: Path,
    exercises: Sequence[str] | None = None,
    subjects: Sequence[int] = (1, 2),
    kinds: Sequence[str] = KINDS,
    devices: Sequence[str] = ("kinect", "vicon"),
    log=None,
) -> dict:
    uiprmd = data / "UI-PRMD" if (data / "UI-PRMD").is_dir() else data
    keraal = data / "KERAAL"
    started = time.perf_counter()
    movements = []
    for exercise in exercises or sorted(UIPRMD_MOVEMENTS, key=UIPRMD_MOVEMENTS.get):
        movements.append(bench_movement(uiprmd, exercise, subjects, kinds, devices, log=log))
    result = {"movements": movements}
    if keraal.is_dir() and "kinect" in devices:
        result["keraal"] = bench_keraal(keraal)
    result["seconds"] = round(time.perf_counter() - started, 1)
    return result


def table(result: dict, device: str = "kinect") -> str:
    """A markdown table, one row per movement."""
    lines = [
        "| movement | exercise | sessions | exact | sides right | in rest | one rep (segmented) | ROM |err| med / p90 ° | geometric med / p90 ° | delay med / max s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m in result["movements"]:
        d = m.get(device)
        if not d:
            continue
        re_, rg = d["rom_error"], d["rom_error_geometric"]
        lines.append(
            f"| {m['movement']} | {m['exercise']} | {d['sessions']} | {d['exact_rate']} | {d['sides_right_on_exact']} | "
            f"{d['counted_in_rest']} | {d['segmented_one_rate']} | {re_['median']} / {re_['p90']} | {rg['median']} / {rg['p90']} | "
            f"{d['event_delay_s']['median']} / {d['event_delay_s']['max']} |"
        )
    return "\n".join(lines)


def _json_takes_a_file(bench_parser: argparse.ArgumentParser) -> None:
    """`--json` alone prints JSON (as the other benches do); `--json OUT` writes it to OUT."""
    old = bench_parser._option_string_actions["--json"]  # argparse has no public API for this
    bench_parser._remove_action(old)
    for group in bench_parser._action_groups:
        if old in group._group_actions:
            group._group_actions.remove(old)
    del bench_parser._option_string_actions["--json"]
    bench_parser.add_argument(
        "--json",
        nargs="?",
        const=True,
        default=False,
        metavar="OUT",
        help="print one JSON object (real: or write it to OUT)",
    )


def _listed(option: str, text: str, known: Sequence[str]) -> tuple[str, ...]:
    """A comma-separated option's values, each one of `known` (else a ValueError naming them)."""
    values = tuple(v for v in text.split(",") if v)
    unknown = [v for v in values if v not in known]
    if unknown or not values:
        raise ValueError(f"{option}: unknown {', '.join(unknown) or 'empty list'}; known: {', '.join(known)}")
    return values


def register_real(bench_parser: argparse.ArgumentParser) -> None:
    """Add `real` to the `bench` command's choices and its options."""
    which = next(a for a in bench_parser._actions if a.dest == "which")  # argparse has no public API for this
    which.choices = [*which.choices, "real"]  # type: ignore[misc]
    _json_takes_a_file(bench_parser)
    group = bench_parser.add_argument_group("real")
    group.add_argument("--data", type=Path, default=None, help="real: the shared data sets root (UI-PRMD/, KERAAL/)")
    group.add_argument("--exercises", default=None, help="real: comma-separated exercise ids (default: all UI-PRMD)")
    group.add_argument("--subjects", default="1,2", help="real: UI-PRMD subjects (default 1,2)")
    group.add_argument("--kinds", default=",".join(KINDS), help="real: session kinds")
    group.add_argument("--devices", default="kinect,vicon", help="real: kinect (CEKF) and/or vicon (marker geometry)")
    delegate = bench_parser.get_default("func")

    def run(args: argparse.Namespace) -> int:
        if args.which != "real":
            return delegate(args)
        if args.data is None:
            raise ValueError("bench real needs --data DIR (holding UI-PRMD/ and KERAAL/)")
        devices = _listed("--devices", args.devices, ("kinect", "vicon"))
        kinds = _listed("--kinds", args.kinds, KINDS)
        try:
            subjects = tuple(int(s) for s in args.subjects.split(",") if s)
        except ValueError:
            raise ValueError(f"--subjects takes comma-separated subject numbers, got {args.subjects!r}") from None
        result = bench_real(
            args.data,
            [e for e in args.exercises.split(",") if e] if args.exercises else None,
            subjects,
            kinds,
            devices,
            log=sys.stderr,
        )
        if args.json is True:
            print(json.dumps(result))
        elif args.json:
            Path(args.json).write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
        for device in ("kinect", "vicon"):
            print(f"\n{device}:\n" + table(result, device))
        return 0

    bench_parser.set_defaults(func=run)


def register(subparsers: argparse._SubParsersAction) -> None:
    """The `bench` command of the filter and transport steps, with `real` added."""
    from kinescore.transport.bench import register as register_bench

    register_bench(subparsers)
    register_real(subparsers.choices["bench"])
