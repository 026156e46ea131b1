"""Lazy re-exports (PEP 562): a package names what it offers and imports each name's module on first use.

So that `import kinescore` and `kinescore --help` do not pay for Pinocchio, numba, scipy and Zenoh
(about 1 s of CPU) before anything needs them. Type checkers see the names through each package's
`if TYPE_CHECKING:` imports.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(package: str, origins: Mapping[str, str]) -> Callable[[str], Any]:
    """A module-level `__getattr__` for `package`: name -> the module that defines it, imported when asked."""

    def __getattr__(name: str) -> Any:
        if name not in origins:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(origins[name]), name)
        setattr(sys.modules[package], name, value)  # the next access is a plain attribute
        return value

    return __getattr__
