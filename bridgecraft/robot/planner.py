"""Collision-free joint-space paths: OMPL's RRT-Connect with MuJoCo as the collision checker.

The checker works on a copy of the model (with a safety margin on the robot's geoms) and a
scratch MjData: a joint configuration is valid when no geom of the arm, the hand or the held
block comes closer than the margin to the table, a cliff or another block. Its copy's
collision bits let MuJoCo find only those contacts (not the arm's with itself, nor the
blocks' with what they rest on), so a configuration is valid when there are none. A held
block is attached to the grasp frame at the offset measured when it was grasped. A path
whose straight segment from start to goal is free becomes that segment; any other is
shortcut and smoothed by OMPL's simplifier. Paths are timed at a bounded joint speed with
smooth starts and stops (`time_parametrise`).
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from bridgecraft.robot.ik import grasp_frame
from bridgecraft.robot.scene import RobotIds

SAFETY_MARGIN = 0.008  # m kept between the robot (and what it holds) and everything else
PLANNING_TIME = 2.0  # s per RRT-Connect query before giving up
CHECK_RESOLUTION = 0.002  # fraction of the joint-space extent between collision checks
MAX_JOINT_SPEED = 0.4  # rad/s for the fastest joint along a path
CONTINUOUS_SPAN = np.pi  # continuous joints may move this far beyond the endpoints
# Collision bits in the checker's model: MuJoCo collides two geoms when one's contype
# shares a bit with the other's conaffinity, so a moving geom (robot, held block) meets
# only still ones, and neither kind meets its own.
MOVING_BITS = (1, 2)  # (contype, conaffinity)
STILL_BITS = (2, 1)


@dataclass
class HeldBlock:
    block: int  # index into RobotIds.block_bodies
    offset_position: np.ndarray  # block centre in the grasp frame
    offset_rotation: np.ndarray  # block orientation in the grasp frame


class CollisionChecker:
    def __init__(self, model: mujoco.MjModel, ids: RobotIds):
        if model.npair:
            raise ValueError("the checker filters contacts by collision bits, which explicit "
                             f"contact pairs bypass; the model has {model.npair}")
        self.ids = ids
        self.model = copy.copy(model)
        robot_geoms = np.isin(self.model.geom_bodyid, ids.robot_bodies)
        self.model.geom_margin[robot_geoms] = SAFETY_MARGIN
        self.model.geom_margin[ids.block_geoms] = SAFETY_MARGIN / 2
        # The compiled per-body margin bounds the midphase's search: it must cover the
        # margins set here, or a geom within its margin of a multi-geom body goes unseen.
        reach = self.model.geom_margin + self.model.geom_gap
        for body in range(self.model.nbody):
            in_body = self.model.geom_bodyid == body
            self.model.body_margin[body] = reach[in_body].max() if in_body.any() else 0.0
        self.colliding = (self.model.geom_contype | self.model.geom_conaffinity) != 0
        self._set_bits(robot_geoms, MOVING_BITS)
        self._set_bits(~robot_geoms, STILL_BITS)
        self.data = mujoco.MjData(self.model)
        self.held: HeldBlock | None = None
        self.checks = 0

    def _set_bits(self, geoms: np.ndarray, bits: tuple[int, int]) -> None:
        geoms = geoms & self.colliding  # geoms that collide with nothing stay so
        model = self.model
        model.geom_contype[geoms], model.geom_conaffinity[geoms] = bits
        # The compiled per-body bits (the union of its geoms') prune body pairs first.
        for body in np.unique(model.geom_bodyid[geoms]):
            in_body = model.geom_bodyid == body
            model.body_contype[body] = np.bitwise_or.reduce(model.geom_contype[in_body])
            model.body_conaffinity[body] = np.bitwise_or.reduce(model.geom_conaffinity[in_body])

    def sync(self, data: mujoco.MjData, held: HeldBlock | None) -> None:
        """Take the blocks' and fingers' poses from the simulation; set the held block."""
        self.data.qpos[:] = data.qpos
        self.held = held
        block_geoms = self.ids.block_geoms
        moving = np.zeros(self.model.ngeom, bool)
        if held is not None:
            moving[block_geoms[held.block]] = True
        still = np.zeros(self.model.ngeom, bool)
        still[block_geoms] = True
        self._set_bits(still & ~moving, STILL_BITS)
        self._set_bits(moving, MOVING_BITS)

    def valid(self, q: np.ndarray) -> bool:
        self.checks += 1
        data, ids = self.data, self.ids
        data.qpos[ids.arm_qpos] = q
        if self.held is not None:
            mujoco.mj_kinematics(self.model, data)
            position, rotation = grasp_frame(self.model, data, ids)
            adr = ids.block_qpos[self.held.block]
            data.qpos[adr:adr + 3] = position + rotation @ self.held.offset_position
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, (rotation @ self.held.offset_rotation).ravel())
            data.qpos[adr + 3:adr + 7] = quat
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_collision(self.model, data)
        return data.ncon == 0  # the collision bits leave only forbidden contacts


@dataclass
class PlanResult:
    path: list[np.ndarray] | None  # waypoints, start and goal included
    planning_time: float
    status: str


def plan(checker: CollisionChecker, start: np.ndarray, goal: np.ndarray,
         limits_low: np.ndarray, limits_high: np.ndarray, seed: int = 0) -> PlanResult:
    """RRT-Connect from start to goal in the arm's joint space."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    begin = time.perf_counter()
    if not checker.valid(start):
        return PlanResult(None, time.perf_counter() - begin, "start in collision")
    if not checker.valid(goal):
        return PlanResult(None, time.perf_counter() - begin, "goal in collision")
    low = np.where(np.isfinite(limits_low), limits_low,
                   np.minimum(start, goal) - CONTINUOUS_SPAN)
    high = np.where(np.isfinite(limits_high), limits_high,
                    np.maximum(start, goal) + CONTINUOUS_SPAN)
    space = ob.RealVectorStateSpace(len(start))
    bounds = ob.RealVectorBounds(len(start))
    for i in range(len(start)):
        bounds.setLow(i, float(low[i]))
        bounds.setHigh(i, float(high[i]))
    space.setBounds(bounds)
    info = ob.SpaceInformation(space)
    dim = len(start)
    info.setStateValidityChecker(
        lambda state: checker.valid(np.array([state[i] for i in range(dim)])))
    info.setStateValidityCheckingResolution(CHECK_RESOLUTION)
    info.setup()
    start_state, goal_state = space.allocState(), space.allocState()
    for i in range(dim):
        start_state[i], goal_state[i] = float(start[i]), float(goal[i])
    problem = ob.ProblemDefinition(info)
    problem.setStartAndGoalStates(start_state, goal_state)
    planner = og.RRTConnect(info)
    planner.setProblemDefinition(problem)
    planner.setup()
    status = planner.solve(PLANNING_TIME)
    if not problem.hasExactSolution():
        return PlanResult(None, time.perf_counter() - begin, f"no path ({status})")
    path = problem.getSolutionPath()
    if info.checkMotion(start_state, goal_state):
        # Where the straight segment is free, the simplifier's shortcuts ended on it anyway
        # (on every such move of the paper builds), at several times the collision checks.
        path = og.PathGeometric(info, start_state, goal_state)
    else:
        og.PathSimplifier(info).simplifyMax(path)
    waypoints = [np.array([path.getState(k)[i] for i in range(dim)])
                 for k in range(path.getStateCount())]
    return PlanResult(waypoints, time.perf_counter() - begin, "ok")


def time_parametrise(waypoints: list[np.ndarray], timestep: float,
                     max_speed: float = MAX_JOINT_SPEED,
                     duration: float | None = None) -> np.ndarray:
    """Joint targets at every `timestep` along the waypoints, eased in and out, taking
    `duration` seconds or, by default, peaking at `max_speed` for the fastest joint."""
    points = np.asarray(waypoints)
    lengths = np.abs(np.diff(points, axis=0)).max(axis=1)
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
    total = cumulative[-1]
    if total == 0:
        return points[:1]
    if duration is None:
        duration = 1.5 * total / max_speed  # the ease-in-out peaks at 1.5x the mean speed
    times = np.arange(0.0, duration + timestep, timestep)
    phase = np.clip(times / duration, 0, 1)
    progress = total * (3 * phase ** 2 - 2 * phase ** 3)  # smoothstep: zero end speeds
    return np.stack([np.interp(progress, cumulative, points[:, j])
                     for j in range(points.shape[1])], axis=1)
