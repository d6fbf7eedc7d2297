"""What every build skill shares: the arm, its cameras, the scene and the build's bookkeeping."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bridgecraft.config import SceneConfig
from bridgecraft.robot.arm import Arm
from bridgecraft.robot.params import BuildParams
from bridgecraft.robot.perception import DepthCamera
from bridgecraft.robot.scene import staging_region


@dataclass
class BuildContext:
    scene: SceneConfig
    gap: float
    center: float  # y of the middle of the gap
    params: BuildParams
    arm: Arm
    camera: DepthCamera  # sees the staging row
    bridge_camera: DepthCamera  # sees the structure in the valley
    physical: dict[int, int] = field(default_factory=dict)  # blueprint block id -> physical block
    # physical block -> its length as the build knows it: the designed block's, which the
    # staging camera saw it to be when it was taken (`staged.take_block`)
    lengths: dict[int, float] = field(default_factory=dict)
    pillars: list[float] = field(default_factory=list)  # y of the pillars stood up so far
    occupied_spots: list[np.ndarray] = field(default_factory=list)  # cliff tops a block is on
    # The blueprint's joints between decks (`cracks.deck_joints`), set by the build; None:
    # any seen neighbour within `abut_range` is one.
    joints: list[np.ndarray] | None = None

    @classmethod
    def for_scene(cls, scene: SceneConfig, gap: float, center: float, params: BuildParams,
                  seed: int = 0, record: bool = False) -> BuildContext:
        """A fresh scene with the arm at home and nothing built."""
        arm = Arm(scene, gap, center, seed=seed, record=record)
        return cls(scene, gap, center, params, arm, DepthCamera(arm.model),
                   DepthCamera(arm.model, camera="bridge", size=params.bridge_camera_size))

    def length_of(self, physical: int) -> float:
        """The length of physical block `physical`, one the build has taken from staging."""
        if physical not in self.lengths:
            raise KeyError(f"block {physical} was not taken from the staging row: its length "
                           f"is not known to the build")
        return self.lengths[physical]

    @property
    def staging_region(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) corners of the table area where staged blocks are looked for."""
        return staging_region(self.scene)

    @property
    def square_section(self) -> bool:
        """Whether the blocks' cross-section is square (depth == thickness)."""
        return bool(np.isclose(self.scene.block_depth, self.scene.block_thickness))
