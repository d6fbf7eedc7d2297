"""Collision-free joint-space paths: OMPL's RRT-Connect with MuJoCo as the collision checker.

The checker works on a copy of the model (with a safety margin on the robot's geoms) and a
scratch MjData: a joint configuration is valid when no geom of the arm, the hand or the held
block comes closer than the margin to the table, a cliff or another block. A held block is
attached to the grasp frame at the offset measured when it was grasped. Paths are shortcut
and smoothed by OMPL's simplifier, then timed at a bounded joint speed with smooth starts and
stops (`time_parametrise`).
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


@dataclass
class HeldBlock:
    block: int  # index into RobotIds.block_bodies
    offset_position: np.ndarray  # block centre in the grasp frame
    offset_rotation: np.ndarray  # block orientation in the grasp frame


class CollisionChecker:
    def __init__(self, model: mujoco.MjModel, ids: RobotIds):
        self.ids = ids
        self.model = copy.copy(model)
        robot_geoms = np.isin(self.model.geom_bodyid, ids.robot_bodies)
        self.model.geom_margin[robot_geoms] = SAFETY_MARGIN
        self.model.geom_margin[ids.block_geoms] = SAFETY_MARGIN / 2
        self.data = mujoco.MjData(self.model)
        self.robot_geom = robot_geoms
        self.block_of_geom = np.full(self.model.ngeom, -1)
        self.block_of_geom[ids.block_geoms] = np.arange(len(ids.block_geoms))
        self.held: HeldBlock | None = None
        self.checks = 0

    def sync(self, data: mujoco.MjData, held: HeldBlock | None) -> None:
        """Take the blocks' and fingers' poses from the simulation; set the held block."""
        self.data.qpos[:] = data.qpos
        self.held = held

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
        held_block = -2 if self.held is None else self.held.block  # -2: matches no geom
        pairs = data.contact.geom[:data.ncon]  # (n, 2) geom ids, vectorised: this is hot
        robot = self.robot_geom[pairs]
        held = self.block_of_geom[pairs] == held_block
        allowed = ((robot[:, 0] & robot[:, 1])  # within the robot
                   | (robot[:, 0] & held[:, 1]) | (robot[:, 1] & held[:, 0]))  # hand on block
        involved = robot.any(axis=1) | held.any(axis=1)
        return not bool(np.any(involved & ~allowed))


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
