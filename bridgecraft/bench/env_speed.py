"""`bridgecraft bench env`: environment throughput on every core, three workloads in one run.

- oracle: replay the oracle's designs over random gaps of the task space (resets included).
- random: uniformly random in-valley actions for whole episodes, the early-training workload.
- raw physics: `mj_step` alone on the same scene holding a 7-block bridge.

One worker process per core runs each workload for the same wall-clock time; the figure is
the sum of the workers' rates.
"""

from __future__ import annotations

import multiprocessing
import os
import time

import mujoco
import numpy as np

from bridgecraft.design import oracle
from bridgecraft.env import BridgeEnv

DEFAULT_SECONDS = 8.0


def _oracle_workload(env: BridgeEnv, rng: np.random.Generator, deadline: float):
    steps = settle = 0
    while time.perf_counter() < deadline:
        env.reset(seed=int(rng.integers(2**31)), options={"hard_case_prob": 0.0})
        for instruction in oracle.design(env.case.gap, env.case.center, env.scene, env.task):
            info = env.step(env.encode(instruction))[4]
            steps += 1
            settle += info["settle_steps"]
    return steps, settle


def random_action(env: BridgeEnv, rng: np.random.Generator) -> np.ndarray:
    """Block, z and angle uniform; y uniform over the bins whose centre is in the valley."""
    left, right = env.sim.valley
    ys = env.task.y_grid.values()
    in_valley = np.flatnonzero((ys > left) & (ys < right))
    nvec = env.action_space.nvec
    return np.array([rng.integers(nvec[0]), rng.choice(in_valley), rng.integers(nvec[2]),
                     rng.integers(nvec[3])])


def _random_workload(env: BridgeEnv, rng: np.random.Generator, deadline: float):
    steps = settle = 0
    while time.perf_counter() < deadline:
        env.reset(seed=int(rng.integers(2**31)), options={"hard_case_prob": 0.0})
        truncated = False
        while not truncated:
            info = env.step(random_action(env, rng))[4]
            truncated = env.step_count >= env.task.horizon
            steps += 1
            settle += info["settle_steps"]
    return steps, settle


def _raw_physics(env: BridgeEnv, deadline: float):
    env.reset(seed=0, options={"gap": 0.40, "center": 0.0})
    for instruction in oracle.design(0.40, 0.0, env.scene, env.task):
        env.step(env.encode(instruction))
    steps, chunk = 0, 1000
    while time.perf_counter() < deadline:
        mujoco.mj_step(env.sim.model, env.sim.data, nstep=chunk)
        steps += chunk
    return steps, 0


def _worker(args):
    workload, seed, seconds, barrier = args
    env = BridgeEnv()
    rng = np.random.default_rng(seed)
    barrier.wait()
    start = time.perf_counter()
    deadline = start + seconds
    if workload == "oracle":
        steps, settle = _oracle_workload(env, rng, deadline)
    elif workload == "random":
        steps, settle = _random_workload(env, rng, deadline)
    else:
        steps, settle = _raw_physics(env, deadline)
    return steps, settle, time.perf_counter() - start


def _run_parallel(workload: str, workers: int, seconds: float) -> tuple[float, float]:
    context = multiprocessing.get_context("spawn")
    with context.Manager() as manager, context.Pool(workers) as pool:
        barrier = manager.Barrier(workers)
        results = pool.map(_worker, [(workload, seed, seconds, barrier)
                                     for seed in range(workers)])
    rate = sum(steps / elapsed for steps, _, elapsed in results)
    steps = sum(r[0] for r in results)
    mean_settle = sum(r[1] for r in results) / max(steps, 1)
    return rate, mean_settle


def run(seconds: float = DEFAULT_SECONDS, workers: int | None = None) -> dict:
    workers = workers or os.cpu_count() or 1
    oracle_rate, oracle_settle = _run_parallel("oracle", workers, seconds)
    random_rate, random_settle = _run_parallel("random", workers, seconds)
    raw_rate, _ = _run_parallel("raw", workers, seconds)
    return {
        "workers": workers,
        "seconds_per_workload": seconds,
        "oracle_env_steps_per_s": round(oracle_rate, 1),
        "oracle_mean_settle_steps": round(oracle_settle, 2),
        "random_env_steps_per_s": round(random_rate, 1),
        "random_mean_settle_steps": round(random_settle, 2),
        "raw_physics_steps_per_s": round(raw_rate, 1),
        "mujoco_version": mujoco.__version__,
    }
