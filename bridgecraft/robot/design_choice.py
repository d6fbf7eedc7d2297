"""Deprecated shim, kept for one release: the choice of a design for the arm moved to
`bridgecraft.designers.choice`.

The import of the new module is lazy, inside `__getattr__`: `robot` sits below the composition
layer, so importing this module must not import it (tests/test_layers.py lets a module marked
`__deprecated_for__` import its new home, lazily, and nothing else upwards).
"""

import warnings

__deprecated_for__ = "bridgecraft.designers.choice"
_MOVED = ("SAMPLES", "ChosenDesign", "choose_design", "choose_policy_design", "make_design")


def __getattr__(name: str):
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from bridgecraft.designers import choice as new_home

    warnings.warn(f"{__name__}.{name} is deprecated; import it from {__deprecated_for__}",
                  DeprecationWarning, stacklevel=2)
    return getattr(new_home, name)
