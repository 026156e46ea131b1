"""Progress on the terminal for the long commands (tune, evaluate, bench accuracy, bench real, analyze
and report on long recordings): tqdm bars on stderr.

A bar is drawn only when stderr is a terminal (never into a pipe, a log file or a test's capture) and
the command was not asked to be quiet, and only once its loop has run for `DELAY_S`, so that a short
recording shows nothing. Library functions take a `Track` (default `no_progress`) and stay silent;
the commands pass `progress`.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, Protocol, TextIO, TypeVar

if TYPE_CHECKING:
    from tqdm import tqdm

T = TypeVar("T")
DELAY_S = 1.0


class Track(Protocol):
    """Wraps an iterable to report its progress under a label; yields the same items."""

    def __call__(self, items: Iterable[T], label: str, /) -> Iterable[T]: ...


def no_progress(items: Iterable[T], label: str, /) -> Iterable[T]:
    return items


def shown(quiet: bool = False) -> bool:
    return not quiet and sys.stderr.isatty()


def progress_bar(total: int | None, label: str, *, unit: str = "it", quiet: bool = False) -> tqdm[Any]:
    """A bar to `update()` by hand (tqdm on stderr), disabled unless `shown(quiet)`."""
    from tqdm import tqdm

    return tqdm(
        total=total, desc=label, unit=unit, file=sys.stderr, disable=not shown(quiet), delay=DELAY_S, dynamic_ncols=True
    )


def progress(items: Iterable[T], label: str, /) -> Iterable[T]:
    """`items` with a bar while they are consumed (a Track; the total is len(items) when it has one)."""
    total = len(items) if hasattr(items, "__len__") else None  # type: ignore[arg-type]
    with progress_bar(total, label) as bar:
        for item in items:
            yield item
            bar.update()


def log_stream() -> TextIO:
    """stderr for lines printed while a bar is drawn: they go above the bar instead of through it."""
    if not shown():
        return sys.stderr
    from tqdm.contrib import DummyTqdmFile

    return DummyTqdmFile(sys.stderr)
