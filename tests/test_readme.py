"""The README's Python example runs as written, on a scripted recording in the working directory.

A README is the first code a user copies: this test extracts every ```python block of README.md and
executes it (in a temporary directory holding the `session.jsonl` the example reads), so an API change
that breaks the example fails the suite instead of the user.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import pytest

from kinescore import synthesize, write_jsonl

README = Path(__file__).resolve().parents[1] / "README.md"
PYTHON_BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)


def python_blocks() -> list[str]:
    return PYTHON_BLOCK.findall(README.read_text(encoding="utf-8"))


def test_the_readme_has_a_python_example() -> None:
    assert python_blocks(), "README.md lost its ```python example"


@pytest.mark.parametrize("index", range(len(python_blocks())))
def test_readme_python_block_runs(index: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    scripted = synthesize("deep_squat", reps=3, seed=2, noise="kinect")
    write_jsonl(scripted.recording, tmp_path / "session.jsonl")
    monkeypatch.chdir(tmp_path)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(python_blocks()[index], f"README.md python block {index}", "exec"), {"__name__": "__readme__"})
    lines = out.getvalue().splitlines()
    # The example prints one line per counted repetition and then the session summary as JSON.
    summary = json.loads(lines[-1])
    assert len(summary["reps"]) == 3, summary["reps"]
    rep_lines = lines[:-1]
    assert len(rep_lines) == 3, rep_lines
    assert all(line.split()[0].isdigit() for line in rep_lines), rep_lines
