"""Deprecated shim, kept for one release: the policy designer moved to
`bridgecraft.designers.policy`.

The import of the new module is lazy, inside `__getattr__`: `agents` sits below the composition
layer, so importing this module must not import it (tests/test_layers.py lets a module marked
`__deprecated_for__` import its new home, lazily, and nothing else upwards).
"""

import warnings

__deprecated_for__ = "bridgecraft.designers.policy"
_MOVED = ("PolicyDesigner",)


def __getattr__(name: str):
    if name == "SHIPPED_MODEL":  # was a constant; the shipped model is now package data
        from bridgecraft.shipped import shipped_model_path

        warnings.warn(f"{__name__}.SHIPPED_MODEL is deprecated; call "
                      f"bridgecraft.shipped.shipped_model_path()", DeprecationWarning,
                      stacklevel=2)
        return shipped_model_path()
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from bridgecraft.designers import policy as new_home

    warnings.warn(f"{__name__}.{name} is deprecated; import it from {__deprecated_for__}",
                  DeprecationWarning, stacklevel=2)
    return getattr(new_home, name)
