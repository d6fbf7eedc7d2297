"""The oracle designer: the minimal-material pillar-and-deck bridge for any gap.

A bridge of k decks lays k blocks flat end to end across the gap, resting on both cliffs at
the ends, and stands one pillar (an upright block, as tall as the cliff) under each of the
k - 1 joints, so it uses 2k - 1 blocks. Every ray over the gap must see a deck at deck height
and a deck spans at most one block length, so no flat bridge of these blocks uses fewer
decks; and a deck end over the valley needs a support below it, so no fewer pillars.

All values are snapped to the environment's action grid: the instructions are actions the
policy could take, which is the point: the oracle proves the action space admits the
minimal designs, and its block count is the material reference for learned policies.
"""

from __future__ import annotations

import math

import numpy as np

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig, TaskConfig

MIN_CLIFF_OVERLAP = 0.005  # metres of deck resting on each cliff, at least
GRID_TOLERANCE = 1e-9


class DesignError(ValueError):
    """The oracle cannot design a bridge for this gap with these blocks."""


def min_blocks(gap: float, center: float, scene: SceneConfig, task: TaskConfig) -> int:
    """Blocks of the minimal design (the oracle's), or DesignError if there is none."""
    return len(design(gap, center, scene, task))


def min_blocks_or_none(gap: float, center: float, scene: SceneConfig,
                       task: TaskConfig) -> int | None:
    """`min_blocks`, or None where the oracle has no design."""
    try:
        return min_blocks(gap, center, scene, task)
    except DesignError:
        return None


def design(gap: float, center: float, scene: SceneConfig | None = None,
           task: TaskConfig | None = None) -> list[Instruction]:
    """Pillars first, then decks left to right, as grid-aligned instructions."""
    scene = scene if scene is not None else SceneConfig()
    task = task if task is not None else TaskConfig()
    _check_supported(scene, task)
    length, thick = scene.block_length, scene.block_thickness
    left, right = center - gap / 2, center + gap / 2
    for decks in range(1, (scene.num_blocks + 1) // 2 + 1):
        first_deck_y = _first_deck_center(left, right, decks, scene, task)
        if first_deck_y is None:
            continue
        joints = [first_deck_y + length / 2 + j * length for j in range(decks - 1)]
        if any(y - thick / 2 < left or y + thick / 2 > right for y in joints):
            continue  # a pillar would stand on a cliff
        pillars = [Instruction(block, y, length / 2, 90.0) for block, y in enumerate(joints)]
        deck_z = scene.cliff_height + thick / 2
        deck_list = [Instruction(len(joints) + j, first_deck_y + j * length, deck_z, 0.0)
                     for j in range(decks)]
        return [_snap(i, task) for i in pillars + deck_list]
    raise DesignError(f"no pillar-and-deck bridge of at most {scene.num_blocks} blocks spans "
                      f"a gap of {gap:.4f} m on this action grid")


def _first_deck_center(left: float, right: float, decks: int, scene: SceneConfig,
                       task: TaskConfig) -> float | None:
    """Grid y of the leftmost deck that best centres a chain of `decks` decks, or None when
    no grid position leaves MIN_CLIFF_OVERLAP on both cliffs."""
    length, grid = scene.block_length, task.y_grid
    chain = decks * length
    # The chain's left end s must satisfy s <= left - overlap and s + chain >= right + overlap.
    lowest = right + MIN_CLIFF_OVERLAP - chain + length / 2
    highest = left - MIN_CLIFF_OVERLAP + length / 2
    if lowest > highest + GRID_TOLERANCE:
        return None
    first = math.ceil((lowest - grid.low) / grid.step - GRID_TOLERANCE)
    last = math.floor((highest - grid.low) / grid.step + GRID_TOLERANCE)
    if first > last:
        return None
    middle = (lowest + highest) / 2
    candidates = grid.low + grid.step * np.arange(first, last + 1)
    return float(candidates[np.argmin(np.abs(candidates - middle))])


def _snap(instruction: Instruction, task: TaskConfig) -> Instruction:
    grids = (task.y_grid, task.z_grid, task.angle_grid)
    values = (instruction.y, instruction.z, instruction.angle)
    y, z, angle = (grid.value(grid.index_of(v)) for grid, v in zip(grids, values))
    return Instruction(instruction.block, y, z, angle)


def _check_supported(scene: SceneConfig, task: TaskConfig) -> None:
    if not math.isclose(scene.cliff_height, scene.block_length):
        raise DesignError("the oracle's pillars are one block tall: it needs cliff_height == "
                          f"block_length, got {scene.cliff_height} and {scene.block_length}")
    ratio = scene.block_length / task.y_grid.step
    if abs(ratio - round(ratio)) > 1e-6:
        raise DesignError(f"decks abut only if block_length ({scene.block_length}) is a "
                          f"multiple of the y grid step ({task.y_grid.step})")
