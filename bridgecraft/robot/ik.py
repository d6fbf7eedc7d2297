"""Inverse kinematics of the Jaco's grasp frame: damped least squares on MuJoCo Jacobians.

The grasp frame is the hand's pinch site shifted by GRASP_OFFSET to where a block between
the closed fingertips has its centre; its z axis is the approach direction (palm to
fingertips) and its x axis the direction in which the fingers close. Solutions respect the
joint limits of the two limited joints (2 and 3); the others are continuous and are kept
within pi of the seed so that paths do not unwind whole turns.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from bridgecraft.robot.scene import RobotIds

GRASP_OFFSET = np.array([0.003, -0.010, -0.0155])  # held block centre, pinch-site frame
# Closing the three fingers squares a block against them, turned by this much about the
# approach axis (grasp frame z) whatever its turn before: measured over four picks of
# staged blocks as -1.68, -1.90, -2.35 and -1.18 degrees (`docs/ROBOT.md`).
GRASP_YAW = np.radians(-1.8)
DAMPING = 0.05
MAX_STEP = 0.2  # rad per iteration
POSITION_TOLERANCE = 5e-4  # m
ROTATION_TOLERANCE = 5e-3  # rad
MAX_ITERATIONS = 150


@dataclass(frozen=True)
class IKResult:
    qpos: np.ndarray | None  # (6,) arm joint angles, None if not solved
    position_error: float
    rotation_error: float
    iterations: int


def grasp_frame(model: mujoco.MjModel, data: mujoco.MjData, ids: RobotIds):
    """World position and rotation of the grasp frame (needs kinematics to be current)."""
    rotation = data.site_xmat[ids.grip_site].reshape(3, 3)
    return data.site_xpos[ids.grip_site] + rotation @ GRASP_OFFSET, rotation


def rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Axis-angle vector (world frame) that rotates `current` onto `target`."""
    quat_current, quat_target, difference = np.empty(4), np.empty(4), np.empty(3)
    mujoco.mju_mat2Quat(quat_current, current.ravel())
    mujoco.mju_mat2Quat(quat_target, target.ravel())
    mujoco.mju_subQuat(difference, quat_target, quat_current)  # in the current frame
    return current @ difference


class ArmIK:
    """Solves on a scratch MjData so that the simulation's state is never touched."""

    def __init__(self, model: mujoco.MjModel, ids: RobotIds, seed: int = 0):
        self.model, self.ids = model, ids
        self.data = mujoco.MjData(model)
        self.rng = np.random.default_rng(seed)
        joints = ids.arm_joints
        self.limited = model.jnt_limited[joints].astype(bool)
        self.low = np.where(self.limited, model.jnt_range[joints, 0], -np.inf)
        self.high = np.where(self.limited, model.jnt_range[joints, 1], np.inf)
        self._jac_pos = np.zeros((3, model.nv))
        self._jac_rot = np.zeros((3, model.nv))

    def _clamp(self, q: np.ndarray, seed: np.ndarray) -> np.ndarray:
        q = np.clip(q, self.low, self.high)
        free = ~self.limited
        q[free] = seed[free] + (q[free] - seed[free] + np.pi) % (2 * np.pi) - np.pi
        return q

    def _solve_from(self, position, rotation, seed) -> IKResult:
        q = self._clamp(seed.copy(), seed)
        dofs = self.ids.arm_dofs
        for iteration in range(MAX_ITERATIONS):
            self.data.qpos[self.ids.arm_qpos] = q
            mujoco.mj_kinematics(self.model, self.data)
            mujoco.mj_comPos(self.model, self.data)
            current_position, current_rotation = grasp_frame(self.model, self.data, self.ids)
            error = np.concatenate([position - current_position,
                                    rotation_error(current_rotation, rotation)])
            position_error = float(np.linalg.norm(error[:3]))
            angle_error = float(np.linalg.norm(error[3:]))
            if position_error < POSITION_TOLERANCE and angle_error < ROTATION_TOLERANCE:
                return IKResult(q, position_error, angle_error, iteration)
            mujoco.mj_jac(self.model, self.data, self._jac_pos, self._jac_rot,
                          current_position, self.model.site_bodyid[self.ids.grip_site])
            jacobian = np.concatenate([self._jac_pos[:, dofs], self._jac_rot[:, dofs]])
            step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T
                                                + DAMPING ** 2 * np.eye(6), error)
            norm = np.linalg.norm(step)
            if norm > MAX_STEP:
                step *= MAX_STEP / norm
            q = self._clamp(q + step, seed)
        return IKResult(None, position_error, angle_error, MAX_ITERATIONS)

    def solve(self, position: np.ndarray, rotation: np.ndarray, seed: np.ndarray,
              restarts: int = 8) -> IKResult:
        """Grasp frame at (position, rotation); from `seed` first, then random seeds."""
        best = self._solve_from(position, rotation, np.asarray(seed, dtype=float))
        for _ in range(restarts):
            if best.qpos is not None:
                break
            random_seed = self.rng.uniform(np.where(self.limited, self.low, -np.pi),
                                           np.where(self.limited, self.high, np.pi))
            result = self._solve_from(position, rotation, random_seed)
            if result.qpos is not None or result.position_error < best.position_error:
                best = result
        return best

    def forward(self, q: np.ndarray):
        self.data.qpos[self.ids.arm_qpos] = q
        mujoco.mj_kinematics(self.model, self.data)
        return grasp_frame(self.model, self.data, self.ids)
