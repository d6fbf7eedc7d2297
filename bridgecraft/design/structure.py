"""The structure a blueprint leaves standing, as one instruction per block, bottom-up.

A learned policy's blueprint is a full episode: it places blocks, moves some of them again
and sends some back to staging. What it designed is the structure standing at the end. This
replays the blueprint in the design simulator and returns, for every block left in the
valley, an instruction that puts it where it came to rest, layer by layer from the bottom
(layers of half a block's thickness, by the height of a block's lowest point) and left to
right within a layer, so that every block's supports are placed before it and the decks of
a layer are laid in order. A settled angle within ANGLE_SNAP of the action grid is snapped
onto it (a pillar at 89.98 degrees is a pillar).
"""

from __future__ import annotations

import math

import numpy as np

from bridgecraft.blueprint import Instruction, check_blocks
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.sim import BridgeSim

ANGLE_SNAP = 1.0  # degrees


def angle_about_x(quaternion: np.ndarray) -> float:
    """Degrees in (-90, 90] of a rotation about x (w, x, 0, 0); a box is the same box turned
    by 180 degrees, so angles are folded onto a half turn."""
    angle = math.degrees(2 * math.atan2(quaternion[1], quaternion[0]))
    folded = (angle + 90.0) % 180.0 - 90.0
    return 90.0 if math.isclose(folded, -90.0, abs_tol=1e-9) else folded


def final_structure(instructions: list[Instruction], scene: SceneConfig, gap: float,
                    center: float = 0.0, task: TaskConfig | None = None) -> list[Instruction]:
    step = (task if task is not None else TaskConfig()).angle_grid.step
    layer_height = scene.block_thickness / 2
    check_blocks(instructions, scene.num_blocks)
    sim = BridgeSim(scene, gap=gap, center=center)
    for instruction in instructions:
        sim.place(instruction.block, instruction.y, instruction.z, instruction.angle)
    poses = sim.block_poses()
    standing = []
    for block in np.flatnonzero(sim.active):
        y, z = float(poses[block, 1]), float(poses[block, 2])
        angle = angle_about_x(poses[block, 3:])
        snapped = step * round(angle / step)
        if abs(angle - snapped) < ANGLE_SNAP:
            angle = 90.0 if snapped == -90.0 else float(snapped)
        radians = math.radians(angle)
        half_height = (scene.block_length * abs(math.sin(radians))
                       + scene.block_thickness * abs(math.cos(radians))) / 2
        layer = round((z - half_height) / layer_height)
        standing.append((layer, y, Instruction(int(block), y, z, angle)))
    standing.sort(key=lambda item: item[:2])
    return [instruction for _, _, instruction in standing]
