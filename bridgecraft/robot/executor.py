"""Deprecated: the robot executor was split by skill; import from the new modules.

    Builder, effective_targets           bridgecraft.robot.build
    BuildReport, Placement               bridgecraft.robot.report
    deck_joints                          bridgecraft.robot.cracks
    placement_grasps, box_symmetries,    bridgecraft.robot.grasps
    pre_place_moves, rotation_x, ...
    the build constants (ABUT_RANGE, ...) bridgecraft.robot.params: BUILD_PARAMS.abut_range, ...

This module re-exports those names for one release.
"""

from __future__ import annotations

import warnings
from dataclasses import fields

from bridgecraft.robot.arm import BOX_CORNERS
from bridgecraft.robot.build import Builder, effective_targets
from bridgecraft.robot.cracks import deck_joints
from bridgecraft.robot.grasps import (
    LYING_ACROSS,
    box_symmetries,
    placement_grasps,
    pre_place_moves,
    rotation_x,
    rotation_z,
    square_top_down,
    square_top_down_turns,
    squared_in_hand,
    upright_in_hand,
)
from bridgecraft.robot.params import BUILD_PARAMS
from bridgecraft.robot.report import BuildReport, Placement

__all__ = [
    "BOX_CORNERS", "LYING_ACROSS", "BuildReport", "Builder", "Placement", "box_symmetries",
    "deck_joints", "effective_targets", "placement_grasps", "pre_place_moves", "rotation_x",
    "rotation_z", "square_top_down", "square_top_down_turns", "squared_in_hand",
    "upright_in_hand",
]

warnings.warn("bridgecraft.robot.executor is deprecated: import Builder from "
              "bridgecraft.robot.build (see that module's docstring for the other names)",
              DeprecationWarning, stacklevel=2)

# The old module constants, each now a field of BuildParams (ABUT_RANGE -> abut_range).
_PARAMETERS = {field.name.upper(): field.name for field in fields(BUILD_PARAMS)}


def __getattr__(name: str):
    if name in _PARAMETERS:
        return getattr(BUILD_PARAMS, _PARAMETERS[name])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
