"""Deprecated shim, kept for one release: the design episode moved to `bridgecraft.designers`
(`bridgecraft.designers.episode`, `.protocol`, `.oracle`, `.registry`).

The import of the new package is lazy, inside `__getattr__`: `design` sits below `env` and the
composition layer, so importing this module must not import them (tests/test_layers.py lets a
module marked `__deprecated_for__` import its new home, lazily, and nothing else upwards).
"""

from bridgecraft.deprecation import moved_names

__deprecated_for__ = "bridgecraft.designers"
_MOVED = ("DESIGNERS", "Designer", "DesignOutcome", "OracleDesigner", "make_designer",
          "run_design")


__getattr__ = moved_names(__name__, __deprecated_for__, _MOVED)
