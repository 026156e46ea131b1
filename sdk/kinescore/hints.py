"""'Did you mean' hints for error messages: one spelling of the typo check every step's errors use."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def suggest(name: str, choices: Iterable[str]) -> str:
    """' (did you mean 'x'?)' for a likely typo of one of the choices, else ''."""
    close = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""
