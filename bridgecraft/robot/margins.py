"""Deprecated shim, kept for one release: the corner holds moved to `bridgecraft.design.margins`
(issue 46: the placement checks are replays in the design simulator, so they belong to the
design layer). The new module is imported lazily, as tests/test_layers.py asks of shims."""

import warnings

__deprecated_for__ = "bridgecraft.design.margins"
_MOVED = ("CONTACT_TOLERANCE", "CORNER_OVERLAP", "buildable_structure", "corner_holds",
          "is_leaning", "top_corners", "widen_corner_holds")


def __getattr__(name: str):
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from bridgecraft.design import margins as new_home

    warnings.warn(f"{__name__}.{name} is deprecated; import it from {__deprecated_for__}",
                  DeprecationWarning, stacklevel=2)
    return getattr(new_home, name)
