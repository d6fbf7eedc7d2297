"""Deprecated shim, kept for one release: the choice of a design for the arm moved to
`bridgecraft.designers.choice`.

The import of the new module is lazy, inside `__getattr__`: `robot` sits below the composition
layer, so importing this module must not import it (tests/test_layers.py lets a module marked
`__deprecated_for__` import its new home, lazily, and nothing else upwards).
"""

from bridgecraft.deprecation import moved_names

__deprecated_for__ = "bridgecraft.designers.choice"
_MOVED = ("SAMPLES", "ChosenDesign", "choose_design", "choose_policy_design", "make_design")


__getattr__ = moved_names(__name__, __deprecated_for__, _MOVED)
