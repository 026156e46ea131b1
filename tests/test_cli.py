"""The command line: every command registers, `--help` works and imports none of the heavy libraries,
errors are one line without a traceback."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from kinescore.cli import COMMANDS, build_parser, main

HEAVY = ("scipy", "numba", "pinocchio", "zenoh")


def test_help_lists_every_command(capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    for name in COMMANDS:
        assert name in text


def test_every_command_registers_with_the_summary_help_lists() -> None:
    for name, command in COMMANDS.items():
        parser = build_parser([name])
        subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        helps = {action.dest: action.help for action in subparsers._choices_actions}
        assert helps[name] == command.summary, name


def _heavy_modules_after(code: str) -> list[str]:
    """The heavy libraries a fresh interpreter has imported after running `code`."""
    probe = f"import sys\n{code}\nprint(' '.join(m for m in sys.modules if m.split('.')[0] in {HEAVY!r}))"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        [],
        ["bench", "--help"],
        ["bench", "real", "--help"],
        ["evaluate", "--help"],
        ["tune", "--help"],
        ["analyze", "--help"],
    ],
)
def test_help_imports_no_heavy_library(argv: list[str]) -> None:
    code = (
        "import contextlib, io\nfrom kinescore.cli import main\n"
        f"with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n    main({argv!r})"
    )
    assert _heavy_modules_after(code) == []


def test_import_kinescore_imports_no_heavy_library_until_a_name_is_used() -> None:
    assert _heavy_modules_after("import kinescore") == []
    assert "pinocchio" in _heavy_modules_after("import kinescore\nkinescore.BodyModel")


def test_python_dash_m_and_a_bad_file_give_a_one_line_error(tmp_path) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"t": 0.0, "joints": {"SpineBase": [0, 0, "x"]}}\n')
    proc = subprocess.run(
        [sys.executable, "-m", "kinescore", "analyze", str(bad), "--exercise", "deep_squat"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "bad.jsonl" in proc.stderr and "line 1" in proc.stderr


def test_the_public_api_is_re_exported() -> None:
    import kinescore

    for name in kinescore.__all__:
        assert getattr(kinescore, name) is not None
    from kinescore.session import Session

    assert kinescore.Session is Session
    with pytest.raises(AttributeError):
        kinescore.NoSuchThing  # noqa: B018
