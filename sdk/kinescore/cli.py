"""The `kinescore` command line: one sub-command per step of the pipeline.

Each sub-command lives beside the code it drives, in a module with `register(subparsers)`, which
adds its parser and sets `func` to a callable taking the parsed arguments and returning an exit code.
Modules are imported only when needed so that `kinescore --help` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from kinescore.extras import MissingExtraError

# sub-command name -> module providing register(subparsers)
COMMANDS: dict[str, str] = {
    "synth": "kinescore.synth.cli",
    "demo": "kinescore.transport.demo",
    "convert": "kinescore.sensors.cli",
    "filter": "kinescore.filter.cli",
    "bench": "kinescore.bench.cli",
    "profiles": "kinescore.exercise.cli",
    "analyze": "kinescore.session.cli",
    "report": "kinescore.session.cli",
    "progress": "kinescore.session.cli",
    "serve": "kinescore.transport.serve",
    "replay": "kinescore.transport.replay",
    "schema": "kinescore.transport.schema",
    "tune": "kinescore.tuning.cli",
    "evaluate": "kinescore.evaluation.cli",
}


class CliError(Exception):
    """An error meant for the person at the terminal: printed without a traceback."""


def build_parser(commands: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser with the given sub-commands registered (all of them by default)."""
    from kinescore import __version__

    parser = argparse.ArgumentParser(prog="kinescore", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"kinescore {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    # A module may register several commands (analyze and report): register each module once.
    modules = dict.fromkeys(COMMANDS[name] for name in (commands if commands is not None else COMMANDS))
    for module in modules:
        importlib.import_module(module).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    # Import only the module of the command asked for; all of them for --help.
    parser = build_parser([first] if first in COMMANDS else None)
    args = parser.parse_args(argv)
    # kinescore's matrices are small (tens of rows): multi-threaded BLAS only adds overhead and
    # contention, so every command runs single-threaded BLAS.
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 0 if args.command is None else 2
    try:
        return int(args.func(args) or 0)
    except MissingExtraError as exc:  # its message is the whole line: what needs which extra, how to install it
        print(exc, file=sys.stderr)
        return 2
    except (CliError, ValueError, OSError) as exc:
        # Readers and validators raise errors that already name the file, line or field.
        print(f"kinescore {args.command}: error: {exc}", file=sys.stderr)
        return 2
