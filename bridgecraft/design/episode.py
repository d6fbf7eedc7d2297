"""Deprecated shim, kept for one release: the design episode moved to `bridgecraft.designers`
(`bridgecraft.designers.episode`, `.protocol`, `.oracle`, `.registry`).

The import of the new package is lazy, inside `__getattr__`: `design` sits below `env` and the
composition layer, so importing this module must not import them (tests/test_layers.py lets a
module marked `__deprecated_for__` import its new home, lazily, and nothing else upwards).
"""

import warnings

__deprecated_for__ = "bridgecraft.designers"
_MOVED = ("DESIGNERS", "Designer", "DesignOutcome", "OracleDesigner", "make_designer",
          "run_design")


def __getattr__(name: str):
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import bridgecraft.designers as new_home

    warnings.warn(f"{__name__}.{name} is deprecated; import it from {__deprecated_for__}",
                  DeprecationWarning, stacklevel=2)
    return getattr(new_home, name)
