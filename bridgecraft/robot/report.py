"""What a build reports: each placement's outcome, and the built scene judged with the same
ray-cast success test as the design simulator."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np

from bridgecraft.config import SceneConfig
from bridgecraft.robot.arm import Arm
from bridgecraft.robot.scene import rays_ignore_robot
from bridgecraft.sim.skyline import Skyline, total_variation


@dataclass
class Placement:
    index: int  # position in the blueprint
    block: int  # the blueprint's block id
    status: str  # "placed", "skipped: ...", "failed: ..."
    target: list[float] | None = None  # (x, y, z) of the block centre the arm aimed at
    position_error_m: float | None = None  # settled block centre vs target
    angle_error_deg: float | None = None  # settled long axis vs target long axis
    crack_closed_m: float = 0.0  # a crack to a neighbouring deck that was pushed or slid shut
    planning_times_s: list[float] = field(default_factory=list)


@dataclass
class BuildReport:
    success: bool
    blocks_used: int
    placements: list[Placement]
    planning_time_median_s: float | None
    placement_error_max_m: float | None
    roughness_m: float
    sim_seconds: float
    wall_seconds: float
    final_cracks_closed_m: list[float] = field(default_factory=list)  # `close_last_cracks`
    frames: list[np.ndarray] = field(default_factory=list, repr=False)

    def to_dict(self) -> dict:
        data = asdict(self)
        data.pop("frames")
        return data


def placement_error(arm: Arm, physical: int, target: np.ndarray,
                    target_rotation: np.ndarray) -> tuple[float, float]:
    """(m, degrees) between where block `physical` is now and where it was aimed: its
    centre, and its long axis (either way along it)."""
    position, rotation = arm.block_pose(physical)
    position_error = float(np.linalg.norm(position - target))
    cosine = min(1.0, abs(float(rotation[:, 0] @ target_rotation[:, 0])))
    return position_error, float(np.degrees(np.arccos(cosine)))


def judge_build(arm: Arm, scene: SceneConfig, gap: float, center: float,
                placements: list[Placement], wall_seconds: float) -> BuildReport:
    """The report on the scene as the arm left it: does the ray test see a bridge, and how
    many blocks are in the valley."""
    model, data = arm.model, arm.data
    mujoco.mj_kinematics(model, data)
    skyline = Skyline(model, scene, arm.ids.block_geoms, gap, center,
                      geomgroup=rays_ignore_robot())
    heights, on_block = skyline.cast(data)
    success = bool(skyline.covered(heights, on_block).all())
    left, right = center - gap / 2, center + gap / 2
    centres = arm.block_centres()
    ys, xs = centres[:, 1], centres[:, 0]
    in_valley = int(np.sum((np.abs(xs) < 0.1) & (ys > left - scene.block_length / 2)
                           & (ys < right + scene.block_length / 2)))
    times = arm.log.planning_times
    errors = [p.position_error_m for p in placements if p.position_error_m is not None]
    return BuildReport(
        success=success, blocks_used=in_valley, placements=placements,
        planning_time_median_s=float(np.median(times)) if times else None,
        placement_error_max_m=max(errors) if errors else None,
        roughness_m=total_variation(heights), sim_seconds=float(data.time),
        wall_seconds=wall_seconds, frames=arm.log.frames)
