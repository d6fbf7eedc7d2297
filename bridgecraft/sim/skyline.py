"""Downward ray casts over the gap: the height of the structure, success and flatness.

This is the paper's success test: sample points on the segment between the two inner cliff
edges, cast a ray straight down at each, and call the bridge built when every ray hits a
block at least one block thickness above the cliff top (less a small tolerance for contact
penetration).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from bridgecraft.config import SceneConfig

RAY_START_Z = 2.0  # above anything a settled scene can hold
_DOWN = np.array([0.0, 0.0, -1.0])


def ray_ys(config: SceneConfig, gap: float, center: float) -> np.ndarray:
    """y of the ray sample points: both inner cliff edges and evenly spaced points between."""
    count = math.ceil(gap / config.ray_spacing - 1e-9) + 1
    return np.linspace(center - gap / 2, center + gap / 2, count)


class Skyline:
    """Casts the rays for one gap; reuses its buffers across calls."""

    def __init__(self, model: mujoco.MjModel, config: SceneConfig, block_geoms: np.ndarray,
                 gap: float, center: float, geomgroup: np.ndarray | None = None):
        self.model = model
        self.config = config
        self.ys = ray_ys(config, gap, center)
        self._is_block = np.zeros(model.ngeom, dtype=bool)
        self._is_block[block_geoms] = True
        self._point = np.zeros(3)
        self._point[2] = RAY_START_Z
        self._hit = np.zeros(1, dtype=np.int32)
        self._geomgroup = geomgroup  # None: every group (mj_ray's convention)

    def _ray(self, data: mujoco.MjData, y: float) -> tuple[float, bool]:
        """Height of the first surface under y (0 when nothing is hit) and whether a block."""
        self._point[1] = y
        distance = mujoco.mj_ray(self.model, data, self._point, _DOWN, self._geomgroup, True,
                                 -1, self._hit)
        if distance < 0:
            return 0.0, False
        return RAY_START_Z - distance, bool(self._is_block[self._hit[0]])

    def cast(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Height of the structure at each sample point and whether a block is there."""
        heights = np.zeros(len(self.ys))
        on_block = np.zeros(len(self.ys), dtype=bool)
        threshold, half_crack = self.config.success_height, self.config.crack_width / 2
        for i, y in enumerate(self.ys):
            height, block = self._ray(data, y)
            if not (block and height >= threshold):  # maybe a crack between two decks
                (left, left_block), (right, right_block) = (
                    self._ray(data, y - half_crack), self._ray(data, y + half_crack))
                bridged = min(left, right)
                if left_block and right_block and bridged > height:
                    height, block = bridged, True
            heights[i], on_block[i] = height, block
        return heights, on_block

    def covered(self, heights: np.ndarray, on_block: np.ndarray) -> np.ndarray:
        """Per sample point: is there a block at deck height or above?"""
        return on_block & (heights >= self.config.success_height)


def total_variation(heights: np.ndarray) -> float:
    """Sum of absolute height differences between neighbouring rays (the paper's roughness)."""
    return float(np.abs(np.diff(heights)).sum())
