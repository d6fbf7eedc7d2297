"""Deprecated shim, kept for one release: the placement-error check moved to
`bridgecraft.design.tolerance` (issue 46: the placement checks are replays in the design
simulator, so they belong to the design layer). The new module is imported lazily, as
tests/test_layers.py asks of shims."""

import warnings

__deprecated_for__ = "bridgecraft.design.tolerance"
_MOVED = ("PLACEMENT_ERRORS", "placement_tolerance", "tolerates_placement_errors")


def __getattr__(name: str):
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from bridgecraft.design import tolerance as new_home

    warnings.warn(f"{__name__}.{name} is deprecated; import it from {__deprecated_for__}",
                  DeprecationWarning, stacklevel=2)
    return getattr(new_home, name)
