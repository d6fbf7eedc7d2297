"""Teleport-enabled MuJoCo bridge simulator (MuJoCo only: no Gymnasium, no torch)."""

from bridgecraft.sim.physics import BridgeSim, PlaceResult, check_center, check_gap

__all__ = ["BridgeSim", "PlaceResult", "check_center", "check_gap"]
