"""The paper's reward, as pure functions of the skyline and the blocks in the valley.

R = c_cons R_cons + c_succ R_succ + c_flat R_flat + c_mat R_mat, with
R_cons the fraction of rays that hit a block at deck height, R_succ = 1 when all do,
R_flat = R_succ * max(d - sum |h_{i+1} - h_i|, 0) and R_mat = R_succ * (1 - n_valley / N).
"""

from __future__ import annotations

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
    total: float

    def to_dict(self) -> dict:
        return asdict(self)


def reward_terms(covered: np.ndarray, heights: np.ndarray, blocks_in_valley: int,
                 num_blocks: int, task: TaskConfig) -> RewardTerms:
    construction = float(np.mean(covered))
    built = bool(np.all(covered))
    success = float(built)
    flatness = max(task.flat_tolerance - total_variation(heights), 0.0) if built else 0.0
    material = (1.0 - blocks_in_valley / num_blocks) if built else 0.0
    total = (task.c_cons * construction + task.c_succ * success + task.c_flat * flatness
             + task.c_mat * material)
    return RewardTerms(construction, success, flatness, material, total)
