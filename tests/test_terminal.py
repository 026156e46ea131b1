"""Progress bars (kinescore.terminal): drawn on a terminal only, never past their total, the items
passed through unchanged; `kinescore tune`'s bar counts optimiser steps, not filter runs."""

from __future__ import annotations

import io
import re
import sys

import pytest

from kinescore import terminal
from kinescore.cli import main
from kinescore.terminal import progress


class Terminal(io.StringIO):
    """A stderr that says it is a terminal, and keeps what was drawn on it."""

    def isatty(self) -> bool:
        return True


def _counts(text: str) -> list[tuple[int, int]]:
    return [(int(a), int(b)) for a, b in re.findall(r"(\d+)/(\d+)", text)]


def test_a_bar_is_drawn_on_a_terminal_and_not_into_a_pipe(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(terminal, "DELAY_S", 0.0)
    screen = Terminal()
    monkeypatch.setattr(sys, "stderr", screen)
    assert list(progress([4, 5, 6], "frames")) == [4, 5, 6]
    assert "frames" in screen.getvalue() and (3, 3) in _counts(screen.getvalue())
    pipe = io.StringIO()
    monkeypatch.setattr(sys, "stderr", pipe)
    assert list(progress(iter("ab"), "frames")) == ["a", "b"]  # no len(): no total, same items
    assert pipe.getvalue() == ""


def test_a_quiet_bar_draws_nothing_even_on_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(terminal, "DELAY_S", 0.0)
    screen = Terminal()
    monkeypatch.setattr(sys, "stderr", screen)
    with terminal.progress_bar(2, "quiet", quiet=True) as bar:
        bar.update(2)
    assert screen.getvalue() == ""


def test_the_tune_bar_never_passes_its_total(monkeypatch: pytest.MonkeyPatch, tmp_path, capsys) -> None:
    monkeypatch.setattr(terminal, "DELAY_S", 0.0)
    screen = Terminal()
    monkeypatch.setattr(sys, "stderr", screen)
    out = tmp_path / "deep_squat.tuning.json"
    argv = ["tune", "--exercise", "deep_squat", "--seeds", "101", "--max-evaluations", "2", "--out", str(out)]
    assert main(argv) == 0 and out.is_file()
    counts = _counts(screen.getvalue())
    assert counts and all(done <= total == 3 for done, total in counts), counts  # the start + 2 steps
    assert "filter runs" in screen.getvalue()
