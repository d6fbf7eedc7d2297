"""Deprecated shim, kept for one release: the corner holds moved to `bridgecraft.design.margins`
(issue 46: the placement checks are replays in the design simulator, so they belong to the
design layer). The new module is imported lazily, as tests/test_layers.py asks of shims."""

from bridgecraft.deprecation import moved_names

__deprecated_for__ = "bridgecraft.design.margins"
_MOVED = ("CONTACT_TOLERANCE", "CORNER_OVERLAP", "buildable_structure", "corner_holds",
          "is_leaning", "top_corners", "widen_corner_holds")


__getattr__ = moved_names(__name__, __deprecated_for__, _MOVED)
