"""Moved names kept importable from their old module for one release, with a warning."""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable


def moved_names(old_module: str, new_module: str, names: tuple[str, ...]) -> Callable:
    """A module `__getattr__` for `old_module` that hands out `names` from `new_module`,
    imported only when a moved name is first asked for (the new home may sit in a layer
    above the old one: importing the shim must not import it), each with a
    DeprecationWarning naming the new home."""

    def __getattr__(name: str):
        if name not in names:
            raise AttributeError(f"module {old_module!r} has no attribute {name!r}")
        warnings.warn(f"{old_module}.{name} is deprecated; import it from {new_module}",
                      DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(new_module), name)

    return __getattr__
