"""The discrete action (block, y bin, z bin, angle bin) and its instruction."""

from __future__ import annotations

import numpy as np

from bridgecraft.blueprint import Instruction
from bridgecraft.config import TaskConfig


class ActionCodec:
    """Maps MultiDiscrete actions to instructions and back, on the TaskConfig grids."""

    def __init__(self, num_blocks: int, task: TaskConfig):
        self.num_blocks = num_blocks
        self.grids = (task.y_grid, task.z_grid, task.angle_grid)
        self.nvec = np.array([num_blocks, *(grid.count for grid in self.grids)], dtype=np.int64)

    def decode(self, action) -> Instruction:
        action = np.asarray(action)
        if action.shape != (4,):
            raise ValueError(f"an action is 4 integers (block, y bin, z bin, angle bin), "
                             f"got shape {action.shape}")
        for name, index, size in zip(("block", "y bin", "z bin", "angle bin"), action,
                                     self.nvec):
            if not 0 <= index < size:
                raise ValueError(f"{name} must be in [0, {size - 1}], got {index}")
        y, z, angle = (grid.value(i) for grid, i in zip(self.grids, action[1:]))
        return Instruction(int(action[0]), y, z, angle)

    def encode(self, instruction: Instruction) -> np.ndarray:
        if not 0 <= instruction.block < self.num_blocks:
            raise ValueError(f"block must be in [0, {self.num_blocks - 1}], "
                             f"got {instruction.block}")
        values = (instruction.y, instruction.z, instruction.angle)
        bins = [grid.index_of(v) for grid, v in zip(self.grids, values)]
        return np.array([instruction.block, *bins], dtype=np.int64)
