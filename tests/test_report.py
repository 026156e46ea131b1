"""`kinescore report`: one self-contained HTML file, rendered in a real headless browser when there is one."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from kinescore.cli import main

RECORDING = Path(__file__).parent / "data" / "uiprmd" / "Segmented Movements" / "Kinect" / "Positions"
CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report") / "report.html"
    assert (
        main(["report", str(RECORDING / "m01_s01_e01_positions.txt.gz"), "--exercise", "deep_squat", "--out", str(out)])
        == 0
    )
    return out


def test_report_is_self_contained(report) -> None:
    page = report.read_text(encoding="utf-8")
    assert not re.search(r"(src|href)\s*=\s*[\"']?(https?:)?//", page), "external reference in the report"
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(images) >= 2 and all(len(i) > 5000 for i in images)
    # What was done against what was asked comes first (targets, then each repetition and why), then the pictures.
    assert page.index("repetitions counted") < page.index("Targets and what was reached") < page.index("<img")
    assert "1 of 10 repetitions counted" in page


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (apt-get install chromium)")
def test_report_renders_in_headless_chromium(report, tmp_path) -> None:
    png = tmp_path / "report.png"
    script = Path(__file__).parents[1] / "scripts" / "render_report.sh"
    done = subprocess.run(["sh", str(script), str(report), str(png)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000  # a blank 1200x1800 page is a few kB


PDFINFO, PDFTOTEXT, PDFTOPPM = (shutil.which(tool) for tool in ("pdfinfo", "pdftotext", "pdftoppm"))
needs_pdf_tools = pytest.mark.skipif(
    CHROMIUM is None or None in (PDFINFO, PDFTOTEXT, PDFTOPPM),
    reason="printing needs Debian's chromium and poppler-utils (apt-get install chromium poppler-utils)",
)


@pytest.fixture(scope="module")
def scripted_report(tmp_path_factory) -> tuple[Path, object]:
    """A report of a scripted deep squat set with patient fields: every part has something to show."""
    from kinescore import read_recording, synthesize, write_jsonl
    from kinescore.session.offline import run_recording
    from kinescore.session.report import ReportHeader, write_report

    folder = tmp_path_factory.mktemp("scripted_report")
    write_jsonl(synthesize("deep_squat", reps=4, seed=1).recording, folder / "squats.jsonl")
    run = run_recording(read_recording(folder / "squats.jsonl"), "deep_squat")
    header = ReportHeader(patient="Ada Example", patient_id="P-0042", session_date="2026-12-15", clinician="Dr Who")
    return write_report(folder / "report.html", run, "squats.jsonl", header), run


def visible_text(page: str) -> str:
    body = re.sub(r"<style>.*?</style>|<img[^>]*>", "", page, flags=re.DOTALL)
    return re.sub(r"<[^>]+>", " ", body)


def test_report_speaks_human_names_and_explains_every_score(scripted_report) -> None:
    path, run = scripted_report
    text = visible_text(path.read_text(encoding="utf-8"))
    for code in ("knee_angle_r", "hip_flexion_l", "lumbar_extension"):
        assert code not in text, f"code name {code} in the report's text"
    assert "Right knee flexion" in text and "Left hip flexion" in text
    assert "Ada Example" in text and "P-0042" in text and "2026-12-15" in text and "Dr Who" in text
    reps = run.summary.reps
    assert reps, "the scripted set gave no repetition"
    # One explanation per repetition: the parts, and each penalty with its points, in words.
    assert text.count("Why this score") == 1
    assert text.count("range ") >= sum(not r.partial for r in reps)
    penalties = sum(len(r.score_parts.penalties) for r in reps if not r.partial)
    assert text.count(" points: ") == penalties
    for side in ("right", "left"):
        assert f"> {side} <" in path.read_text(encoding="utf-8").replace("<td class=text>", "> ").replace("</td>", " <")


def test_report_without_patient_fields_says_so(report) -> None:
    assert "No patient details were given" in report.read_text(encoding="utf-8")


@needs_pdf_tools
def test_report_prints_on_a4_without_clipping(scripted_report, tmp_path) -> None:
    from kinescore.session.report import print_to_pdf

    path, run = scripted_report
    pdf = print_to_pdf(path, tmp_path / "report.pdf")
    info = subprocess.run([PDFINFO, str(pdf)], capture_output=True, text=True, check=True).stdout
    size = re.search(r"Page size:\s+([\d.]+) x ([\d.]+) pts", info)
    assert size and abs(float(size[1]) - 595.3) < 2 and abs(float(size[2]) - 841.9) < 2, info  # A4 portrait
    text = subprocess.run([PDFTOTEXT, str(pdf), "-"], capture_output=True, text=True, check=True).stdout
    flat = " ".join(text.split())
    # The last column (the reasons) and the last repetition's row made it onto paper: nothing cut at the edge.
    assert "Why this score" in flat and "Ada Example" in flat
    assert flat.count("weight 0.5") >= sum(not r.partial for r in run.summary.reps)
    # No ink in the right margin band (12 mm ≈ 47 px at 100 dpi) of any page.
    subprocess.run([PDFTOPPM, "-r", "100", "-gray", str(pdf), str(tmp_path / "page")], check=True)
    for page in sorted(tmp_path.glob("page*.pgm")):
        width, height, pixels = read_pgm(page)
        margin = [pixels[row * width + col] for row in range(height) for col in range(width - 40, width)]
        assert min(margin) > 200, f"{page.name}: something printed in the right margin"


def read_pgm(path: Path) -> tuple[int, int, bytes]:
    """A binary PGM (P5) as width, height and its grey bytes."""
    data = path.read_bytes()
    fields, offset = [], 0
    while len(fields) < 4:  # magic, width, height, maxval, separated by white space
        end = offset
        while data[end : end + 1].isspace():
            end += 1
        start = end
        while not data[end : end + 1].isspace():
            end += 1
        fields.append(data[start:end])
        offset = end
    assert fields[0] == b"P5", fields
    width, height = int(fields[1]), int(fields[2])
    return width, height, data[offset + 1 : offset + 1 + width * height]


def test_progress_page_from_a_session_log_keeps_good_lines_and_names_bad_ones(tmp_path) -> None:
    from kinescore import Session, synthesize
    from kinescore.messages import SummaryMessage
    from kinescore.session.progress import read_session_log, write_progress

    log = tmp_path / "sessions.jsonl"
    lines = []
    for seed, reps in ((1, 2), (2, 3), (3, 4)):
        session = Session("deep_squat")
        for frame in synthesize("deep_squat", reps=reps, seed=seed).recording.frames:
            session.push(frame)
        summary = session.finish()
        message = SummaryMessage(**summary.model_dump(), sensor_id="kinect-1", state="finished")
        lines.append(message.model_dump_json(by_alias=True))
    lines.insert(1, '{"schema": 1, "session_id": "broken"}')  # a line that is not a summary
    lines.insert(2, "{not json")
    log.write_text("\n".join(lines) + "\n", encoding="utf-8")
    entries, skipped = read_session_log(log)
    assert [e.summary.counted for e in entries] == [2, 3, 4]
    assert [e.label for e in entries] == ["sessions.jsonl:1", "sessions.jsonl:4", "sessions.jsonl:5"]
    assert len(skipped) == 2 and skipped[0].startswith(f"{log}:2: not a session summary")
    assert skipped[1].startswith(f"{log}:3: not JSON")
    page = write_progress(tmp_path / "progress.html", entries, skipped=skipped).read_text(encoding="utf-8")
    assert "Deep squat: 3 sessions" in page and page.count("<tr><td>") == 3
    assert "Right knee flexion" in visible_text(page) and "sessions.jsonl:2" in page


def test_progress_cli_refuses_when_there_is_nothing_to_show(tmp_path, capsys) -> None:
    log = tmp_path / "empty.jsonl"
    log.write_text("{}\n", encoding="utf-8")
    assert main(["progress", "--log", str(log), "--out", str(tmp_path / "p.html")]) == 2
    err = capsys.readouterr().err
    assert "no finished session" in err and "empty.jsonl:1" in err
    assert not (tmp_path / "p.html").exists()
