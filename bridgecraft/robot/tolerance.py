"""Deprecated shim, kept for one release: the placement-error check moved to
`bridgecraft.design.tolerance` (issue 46: the placement checks are replays in the design
simulator, so they belong to the design layer). The new module is imported lazily, as
tests/test_layers.py asks of shims."""

from bridgecraft.deprecation import moved_names

__deprecated_for__ = "bridgecraft.design.tolerance"
_MOVED = ("PLACEMENT_ERRORS", "placement_tolerance", "tolerates_placement_errors")


__getattr__ = moved_names(__name__, __deprecated_for__, _MOVED)
