"""Optional dependencies: kinescore.extras agrees with pyproject.toml, the base install does not pull in
what only evaluation and benches need, and a missing extra is one line naming it."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from kinescore.cli import main
from kinescore.extras import EXTRAS

PYPROJECT = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text(encoding="utf-8"))["project"]


def _names(requirements: list[str]) -> set[str]:
    return {re.split(r"[<>=\[;! ]", r, maxsplit=1)[0].lower() for r in requirements}


def test_each_extra_brings_the_modules_kinescore_checks_for() -> None:
    optional = PYPROJECT["optional-dependencies"]
    for extra, modules in EXTRAS.items():
        assert _names(optional[extra]) == {m.lower() for m in modules}
    assert not _names(PYPROJECT["dependencies"]) & {m.lower() for ms in EXTRAS.values() for m in ms}
    assert "kinescore[eval,bench]" in optional["test"]  # make test has everything


def test_a_missing_extra_is_one_line_naming_it(monkeypatch: pytest.MonkeyPatch, capsys, tmp_path: Path) -> None:
    monkeypatch.setitem(EXTRAS, "eval", ("spm1d", "kinescore_no_such_module"))
    assert main(["evaluate", "--data", str(tmp_path), "--exercise", "deep_squat"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (
        "kinescore evaluate needs the [eval] extra (kinescore_no_such_module not installed): "
        "pip install 'kinescore[eval]'"
    )
