"""Object-centric observation: one 14-D token per block and per cliff (the paper's state).

Token layout: position (3), Euler angles xyz (3), linear velocity (3), angular velocity (3),
object type (1: 0 block, 1 cliff), time t / T (1). Blocks in the reset state have their first
12 entries replaced by the reset token. Blocks come first, then the left and right cliff.
In an episode with a block budget (`TaskConfig.block_budget_prob`, ours, not the paper's),
the blocks beyond it stay in staging and have type 2: the policy leaves them out.

With `sizes` (`bridgecraft/BridgeSizes-v0`, ours: blocks of several lengths) each token
gains a 15th entry, the block's length in metres (0 for a cliff). The reset token does not cover it:
a block waiting in staging shows its length, so that a policy can choose which block to take.
"""

from __future__ import annotations

import numpy as np

from bridgecraft.sim import BridgeSim

OBJECT_DIM = 14
SIZED_OBJECT_DIM = 15  # with the block's length (BridgeSizes-v0)
LENGTH_COLUMN = 14
CONFIG_DIM = 12  # entries hidden by the reset token
POSITION, LINEAR_VELOCITY = slice(0, 3), slice(6, 9)  # the token's entries in metres (per s)
ANGULAR_VELOCITY = slice(9, 12)
TYPE_COLUMN, TIME_COLUMN = 12, 13
BLOCK_TYPE, CLIFF_TYPE, UNAVAILABLE_TYPE = 0.0, 1.0, 2.0


def object_dim(sizes: bool) -> int:
    """Entries per token: the paper's, or with each block's length (`sizes`)."""
    return SIZED_OBJECT_DIM if sizes else OBJECT_DIM


def sizes_observed(scene, task) -> bool:
    """Whether a training run's envs show each block's length: where its blocks' lengths
    differ (drawn by the task, `TaskConfig.block_length_choices`, or fixed by the scene) they
    do, so that its policy can tell its blocks apart; with the paper's blocks, all l long,
    they do not, and the tokens stay the paper's."""
    return task.block_length_choices is not None or not scene.unit_blocks


def quat_to_euler(quat: np.ndarray) -> np.ndarray:
    """(n, 4) quaternions wxyz -> (n, 3) intrinsic xyz Euler angles (roll, pitch, yaw)."""
    w, x, y, z = quat.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def observe(sim: BridgeSim, step: int, horizon: int, reset_token: float,
            available: int | None = None, sizes: bool = False) -> np.ndarray:
    """`available`: blocks 0 .. available - 1 may be placed (None: all); `sizes`: the
    tokens carry each block's length (SIZED_OBJECT_DIM entries)."""
    num_blocks = sim.config.num_blocks
    obs = np.zeros((num_blocks + 2, object_dim(sizes)), dtype=np.float32)
    poses = sim.block_poses()
    obs[:num_blocks, POSITION] = poses[:, :3]
    obs[:num_blocks, 3:6] = quat_to_euler(poses[:, 3:])
    velocities = sim.block_velocities()
    obs[:num_blocks, LINEAR_VELOCITY] = velocities[:, :3]
    obs[:num_blocks, ANGULAR_VELOCITY] = velocities[:, 3:]
    obs[:num_blocks][~sim.active, :CONFIG_DIM] = reset_token
    obs[:num_blocks, TYPE_COLUMN] = BLOCK_TYPE
    if available is not None:
        obs[available:num_blocks, TYPE_COLUMN] = UNAVAILABLE_TYPE
    obs[num_blocks:, POSITION] = sim.cliff_positions()
    obs[num_blocks:, TYPE_COLUMN] = CLIFF_TYPE
    obs[:, TIME_COLUMN] = step / horizon
    if sizes:
        obs[:num_blocks, LENGTH_COLUMN] = sim.config.lengths
    return obs
