"""The simulated arm: motion primitives under physics (joint paths, straight lines, grip).

Everything here moves the arm by setting its position actuators' targets and stepping the
physics; nothing is teleported. Frames for a video are captured as it goes.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import mujoco
import numpy as np

from bridgecraft.config import SceneConfig
from bridgecraft.robot.ik import ArmIK, grasp_frame
from bridgecraft.robot.planner import CollisionChecker, HeldBlock, plan, time_parametrise
from bridgecraft.robot.scene import (
    FINGER_CLOSED,
    FINGER_OPEN,
    ROBOT_GEOM_GROUP,
    build_robot_scene,
    visible_options,
)

HOME_GRASP_POSITION = np.array([0.55, 0.0, 0.45])  # out of the perception camera's way
LINE_STEP = 0.005  # m between IK waypoints of a straight-line move
LINE_SPEED = 0.08  # m/s along straight lines
MIN_LINE_SECONDS = 0.5  # even for a few millimetres: a faster servo step overshoots by
# millimetres, enough to shove a neighbouring deck when sliding one shut
GRIP_SECONDS = 0.6
SETTLE_SECONDS = 0.3  # after a move, for the tracking error to decay
VIDEO_EVERY = 0.1  # s of simulated time between video frames
TOP_DOWN = np.array([0.0, 0.0, -1.0])
ESCAPE_RISE, ESCAPE_STEPS = 0.05, 4  # m per step up, out of a near-contact start
OFFSET_CORRECTIONS, OFFSET_TOLERANCE, OFFSET_MOVE_SECONDS = 3, 0.0005, 0.2
OFFSET_ANGLE_TOLERANCE = np.radians(0.2)
BOX_CORNERS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))  # of a unit box


def grasp_rotation(approach: np.ndarray, closing: np.ndarray) -> np.ndarray:
    """Rotation of the grasp frame with z along `approach` and x along `closing`."""
    z = approach / np.linalg.norm(approach)
    x = closing - (closing @ z) * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


class MotionError(RuntimeError):
    """A move could not be found (no IK solution, no path): reported, never a crash."""


@dataclass
class MotionLog:
    planning_times: list[float] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)


class Arm:
    def __init__(self, scene: SceneConfig, gap: float, center: float = 0.0, seed: int = 0,
                 record: bool = False):
        self.scene = scene
        self.model, self.ids = build_robot_scene(scene, gap, center)
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)  # for geometry at other joint angles
        self.ik = ArmIK(self.model, self.ids, seed)
        self.checker = CollisionChecker(self.model, self.ids)
        self.seed = seed
        self.log = MotionLog()
        self.held: HeldBlock | None = None
        # What the last offset removal added to the commanded pose: (position shift, rotation
        # applied on the left), carried into a move that must not remove it again.
        self.servo_offset = (np.zeros(3), np.eye(3))
        joints = self.ids.arm_joints
        limited = self.model.jnt_limited[joints].astype(bool)
        self.low = np.where(limited, self.model.jnt_range[joints, 0], -np.inf)
        self.high = np.where(limited, self.model.jnt_range[joints, 1], np.inf)
        self._renderer = None
        if record:
            self._renderer = mujoco.Renderer(self.model, 480, 640)
        self._next_frame = 0.0
        self._visible = visible_options()
        home = self.ik.solve(HOME_GRASP_POSITION, grasp_rotation(TOP_DOWN, np.array([0, 1.0, 0])),
                             np.array([0, np.pi, np.pi, 0, np.pi, 0]))
        if home.qpos is None:
            raise MotionError("no IK solution for the home pose")
        self.home = home.qpos
        self.data.qpos[self.ids.arm_qpos] = self.home
        self.data.ctrl[self.ids.arm_actuators] = self.home
        self.data.qpos[self.ids.finger_qpos] = FINGER_OPEN
        self.data.ctrl[self.ids.finger_actuators] = FINGER_OPEN
        mujoco.mj_forward(self.model, self.data)
        self.wait(0.5)

    # ------------------------------------------------------------------ physics
    @property
    def q(self) -> np.ndarray:
        return self.data.qpos[self.ids.arm_qpos].copy()

    def _step(self, arm_target: np.ndarray | None = None) -> None:
        if arm_target is not None:
            self.data.ctrl[self.ids.arm_actuators] = arm_target
        mujoco.mj_step(self.model, self.data)
        if self._renderer is not None and self.data.time >= self._next_frame:
            self._renderer.update_scene(self.data, camera="overview",
                                        scene_option=self._visible)
            self.log.frames.append(self._renderer.render().copy())
            self._next_frame = self.data.time + VIDEO_EVERY

    def wait(self, seconds: float) -> None:
        for _ in range(round(seconds / self.model.opt.timestep)):
            self._step()

    def follow(self, trajectory: np.ndarray) -> None:
        for target in trajectory:
            self._step(target)
        self.wait(SETTLE_SECONDS)

    def grip(self, close: bool) -> None:
        """Close on a block, or open by ramping the finger targets, so that the pads peel
        off the block instead of flicking it."""
        fingers = self.ids.finger_actuators
        if close:
            self.data.ctrl[fingers] = FINGER_CLOSED
            self.wait(GRIP_SECONDS)
            return
        start = self.data.qpos[self.ids.finger_qpos].copy()
        steps = round(GRIP_SECONDS / self.model.opt.timestep)
        for k in range(1, steps + 1):
            self.data.ctrl[fingers] = start + (FINGER_OPEN - start) * k / steps
            self._step()

    def finger_clearance(self, q: np.ndarray, geoms: list[int], reach: float) -> float:
        """Smallest distance (capped at `reach`) from the fingers, as they are now, to
        `geoms` with the arm at joint angles `q`; negative where they would overlap."""
        scratch = self._scratch
        scratch.qpos[:] = self.data.qpos
        scratch.qpos[self.ids.arm_qpos] = q
        mujoco.mj_kinematics(self.model, scratch)
        return min((mujoco.mj_geomDistance(self.model, scratch, finger, geom, reach, None)
                    for finger in self.ids.finger_geoms for geom in geoms), default=reach)

    def grasp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        mujoco.mj_kinematics(self.model, self.data)
        return grasp_frame(self.model, self.data, self.ids)

    def fingers_reach_below_grasp(self) -> float:
        """How far below the grasp point the fingers reach as they are now, the hand
        pointing down as at home (their geoms' bounding boxes, from the arm's own model;
        the same at any turn of the hand about the vertical)."""
        model, data = self.model, self.data
        mujoco.mj_kinematics(model, data)
        position, _ = self.grasp_pose()
        lowest = position[2]
        for geom in self.ids.finger_geoms:
            center, half = model.geom_aabb[geom, :3], model.geom_aabb[geom, 3:]
            frame = data.geom_xmat[geom].reshape(3, 3)
            corners = data.geom_xpos[geom] + (center + BOX_CORNERS * half) @ frame.T
            lowest = min(lowest, float(corners[:, 2].min()))
        return position[2] - lowest

    def distances_to_arm(self, origins: list[np.ndarray], direction: np.ndarray) -> list[float]:
        """Distance from each of `origins` along `direction` to the arm's own geoms, as it
        is now, for the rays that hit it (rays see the robot's geom group only)."""
        mujoco.mj_kinematics(self.model, self.data)
        groups = np.zeros(mujoco.mjNGROUP, dtype=np.uint8)
        groups[ROBOT_GEOM_GROUP] = 1
        distances = []
        for origin in origins:
            geom = np.array([-1], dtype=np.int32)
            distance = mujoco.mj_ray(self.model, self.data, origin, direction, groups, 1, -1,
                                     geom)
            if distance >= 0:
                distances.append(distance)
        return distances

    def block_centres(self) -> np.ndarray:
        """Centres of all the physical blocks, in their index order."""
        return self.data.xpos[self.ids.block_bodies]

    def block_pose(self, block: int) -> tuple[np.ndarray, np.ndarray]:
        """(centre, rotation) of physical block `block` as the physics has it now."""
        body = self.ids.block_bodies[block]
        return self.data.xpos[body], self.data.xmat[body].reshape(3, 3)

    def obstacles_besides(self, block: int) -> list[int]:
        """The geoms of the cliffs and of every block but `block`."""
        return [*self.ids.cliff_geoms, *np.delete(self.ids.block_geoms, block).tolist()]

    # ------------------------------------------------------------------ holding
    @property
    def held_block(self) -> int | None:
        """The physical block the fingers hold, None if none."""
        return None if self.held is None else self.held.block

    def hold(self, block: int, offset_position: np.ndarray, offset_rotation: np.ndarray) -> None:
        """Record that the closed fingers hold `block` at this place in the grasp frame: moves
        carry it, and the collision checker treats it as part of the arm."""
        self.held = HeldBlock(block, offset_position, offset_rotation)

    def let_go(self) -> None:
        """Open the fingers and forget the held block."""
        self.grip(False)
        self.held = None

    # ------------------------------------------------------------------ moves
    def go_home(self, tolerance: float) -> None:
        """Move home unless every joint is already within `tolerance` (rad) of it."""
        if np.abs(self.q - self.home).max() > tolerance:
            self.move_to(self.home)

    def solve(self, position: np.ndarray, rotation: np.ndarray,
              seed: np.ndarray | None = None, check_collisions: bool = True) -> np.ndarray:
        """An IK solution (collision-free unless told otherwise), or MotionError."""
        self.checker.sync(self.data, self.held)
        seeds = [self.q if seed is None else seed, self.home]
        for attempt in range(6):
            start = seeds[attempt] if attempt < len(seeds) else self.q
            result = self.ik.solve(position, rotation, start, restarts=0 if attempt < 2 else 8)
            if result.qpos is not None and (not check_collisions
                                            or self.checker.valid(result.qpos)):
                return result.qpos
        raise MotionError(f"no collision-free IK solution for the grasp frame at "
                          f"{np.round(position, 3).tolist()}")

    def move_to(self, goal: np.ndarray) -> None:
        """Collision-free joint-space move (RRT-Connect), executed under physics. From a
        pose within the safety margin of something (after a release, say) the arm first
        backs straight up, where the path can start."""
        self.checker.sync(self.data, self.held)
        for _ in range(ESCAPE_STEPS):
            if self.checker.valid(self.q):
                break
            position, rotation = self.grasp_pose()
            try:
                self.move_line(position + [0, 0, ESCAPE_RISE], rotation)
            except MotionError:
                break  # no straight way up: let the planner report the start
            self.checker.sync(self.data, self.held)
        result = plan(self.checker, self.q, goal, self.low, self.high,
                      seed=self.seed + len(self.log.planning_times))
        self.log.planning_times.append(result.planning_time)
        self.servo_offset = (np.zeros(3), np.eye(3))  # a correction for where it was
        if result.path is None:
            raise MotionError(f"RRT-Connect found no path: {result.status}")
        self.follow(time_parametrise(result.path, self.model.opt.timestep))

    def move_line(self, position: np.ndarray, rotation: np.ndarray,
                  remove_offset: bool = True) -> None:
        """Straight line of the grasp frame to (position, rotation), IK at each waypoint.

        Used for the short approach and retreat moves where the fingers touch the block,
        so it is not collision-checked against the block being grasped or placed. Without
        `remove_offset` the command is moved by the last offset removal's correction and
        no more: where the move ends pressing a block onto its supports, the remaining error
        cannot go, and removing it would only press ever harder."""
        if not remove_offset:
            position = position + self.servo_offset[0]
            rotation = self.servo_offset[1] @ rotation
        start_position, _ = self.grasp_pose()
        distance = float(np.linalg.norm(position - start_position))
        count = max(1, int(np.ceil(distance / LINE_STEP)))
        waypoints, seed = [self.q], self.q
        for k in range(1, count + 1):
            point = start_position + (position - start_position) * k / count
            result = self.ik.solve(point, rotation, seed, restarts=0)
            if result.qpos is None:
                raise MotionError(f"no IK solution along the line to "
                                  f"{np.round(position, 3).tolist()}")
            waypoints.append(result.qpos)
            seed = result.qpos
        self.follow(time_parametrise(waypoints, self.model.opt.timestep,
                                     duration=max(MIN_LINE_SECONDS,
                                                  1.5 * distance / LINE_SPEED)))
        if remove_offset:
            self._remove_offset(position, rotation)

    def _remove_offset(self, position: np.ndarray, rotation: np.ndarray) -> None:
        """Joint friction leaves the servoed arm millimetres (and, at the wrist, a degree or
        so) short of its target; read the encoders and move the command by the remaining
        error, in position and in orientation, until it is gone."""
        aim, aim_rotation = position.copy(), rotation.copy()
        self.servo_offset = (np.zeros(3), np.eye(3))
        for _ in range(OFFSET_CORRECTIONS):
            actual, actual_rotation = self.grasp_pose()
            error = position - actual
            rotation_error = rotation @ actual_rotation.T  # world frame: actual -> wanted
            angle = np.arccos(np.clip((np.trace(rotation_error) - 1) / 2, -1.0, 1.0))
            if np.linalg.norm(error) < OFFSET_TOLERANCE and angle < OFFSET_ANGLE_TOLERANCE:
                return
            aim = aim + error
            aim_rotation = rotation_error @ aim_rotation
            command = self.data.ctrl[self.ids.arm_actuators].copy()
            result = self.ik.solve(aim, aim_rotation, command, restarts=0)
            if result.qpos is None:
                return
            self.follow(time_parametrise([command, result.qpos], self.model.opt.timestep,
                                         duration=OFFSET_MOVE_SECONDS))
            self.servo_offset = (aim - position, aim_rotation @ rotation.T)
