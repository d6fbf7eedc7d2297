"""Compare ways of collecting experience, policy inference included, in one run.

    .venv/bin/python benchmarks/rollout_options.py [--steps 64]

- in-process: the 32 environments stepped in turn by the learner's process;
- ParallelEnvs(workers=W): W worker processes, each stepping a slice of the environments;
- gymnasium AsyncVectorEnv: one process per environment (shared memory observations).
Each runs the same untrained policy for `--steps` steps per environment.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np
import torch

from bridgecraft.agents.rollout import ParallelEnvs
from bridgecraft.agents.train import make_policy
from bridgecraft.agents.train_config import TrainConfig
from bridgecraft.env import BridgeEnv

NUM_ENVS = TrainConfig().num_envs


def time_parallel_envs(policy, workers: int, steps: int) -> float:
    envs = ParallelEnvs(NUM_ENVS, workers)
    try:
        obs = envs.reset(0)
        start = time.perf_counter()
        for _ in range(steps):
            actions = policy.act(torch.from_numpy(obs))[0].numpy()
            obs = envs.step(actions).obs
        return steps * NUM_ENVS / (time.perf_counter() - start)
    finally:
        envs.close()


def time_async_vector_env(policy, steps: int) -> float:
    envs = gym.vector.AsyncVectorEnv([BridgeEnv for _ in range(NUM_ENVS)], shared_memory=True,
                                     context="spawn")
    try:
        obs, _ = envs.reset(seed=0)
        start = time.perf_counter()
        for _ in range(steps):
            actions = policy.act(torch.from_numpy(np.asarray(obs)))[0].numpy()
            obs = envs.step(actions)[0]
        return steps * NUM_ENVS / (time.perf_counter() - start)
    finally:
        envs.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=64)
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    policy = make_policy(TrainConfig())
    cores = os.cpu_count() or 1
    rows = [("in-process", time_parallel_envs(policy, 0, args.steps))]
    for workers in sorted({cores, 2 * cores}):
        rows.append((f"ParallelEnvs(workers={workers})",
                     time_parallel_envs(policy, workers, args.steps)))
    rows.append((f"AsyncVectorEnv ({NUM_ENVS} processes)",
                 time_async_vector_env(policy, args.steps)))
    print(f"| collection, {NUM_ENVS} envs, {cores} cores | env-steps/s |")
    print("|---|---|")
    for name, rate in rows:
        print(f"| {name} | {rate:.0f} |")


if __name__ == "__main__":
    main()
