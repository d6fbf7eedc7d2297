"""The paper's reward, as pure functions of the skyline and the blocks in the valley.

R = c_cons R_cons + c_succ R_succ + c_flat R_flat + c_mat R_mat, with
R_cons the fraction of rays that hit a block at deck height, R_succ = 1 when all do,
R_flat = R_succ * max(d - sum |h_{i+1} - h_i|, 0) and R_mat = R_succ * (1 - n_valley / N).

Two training-only terms of ours are added with their weights (0 by default: the paper's R):
R_level, the fraction of rays that hit a block within `level_tolerance` of the flat deck's
height, and R_flat_shaped = R_succ * exp(-sum |h_{i+1} - h_i| / flat_shaped_scale).
Training may also make success need a sealed, supported deck (`TaskConfig.sealed_deck`,
`support_margin_m`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from bridgecraft.config import TaskConfig
from bridgecraft.sim.skyline import total_variation


@dataclass(frozen=True)
class RewardTerms:
    construction: float  # R_cons
    success: float  # R_succ
    flatness: float  # R_flat
    material: float  # R_mat
    level: float  # R_level (ours, training only)
    flatness_shaped: float  # R_flat_shaped (ours, training only)
    total: float

    def to_dict(self) -> dict:
        return asdict(self)


def deck_level(heights: np.ndarray, on_block: np.ndarray, deck_height: float,
               tolerance: float) -> float:
    """Fraction of rays that hit a block within `tolerance` of `deck_height`."""
    return float(np.mean(on_block & (np.abs(heights - deck_height) <= tolerance)))


def reward_terms(covered: np.ndarray, heights: np.ndarray, blocks_in_valley: int,
                 num_blocks: int, task: TaskConfig, *, on_block: np.ndarray | None = None,
                 deck_height: float | None = None, buildable: bool = True) -> RewardTerms:
    """Every term and the weighted total. R_level needs the rays' `on_block` and the flat
    deck's `deck_height` (cliff height + block thickness); without them it is 0, which only
    a task that does not weigh it may accept. `buildable` False (the structure fails a
    training-only test of what the arm builds: TaskConfig.sealed_deck, support_margin_m)
    fails a bridge that the rays pass."""
    construction = float(np.mean(covered))
    built = bool(np.all(covered)) and buildable
    success = float(built)
    roughness = total_variation(heights)
    flatness = max(task.flat_tolerance - roughness, 0.0) if built else 0.0
    material = (1.0 - blocks_in_valley / num_blocks) if built else 0.0
    if deck_height is None or on_block is None:
        if task.c_level:
            raise ValueError("c_level > 0 needs the rays' on_block and the deck height")
        level = 0.0
    else:
        level = deck_level(heights, on_block, deck_height, task.level_tolerance)
    flatness_shaped = math.exp(-roughness / task.flat_shaped_scale) if built else 0.0
    total = (task.c_cons * construction + task.c_succ * success + task.c_flat * flatness
             + task.c_mat * material)
    # Added only when weighted, so that the paper's reward stays bit for bit what it was.
    if task.c_level:
        total += task.c_level * level
    if task.c_flat_shaped:
        total += task.c_flat_shaped * flatness_shaped
    return RewardTerms(construction=construction, success=success, flatness=flatness,
                       material=material, level=level, flatness_shaped=flatness_shaped,
                       total=total)
