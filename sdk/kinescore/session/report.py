"""The therapist's report: one self-contained HTML file (images embedded), readable on screen and on A4 paper.

What a therapist asked of it: the patient and the date on top; what was done against what was asked
(targets per side); why each repetition scored what it did (the parts of the score and every penalty, in
words); the movement over time; human names and units, never code names. It prints on A4 without
clipping (a print stylesheet; `kinescore report ... --pdf` or a browser's print). The progress over
several sessions is kinescore.session.progress.
"""

from __future__ import annotations

import base64
import html
import io
import math
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # a report is written without a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from kinescore.exercise.events import Score  # noqa: E402
from kinescore.exercise.profile import Exercise  # noqa: E402
from kinescore.model.labels import human_name, side_of  # noqa: E402
from kinescore.session.offline import OfflineRun  # noqa: E402
from kinescore.session.results import RepSummary, SessionSummary  # noqa: E402

# A4 portrait, 12 mm margins: 186 mm of text width. The figures are drawn at that width so that
# the page shows them at their own size.
FIGURE_WIDTH_IN = 7.3
PRINT_CSS = """
@page { size: A4 portrait; margin: 12mm; }
@media print {
  body { max-width: none; margin: 0; font-size: 9pt; }
  h1 { font-size: 15pt; } h2 { font-size: 11.5pt; margin-top: 1em; }
  table { font-size: 7.5pt; } td, th { padding: 2px 4px; }
  tr, img, .keep { break-inside: avoid; }
  h2 { break-after: avoid; }
  .noprint { display: none; }
}
"""
SCREEN_CSS = """
body { font-family: "DejaVu Sans", Arial, sans-serif; max-width: 1000px; margin: 2em auto; color: #222; }
img { max-width: 100%; display: block; margin: 0.8em 0; }
table { border-collapse: collapse; width: 100%; table-layout: auto; margin: 0.5em 0; }
td, th { border: 1px solid #bbb; padding: 3px 6px; text-align: right; vertical-align: top; }
th { background: #f2f2f2; } td.text, th.text { text-align: left; }
tr.partial td { color: #777; } .big { font-size: 1.25em; }
dl.patient { display: grid; grid-template-columns: max-content auto; gap: 2px 12px; margin: 0.5em 0; }
dl.patient dt { font-weight: bold; } dl.patient dd { margin: 0; }
small { color: #555; }
"""


@dataclass(frozen=True)
class ReportHeader:
    """Who and when; every field optional (a report without them says so)."""

    patient: str | None = None
    patient_id: str | None = None
    session_date: str | None = None
    clinician: str | None = None
    notes: str | None = None


def _png(fig: Any) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def angles_figure(run: OfflineRun) -> str | None:
    """The joints of interest over time, repetitions shaded (partial ones hatched grey)."""
    joints = run.session.profile.exercise.joints_of_interest
    used = [r for r in run.results if r.angles_deg]
    if not used:
        return None
    t = np.array([r.t for r in used])
    fig, axes = plt.subplots(
        len(joints), 1, figsize=(FIGURE_WIDTH_IN, 1.25 * len(joints) + 0.6), sharex=True, squeeze=False
    )
    for ax, joint in zip(axes[:, 0], joints, strict=True):
        ax.plot(t, [r.angles_deg.get(joint, np.nan) for r in used], color="#1f5fa8", lw=1.2)
        for rep in run.summary.reps:
            ax.axvspan(
                rep.t_start,
                rep.t_end,
                color="#cccccc" if rep.partial else "#f0a030",
                alpha=0.3,
                hatch="//" if rep.partial else None,
                lw=0,
            )
        ax.set_title(f"{human_name(joint)} (°)", fontsize=8, loc="left", pad=2)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)", fontsize=8)
    fig.suptitle("Joint angles; repetitions shaded (grey hatched: partial, not counted)", fontsize=9)
    return _png(fig)


def rom_figure(run: OfflineRun) -> str | None:
    """Range of motion per repetition against the target, one group of bars per target joint."""
    targets = run.summary.target_rom
    reps = run.summary.reps
    if not targets or not reps:
        return None
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH_IN, 2.8))
    width = 0.8 / len(targets)
    x = np.arange(len(reps))
    for k, (joint, target) in enumerate(targets.items()):
        values = [r.rom.get(joint, np.nan) for r in reps]
        bars = ax.bar(x + k * width, values, width, label=human_name(joint))
        for bar, rep in zip(bars, reps, strict=True):
            if rep.partial:
                bar.set_hatch("//")
                bar.set_alpha(0.5)
        ax.hlines(target, x[0] - 0.5 * width, x[-1] + (len(targets) - 0.5) * width, colors=bars.patches[0].get_facecolor(), linestyles="dashed", lw=1)  # fmt: skip
    ax.set_xticks(x + 0.4 - width / 2, [f"{r.index} {r.side[0].upper()}" for r in reps], fontsize=7)
    ax.set_ylabel("range of motion (°)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_title("Range of motion per repetition (dashed: target; hatched: partial)", fontsize=9)
    # Below the axes, never over the bars.
    ax.legend(fontsize=7, ncols=min(4, len(targets)), loc="upper center", bbox_to_anchor=(0.5, -0.18), frameon=False)
    ax.grid(axis="y", alpha=0.3)
    return _png(fig)


def _deg(value: float | None) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.0f}°"


def partial_reason(rep: RepSummary, exercise: Exercise, summary: SessionSummary) -> str:
    """Why a repetition was reported and not counted, in words: the detector's reason (`partial_reason`),
    with the share of the target reached when it was too small; a summary written before the detector gave
    its reason is read both ways."""
    if not rep.partial:
        return ""
    if rep.partial_reason == "interrupted":
        return "not counted: the recording or tracking ended before the return"
    either = "" if rep.partial_reason == "too_small" else ", or the movement was interrupted"
    reached = [
        (joint, rep.rom[joint] / target)
        for joint, target in summary.target_rom.items()
        if target > 0 and joint in rep.rom and (side_of(joint) is None or rep.side in ("both", side_of(joint)))
    ]
    if reached:
        joint, fraction = min(reached, key=lambda item: item[1])
        return (
            f"not counted: {human_name(joint).lower()} reached {100 * fraction:.0f}% of its target "
            f"(at least {100 * exercise.partial_fraction:.0f}% counts){either}"
        )
    return f"not counted: the movement was too small{either}"


def score_reasons(score: Score, exercise: Exercise) -> str:
    """The parts of a score and its penalties, as a sentence: why this repetition got this number."""
    weights = exercise.score_weights
    parts = [
        f"{label} {value:.0f}/100 (weight {getattr(weights, name):g})"
        for name, label in (("rom", "range"), ("tempo", "tempo"), ("symmetry", "symmetry"), ("hold", "hold"))
        if (value := getattr(score, name)) is not None
    ]
    text = "; ".join(parts)
    descriptions = {c.name: c.description for c in exercise.compensations}
    for penalty in score.penalties:
        what = descriptions.get(penalty.name) or penalty.name.replace("_", " ")
        text += (
            f"; −{penalty.points:g} points: {what} ({human_name(penalty.coordinate).lower()} moved "
            f"{abs(penalty.excursion):.0f}°, more than the {penalty.threshold:.0f}° allowed)"
        )
    return text


def targets_table(summary: SessionSummary) -> str:
    """Per joint and side: the target, what the counted repetitions reached on average and at best."""
    rows = []
    for joint, target in summary.target_rom.items():
        mean, best = summary.rom_mean.get(joint), summary.rom_best.get(joint)
        share = "–" if mean is None or target <= 0 else f"{100 * mean / target:.0f}%"
        side = side_of(joint) or "both"
        rows.append(
            f"<tr><td class=text>{html.escape(human_name(joint))}</td><td class=text>{side}</td>"
            f"<td>{_deg(target)}</td><td>{_deg(mean)}</td><td>{_deg(best)}</td><td>{share}</td></tr>"
        )
    if not rows:
        return "<p>This exercise has no range-of-motion target.</p>"
    return (
        "<table class=keep><tr><th class=text>Joint</th><th class=text>Side</th><th>Target</th>"
        "<th>Mean reached</th><th>Best</th><th>Mean / target</th></tr>" + "".join(rows) + "</table>"
    )


def reps_table(summary: SessionSummary, exercise: Exercise) -> str:
    joints = list(summary.target_rom) or exercise.joints_of_interest
    header = "".join(f"<th>{html.escape(human_name(j))}</th>" for j in joints)
    rows = []
    for r in summary.reps:
        cells = "".join(f"<td>{_deg(r.rom.get(j))}</td>" for j in joints)
        why = partial_reason(r, exercise, summary) or score_reasons(r.score_parts, exercise)
        rows.append(
            f"<tr class={'partial' if r.partial else 'counted'}><td>{r.index}</td><td class=text>{r.side}</td>"
            f"<td>{r.t_start:.1f}</td><td>{r.duration:.1f}</td>{cells}<td>{r.score:.0f}</td>"
            f"<td class=text>{html.escape(why)}</td></tr>"
        )
    return (
        "<table><tr><th>#</th><th class=text>Side</th><th>Start (s)</th><th>Duration (s)</th>"
        f"{header}<th>Score</th><th class=text>Why this score</th></tr>" + "".join(rows) + "</table>"
    )


def header_block(header: ReportHeader) -> str:
    fields = [
        ("Patient", header.patient),
        ("Patient id", header.patient_id),
        ("Session date", header.session_date),
        ("Clinician", header.clinician),
        ("Notes", header.notes),
    ]
    given = [(label, value) for label, value in fields if value]
    if not given:
        return (
            "<p><small>No patient details were given (kinescore report --patient NAME --date YYYY-MM-DD).</small></p>"
        )
    return "<dl class=patient>" + "".join(f"<dt>{k}</dt><dd>{html.escape(v)}</dd>" for k, v in given) + "</dl>"


def page(title: str, body: str) -> str:
    """An HTML page with the report's screen and print styles."""
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
        f"<style>{SCREEN_CSS}{PRINT_CSS}</style></head><body>\n{body}\n</body></html>\n"
    )


def write_report(path: str | Path, run: OfflineRun, source: str = "", header: ReportHeader | None = None) -> Path:
    """The report of one session as a self-contained HTML file."""
    summary = run.summary
    exercise = run.session.profile.exercise
    header = header or ReportHeader()
    mean = "–" if summary.score_mean is None else f"{summary.score_mean:.0f}/100"
    pictures = "".join(f'<img alt="figure" src="data:image/png;base64,{img}">' for img in (angles_figure(run), rom_figure(run)) if img)  # fmt: skip
    weights = exercise.score_weights
    body = f"""<h1>{html.escape(exercise.name)}</h1>
{header_block(header)}
<p class="big">{summary.counted} of {summary.reps_target} repetitions counted, {summary.partial} not counted
(partial); mean score {mean}.</p>
<h2>Targets and what was reached</h2>
{targets_table(summary)}
<h2>Repetitions</h2>
{reps_table(summary, exercise)}
<p><small>How a score is made: the weighted mean of range of motion against the target (weight {weights.rom:g}),
tempo against {_tempo(exercise)} (weight {weights.tempo:g}), left–right symmetry (weight {weights.symmetry:g})
and hold (weight {weights.hold:g}) where they apply, minus the points of each compensation seen.</small></p>
<h2>The movement</h2>
{pictures or "<p>No joint angles: no body was tracked in this recording.</p>"}
<h2>About this exercise</h2><p>{html.escape(exercise.description)}</p>
<p><small>Recording: {html.escape(source)}; {summary.frames} frames, {summary.duration_s:.1f} s;
filter re-initialisations: {summary.reinitialisations}; frames skipped: {summary.errors}.
Made by kinescore on {datetime.now(UTC):%Y-%m-%d %H:%M} UTC.</small></p>"""
    path = Path(path)
    path.write_text(page(f"kinescore report: {exercise.name}", body), encoding="utf-8")
    return path


def _tempo(exercise: Exercise) -> str:
    return "the target tempo" if exercise.tempo is None else f"{exercise.tempo:g} s per repetition"


BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def print_to_pdf(html_path: str | Path, pdf_path: str | Path, timeout_s: float = 120.0) -> Path:
    """The report printed to an A4 PDF by a headless Chromium (the page's own @page size, no header/footer)."""
    import shutil
    import subprocess
    import tempfile

    browser = next((found for name in BROWSERS if (found := shutil.which(name))), None)
    if browser is None:
        raise OSError(f"printing to PDF needs Chromium or Chrome on the PATH (one of: {', '.join(BROWSERS)})")
    html_path, pdf_path = Path(html_path).resolve(), Path(pdf_path).resolve()
    with tempfile.TemporaryDirectory(prefix="kinescore-chromium-") as profile:
        # The flags keep a headless Chromium from calling home (refused on closed networks, and slow).
        command = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run"]
        command += ["--disable-background-networking", "--disable-component-update", "--disable-sync"]
        command += [f"--user-data-dir={profile}", "--no-pdf-header-footer", f"--print-to-pdf={pdf_path}"]
        done = subprocess.run([*command, html_path.as_uri()], capture_output=True, text=True, timeout=timeout_s)
    if done.returncode != 0 or not pdf_path.is_file():
        raise OSError(f"{browser} could not print {html_path} to PDF: {done.stderr.strip()[-500:]}")
    return pdf_path
