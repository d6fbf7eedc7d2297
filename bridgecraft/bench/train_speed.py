"""`bridgecraft bench train`: learner throughput for the default configuration, one run.

- collect_env_steps_per_s: rollouts of the (untrained) policy in every environment, policy
  inference included, with the default 32 environments over one worker per core.
- update_samples_per_s: sample-epochs per second of the optimiser (the PPG policy phase and
  auxiliary phase together) on that rollout, at the default minibatch size.
- train_env_steps_per_s: end to end, one full default iteration (32 x 1024 env-steps,
  collection, GAE, PPG update) through `bridgecraft.agents.train.train`.
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import replace

import torch

from bridgecraft.agents.ppg import PPG
from bridgecraft.agents.rollout import ParallelEnvs, collect, compute_gae
from bridgecraft.agents.train import make_policy, train
from bridgecraft.agents.train_config import TrainConfig

COLLECT_STEPS = 128  # per environment


def run(end_to_end: bool = True) -> dict:
    config = TrainConfig()
    workers = min(os.cpu_count() or 1, config.num_envs)
    torch.manual_seed(0)
    policy = make_policy(config)
    envs = ParallelEnvs(config.num_envs, workers)
    try:
        obs = envs.reset(0)
        torch.set_num_threads(1)
        start = time.perf_counter()
        rollout, obs, _, last_values = collect(envs, policy, obs, COLLECT_STEPS, config.gamma)
        collect_rate = COLLECT_STEPS * config.num_envs / (time.perf_counter() - start)
    finally:
        envs.close()
    rollout.advantages, rollout.returns = compute_gae(
        rollout.rewards, rollout.values, rollout.dones, last_values, config.gamma,
        config.gae_lambda)
    minibatch = config.batch_size // config.n_minibatches
    short = replace(config, n_steps=COLLECT_STEPS,
                    n_minibatches=COLLECT_STEPS * config.num_envs // minibatch)
    torch.set_num_threads(os.cpu_count() or 1)
    algorithm = PPG(short, policy)
    start = time.perf_counter()
    stats = algorithm.update(rollout)
    update_rate = ((stats["samples_trained"] + stats["aux_samples_trained"])
                   / (time.perf_counter() - start))
    figures = {"workers": workers, "num_envs": config.num_envs, "minibatch_size": minibatch,
               "collect_env_steps_per_s": round(collect_rate, 1),
               "update_samples_per_s": round(update_rate, 1)}
    if end_to_end:
        with tempfile.TemporaryDirectory() as run_dir:
            start = time.perf_counter()
            train(config, run_dir, progress=False, max_iterations=1)
            figures["train_env_steps_per_s"] = round(
                config.batch_size / (time.perf_counter() - start), 1)
    figures["torch_version"] = torch.__version__
    return figures
