"""Progress over sessions for the therapist: scores and ranges of motion session after session, on one page.

The sessions come from the service's session log (`kinescore serve --log`, one finished session's
summary per JSONL line) or from several recordings run offline, in the order given. One section per
exercise: a figure of the mean ROM of each target joint against its target and of the mean score, and a
table with a row per session. A log line that is not a session summary is named (file and line) and
left out; every good line is kept.
"""

from __future__ import annotations

import html
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # a report is written without a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from pydantic import ValidationError  # noqa: E402

from kinescore.model.labels import human_name  # noqa: E402
from kinescore.session.report import FIGURE_WIDTH_IN, ReportHeader, _deg, _png, header_block, page  # noqa: E402
from kinescore.session.results import SessionSummary  # noqa: E402


@dataclass(frozen=True)
class SessionEntry:
    label: str  # where it came from: "sessions.jsonl:3" or a recording's name
    when: str | None  # the session's date/time if the source says it
    summary: SessionSummary
    sensor_id: str | None = None  # the service's sensor (a log line says it; a recording does not)


def read_session_log(path: str | Path) -> tuple[list[SessionEntry], list[str]]:
    """The summaries of a session log, and one message per line left out (file:line: why)."""
    path = Path(path)
    entries, skipped = [], []
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise OSError(f"{path}: cannot read the session log: {exc}") from None
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            raw = json.loads(line)
            summary = SessionSummary.model_validate(raw)
        except (json.JSONDecodeError, RecursionError) as exc:
            skipped.append(f"{path}:{number}: not JSON ({exc.__class__.__name__})")
            continue
        except ValidationError as exc:
            first = exc.errors()[0]
            where = ".".join(str(p) for p in first["loc"]) or "the line"
            skipped.append(f"{path}:{number}: not a session summary ({where}: {first['msg']})")
            continue
        when, sensor = raw.get("finished_at"), raw.get("sensor_id")
        entries.append(
            SessionEntry(
                f"{path.name}:{number}",
                when if isinstance(when, str) else None,
                summary,
                sensor if isinstance(sensor, str) else None,
            )
        )
    return entries, skipped


def by_exercise(entries: Iterable[SessionEntry]) -> dict[str, list[SessionEntry]]:
    groups: dict[str, list[SessionEntry]] = {}
    for entry in entries:
        groups.setdefault(entry.summary.exercise, []).append(entry)
    return groups


def progress_figure(entries: Sequence[SessionEntry]) -> str:
    """Mean ROM per target joint (with its target, dashed) and the mean score, session by session."""
    x = np.arange(1, len(entries) + 1)
    fig, (rom_ax, score_ax) = plt.subplots(2, 1, figsize=(FIGURE_WIDTH_IN, 4.6), sharex=True)
    targets = entries[-1].summary.target_rom
    for joint, target in targets.items():
        values = [e.summary.rom_mean.get(joint, np.nan) for e in entries]
        (line,) = rom_ax.plot(x, values, marker="o", ms=3, lw=1.2, label=human_name(joint))
        rom_ax.axhline(target, color=line.get_color(), ls="--", lw=0.8)
    rom_ax.set_ylabel("mean ROM (°)", fontsize=8)
    rom_ax.set_title("Range of motion per session (dashed: target)", fontsize=9, loc="left")
    if targets:
        rom_ax.legend(fontsize=7, ncols=min(4, len(targets)), loc="upper center", bbox_to_anchor=(0.5, -0.08), frameon=False)  # fmt: skip
    scores = [np.nan if e.summary.score_mean is None else e.summary.score_mean for e in entries]
    score_ax.plot(x, scores, marker="o", ms=3, color="#1f5fa8")
    score_ax.set_ylim(0, 100)
    score_ax.set_ylabel("mean score", fontsize=8)
    score_ax.set_xlabel("session", fontsize=8)
    score_ax.set_xticks(x)
    for ax in (rom_ax, score_ax):
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    fig.subplots_adjust(hspace=0.45)
    return _png(fig)


def progress_table(entries: Sequence[SessionEntry]) -> str:
    joints = list(entries[-1].summary.target_rom)
    header = "".join(f"<th>{html.escape(human_name(j))}</th>" for j in joints)
    rows = []
    for k, entry in enumerate(entries, start=1):
        s = entry.summary
        mean = "–" if s.score_mean is None else f"{s.score_mean:.0f}"
        cells = "".join(f"<td>{_deg(s.rom_mean.get(j))}</td>" for j in joints)
        rows.append(
            f"<tr><td>{k}</td><td class=text>{html.escape(entry.when or '–')}</td>"
            f"<td class=text>{html.escape(entry.label)}</td><td>{s.counted} / {s.reps_target}</td>"
            f"<td>{s.partial}</td>{cells}<td>{mean}</td></tr>"
        )
    targets = "".join(f"<td>{_deg(entries[-1].summary.target_rom[j])}</td>" for j in joints)
    return (
        "<table><tr><th>#</th><th class=text>When</th><th class=text>Source</th><th>Counted</th><th>Partial</th>"
        f"{header}<th>Mean score</th></tr>{''.join(rows)}"
        f"<tr><td colspan=5 class=text>target (last session)</td>{targets}<td></td></tr></table>"
    )


def write_progress(
    path: str | Path, entries: Sequence[SessionEntry], header: ReportHeader | None = None, skipped: Sequence[str] = ()
) -> Path:
    """The progress page of these sessions (in the order given), one section per exercise."""
    if not entries:
        raise ValueError("no finished session to show progress over")
    sections = []
    for exercise, group in by_exercise(entries).items():
        sections.append(
            f"<h2>{html.escape(exercise.replace('_', ' ').capitalize())}: {len(group)} sessions</h2>"
            f'<img alt="progress" src="data:image/png;base64,{progress_figure(group)}">{progress_table(group)}'
        )
    left_out = (
        "<h2>Left out</h2><ul>" + "".join(f"<li>{html.escape(s)}</li>" for s in skipped) + "</ul>" if skipped else ""
    )
    body = (
        f"<h1>Progress over sessions</h1>{header_block(header or ReportHeader())}"
        f"<p class=big>{len(entries)} sessions.</p>{''.join(sections)}{left_out}"
    )
    path = Path(path)
    path.write_text(page("kinescore progress", body), encoding="utf-8")
    return path
