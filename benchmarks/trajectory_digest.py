"""Digest of a fixed random-action workload, to show that a speed change left physics alone.

    .venv/bin/python benchmarks/trajectory_digest.py [--episodes 40]

Runs whole episodes of uniformly random in-valley actions (`bridgecraft bench env`'s random
workload) from fixed seeds, for planar joints and, with a fifth of the episodes, free
joints, and hashes every step's positions, velocities, observation, reward and settle
figures. Run it on old and new code on the same machine (`PYTHONPATH=<old checkout>`): the
same digest means the same trajectories, bit for bit; the seconds compare their speed.
Floating point may differ between machines, so digests from two machines say nothing.
"""

from __future__ import annotations

import argparse
import hashlib
import time

import numpy as np

from bridgecraft.bench.env_speed import random_action
from bridgecraft.config import SceneConfig
from bridgecraft.env import BridgeEnv

HARD_CASE_PROB = 0.5  # half the episodes on wide gaps, where settles are long


def digest(episodes: int) -> tuple[str, int]:
    hasher = hashlib.sha256()
    steps = 0
    for joint, count in (("planar", episodes), ("free", max(1, episodes // 5))):
        env = BridgeEnv(SceneConfig(joint=joint))
        rng = np.random.default_rng(123)
        for episode in range(count):
            env.reset(seed=episode, options={"hard_case_prob": HARD_CASE_PROB})
            for _ in range(env.task.horizon):
                obs, reward, _, _, info = env.step(random_action(env, rng))
                for array in (env.sim.data.qpos, env.sim.data.qvel, obs,
                              np.array([reward, info["settle_steps"], info["lifted"],
                                        info["peak_rise_speed"]])):
                    hasher.update(np.ascontiguousarray(array).tobytes())
                steps += 1
    return hasher.hexdigest(), steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40)
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    start = time.perf_counter()
    value, steps = digest(args.episodes)
    print(f"digest {value}  ({steps} env steps in {time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()
