"""What a build reports: each placement's outcome, the staged blocks' lengths as the camera
measured them, and the built scene judged with the same ray-cast success test as the design
simulator.

The report reads the simulator's ground truth (where the blocks are, how long they are) to
judge the build and to measure the perception's errors; the build itself never does."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np

from bridgecraft.config import SceneConfig
from bridgecraft.robot.arm import Arm
from bridgecraft.robot.perception import BlockEstimate
from bridgecraft.robot.scene import rays_ignore_robot
from bridgecraft.robot.staged import seen_length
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
    length_m: float | None = None  # the designed block's length
    measured_length_m: float | None = None  # the staged block taken for it, as the camera saw it


@dataclass
class SeenLength:
    """One staged block as the camera measured it before the build, against the truth."""

    block: int  # the physical block (matched by its centre, for the report only)
    measured_m: float
    true_m: float

    @property
    def error_m(self) -> float:
        return abs(self.measured_m - self.true_m)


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
    # Every block the staging camera saw before the first move (`seen_lengths`): how long it
    # measured each, and how long each is
    seen_lengths: list[SeenLength] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list, repr=False)

    @property
    def length_error_max_m(self) -> float | None:
        errors = [seen.error_m for seen in self.seen_lengths]
        return max(errors) if errors else None

    @property
    def length_error_median_m(self) -> float | None:
        errors = [seen.error_m for seen in self.seen_lengths]
        return float(np.median(errors)) if errors else None

    def to_dict(self) -> dict:
        data = asdict(self)
        data.pop("frames")
        data["length_error_max_m"] = self.length_error_max_m
        data["length_error_median_m"] = self.length_error_median_m
        return data


def seen_lengths(arm: Arm, staged: list[BlockEstimate]) -> list[SeenLength]:
    """The staged blocks' measured lengths against their true ones (the model's box sizes),
    each matched to the physical block whose centre is nearest to the seen one."""
    centres = arm.block_centres()
    seen = []
    for estimate in staged:
        block = int(np.argmin(np.linalg.norm(centres - estimate.center, axis=1)))
        true_length = 2 * float(arm.model.geom_size[arm.ids.block_geoms[block], 0])
        seen.append(SeenLength(block, seen_length(estimate), true_length))
    return seen


def placement_error(arm: Arm, physical: int, target: np.ndarray,
                    target_rotation: np.ndarray) -> tuple[float, float]:
    """(m, degrees) between where block `physical` is now and where it was aimed: its
    centre, and its long axis (either way along it)."""
    position, rotation = arm.block_pose(physical)
    position_error = float(np.linalg.norm(position - target))
    cosine = min(1.0, abs(float(rotation[:, 0] @ target_rotation[:, 0])))
    return position_error, float(np.degrees(np.arccos(cosine)))


def judge_build(arm: Arm, scene: SceneConfig, gap: float, center: float,
                placements: list[Placement], wall_seconds: float,
                lengths: list[SeenLength] | None = None) -> BuildReport:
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
    half = np.array(scene.lengths) / 2  # physical block i is the scene's block i
    in_valley = int(np.sum((np.abs(xs) < 0.1) & (ys > left - half) & (ys < right + half)))
    times = arm.log.planning_times
    errors = [p.position_error_m for p in placements if p.position_error_m is not None]
    return BuildReport(
        success=success, blocks_used=in_valley, placements=placements,
        planning_time_median_s=float(np.median(times)) if times else None,
        placement_error_max_m=max(errors) if errors else None,
        roughness_m=total_variation(heights), sim_seconds=float(data.time),
        wall_seconds=wall_seconds, seen_lengths=lengths or [], frames=arm.log.frames)
