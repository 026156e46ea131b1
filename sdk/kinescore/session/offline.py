"""Running a whole recording through a Session offline (for `kinescore analyze` and `kinescore report`)."""

from __future__ import annotations

from dataclasses import dataclass

from kinescore.exercise import Overrides
from kinescore.sensors import Recording
from kinescore.session.results import FrameResult, SessionSummary
from kinescore.session.session import Session
from kinescore.terminal import Track, no_progress


@dataclass
class OfflineRun:
    session: Session
    results: list[FrameResult]
    summary: SessionSummary


def run_recording(
    recording: Recording,
    exercise: str,
    *,
    overrides: Overrides | None = None,
    height_m: float | None = None,
    track: Track = no_progress,
) -> OfflineRun:
    """Push every frame of a recording through a new session and finish it (`track`: the frames)."""
    session = Session(exercise, overrides=overrides, height_m=height_m)
    results = [session.push(frame) for frame in track(recording.frames, "frames")]
    summary = session.finish()
    return OfflineRun(session, results, summary)


def reps_table(summary: SessionSummary) -> str:
    """A plain-text table of the repetitions, for the terminal."""
    joints = list(summary.target_rom) or sorted({j for r in summary.reps for j in r.rom})[:4]
    header = f"{'#':>3} {'side':<5} {'start s':>8} {'dur s':>6} " + " ".join(f"{j[:16]:>16}" for j in joints)
    lines = [header + f" {'score':>6}  note", "-" * (len(header) + 14)]
    for r in summary.reps:
        roms = " ".join(f"{r.rom.get(j, float('nan')):16.1f}" for j in joints)
        note = "partial" if r.partial else ""
        lines.append(f"{r.index:>3} {r.side:<5} {r.t_start:8.2f} {r.duration:6.2f} {roms} {r.score:6.1f}  {note}")
    targets = " ".join(f"{summary.target_rom.get(j, float('nan')):16.1f}" for j in joints)
    lines.append(f"{'':>3} {'target':<5} {'':>8} {'':>6} {targets}")
    mean = "—" if summary.score_mean is None else f"{summary.score_mean:.1f}"
    lines.append(
        f"{summary.exercise}: {summary.counted} counted, {summary.partial} partial, "
        f"{summary.frames} frames, mean score {mean}"
    )
    return "\n".join(lines)
