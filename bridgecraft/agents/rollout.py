"""Parallel experience collection and GAE.

`ParallelEnvs` runs E environments in W worker processes, each stepping its slice of the
environments in turn, while the learner batches the policy over all E. On 2 cores this beats
one process per environment (Gymnasium's AsyncVectorEnv): see docs/BENCHMARKS.md. With
`workers=0` everything runs in the calling process.

Environment e is seeded with `seed + e` at its first reset and draws every later case from
its own generator, so the experience does not depend on the number of workers. Episodes
reset in the same step in which they end; the last observation of an episode cut by the time
limit is returned so that the learner can bootstrap from it.
"""

from __future__ import annotations

import contextlib
import multiprocessing
from dataclasses import dataclass

import numpy as np
import torch

from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.env import BridgeEnv
from bridgecraft.env.observation import OBJECT_DIM


@dataclass
class StepResult:
    obs: np.ndarray  # (E, M, D): observations to act on next (after any reset)
    rewards: np.ndarray  # (E,)
    terminated: np.ndarray  # (E,) bool
    truncated: np.ndarray  # (E,) bool
    final_obs: dict[int, np.ndarray]  # env index -> last observation of a truncated episode
    episodes: list[dict]  # statistics of the episodes that ended in this step


class _EnvSlice:
    """Environments [start, start + count) of the whole set; lives in a worker."""

    def __init__(self, start: int, count: int, scene: SceneConfig, task: TaskConfig):
        self.start = start
        self.envs = [BridgeEnv(scene, task) for _ in range(count)]
        self.hard = [False] * count
        self.returns = [0.0] * count

    def reset(self, seed: int) -> np.ndarray:
        observations = []
        for i, env in enumerate(self.envs):
            obs, info = env.reset(seed=seed + self.start + i)
            self.hard[i], self.returns[i] = info["hard"], 0.0
            observations.append(obs)
        return np.stack(observations)

    def step(self, actions: np.ndarray):
        observations, rewards, terminated, truncated = [], [], [], []
        final_obs, episodes = {}, []
        for i, (env, action) in enumerate(zip(self.envs, actions)):
            obs, reward, term, trunc, info = env.step(action)
            self.returns[i] += reward
            if term or trunc:
                episodes.append({
                    "success": info["success"], "hard": self.hard[i],
                    "return": self.returns[i], "length": env.step_count,
                    "blocks_used": info["blocks_used"], "gap": env.case.gap,
                    **{f"final_{k}": v for k, v in info["reward_terms"].items()}})
                if trunc and not term:
                    final_obs[self.start + i] = obs
                obs, reset_info = env.reset()
                self.hard[i], self.returns[i] = reset_info["hard"], 0.0
            observations.append(obs)
            rewards.append(reward)
            terminated.append(term)
            truncated.append(trunc)
        return (np.stack(observations), np.array(rewards), np.array(terminated),
                np.array(truncated), final_obs, episodes)

    def set_hard_case_prob(self, p: float) -> None:
        for env in self.envs:
            env.hard_case_prob = p

    def get_state(self) -> list:
        return [{"env": env.get_state(), "hard": hard, "return": ret}
                for env, hard, ret in zip(self.envs, self.hard, self.returns)]

    def set_state(self, states: list) -> None:
        for i, (env, state) in enumerate(zip(self.envs, states)):
            env.set_state(state["env"])
            self.hard[i], self.returns[i] = state["hard"], state["return"]

    def observe(self) -> np.ndarray:
        return np.stack([env.current_observation() for env in self.envs])


def _worker(connection, start, count, scene, task):
    torch.set_num_threads(1)
    envs = _EnvSlice(start, count, scene, task)
    while True:
        command, argument = connection.recv()
        if command == "close":
            connection.close()
            return
        connection.send(getattr(envs, command)(*argument))


class ParallelEnvs:
    def __init__(self, num_envs: int, workers: int, scene: SceneConfig | None = None,
                 task: TaskConfig | None = None):
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if not 0 <= workers <= num_envs:
            raise ValueError(f"workers must be in [0, {num_envs}] for {num_envs} envs, "
                             f"got {workers}")
        scene = scene if scene is not None else SceneConfig()
        task = task if task is not None else TaskConfig()
        self.num_envs = num_envs
        self.observation_shape = (scene.num_blocks + 2, OBJECT_DIM)
        self._local: _EnvSlice | None = None
        self._connections = []
        self._processes = []
        if workers == 0:
            self._local = _EnvSlice(0, num_envs, scene, task)
            return
        bounds = np.linspace(0, num_envs, workers + 1).round().astype(int)
        context = multiprocessing.get_context("spawn")
        for start, stop in zip(bounds[:-1], bounds[1:]):
            parent, child = context.Pipe()
            process = context.Process(target=_worker, args=(child, int(start),
                                                            int(stop - start), scene, task),
                                      daemon=True)
            process.start()
            child.close()
            self._connections.append(parent)
            self._processes.append(process)
        self._slices = list(zip(bounds[:-1], bounds[1:]))

    def _call(self, command: str, per_worker_args: list[tuple]) -> list:
        if self._local is not None:
            return [getattr(self._local, command)(*per_worker_args[0])]
        for connection, args in zip(self._connections, per_worker_args):
            connection.send((command, args))
        return [connection.recv() for connection in self._connections]

    def _broadcast(self, command: str, *args) -> list:
        count = 1 if self._local is not None else len(self._connections)
        return self._call(command, [args] * count)

    def reset(self, seed: int) -> np.ndarray:
        return np.concatenate(self._broadcast("reset", seed))

    def observe(self) -> np.ndarray:
        return np.concatenate(self._broadcast("observe"))

    def step(self, actions: np.ndarray) -> StepResult:
        if self._local is not None:
            parts = [self._local.step(actions)]
        else:
            parts = self._call("step", [(actions[a:b],) for a, b in self._slices])
        final_obs, episodes = {}, []
        for part in parts:
            final_obs.update(part[4])
            episodes.extend(part[5])
        return StepResult(np.concatenate([p[0] for p in parts]),
                          np.concatenate([p[1] for p in parts]),
                          np.concatenate([p[2] for p in parts]),
                          np.concatenate([p[3] for p in parts]), final_obs, episodes)

    def set_hard_case_prob(self, p: float) -> None:
        self._broadcast("set_hard_case_prob", p)

    def get_state(self) -> list:
        return [state for part in self._broadcast("get_state") for state in part]

    def set_state(self, states: list) -> None:
        if len(states) != self.num_envs:
            raise ValueError(f"saved state holds {len(states)} envs, this run has "
                             f"{self.num_envs}")
        if self._local is not None:
            self._local.set_state(states)
            return
        self._call("set_state", [(states[a:b],) for a, b in self._slices])

    def close(self) -> None:
        for connection in self._connections:
            with contextlib.suppress(BrokenPipeError, ConnectionResetError):
                connection.send(("close", ()))  # unless the worker is gone already
        for process in self._processes:
            process.join(timeout=5)
            if process.is_alive():
                process.terminate()
        self._connections, self._processes = [], []


@dataclass
class Rollout:
    obs: torch.Tensor  # (S, E, M, D)
    actions: torch.Tensor  # (S, E, 4)
    log_probs: torch.Tensor  # (S, E)
    values: torch.Tensor  # (S, E)
    rewards: torch.Tensor  # (S, E), time-limit bootstrap included
    dones: torch.Tensor  # (S, E) the episode ended at this step
    advantages: torch.Tensor | None = None
    returns: torch.Tensor | None = None

    def flat(self) -> dict[str, torch.Tensor]:
        steps, envs = self.rewards.shape
        fields = {"obs": self.obs, "actions": self.actions, "log_probs": self.log_probs,
                  "values": self.values, "advantages": self.advantages,
                  "returns": self.returns}
        return {k: v.reshape(steps * envs, *v.shape[2:]) for k, v in fields.items()}


def compute_gae(rewards: torch.Tensor, values: torch.Tensor, dones: torch.Tensor,
                last_values: torch.Tensor, gamma: float, lam: float):
    """Generalised advantage estimates and returns; (S, E) tensors, last_values (E,)."""
    steps = rewards.shape[0]
    advantages = torch.zeros_like(rewards)
    running = torch.zeros_like(last_values)
    for t in reversed(range(steps)):
        next_value = last_values if t == steps - 1 else values[t + 1]
        not_done = 1.0 - dones[t]
        delta = rewards[t] + gamma * next_value * not_done - values[t]
        running = delta + gamma * lam * not_done * running
        advantages[t] = running
    return advantages, advantages + values


def collect(envs: ParallelEnvs, policy, obs: np.ndarray, n_steps: int, gamma: float):
    """Run the policy for n_steps in every env.

    Returns (rollout without advantages, next observations, ended episodes' statistics,
    value of the next observations)."""
    shape = (n_steps, envs.num_envs)
    buffers = {
        "obs": torch.zeros(*shape, *envs.observation_shape),
        "actions": torch.zeros(*shape, 4, dtype=torch.long),
        "log_probs": torch.zeros(shape), "values": torch.zeros(shape),
        "rewards": torch.zeros(shape), "dones": torch.zeros(shape),
    }
    episodes = []
    for t in range(n_steps):
        obs_tensor = torch.from_numpy(obs)
        actions, log_probs, values = policy.act(obs_tensor)
        result = envs.step(actions.numpy())
        rewards = torch.from_numpy(result.rewards).float()
        if result.final_obs:  # bootstrap episodes cut by the time limit
            index = sorted(result.final_obs)
            with torch.no_grad():
                final_values = policy.value(torch.from_numpy(
                    np.stack([result.final_obs[i] for i in index])))
            rewards[index] += gamma * final_values
        buffers["obs"][t] = obs_tensor
        buffers["actions"][t] = actions
        buffers["log_probs"][t] = log_probs
        buffers["values"][t] = values
        buffers["rewards"][t] = rewards
        buffers["dones"][t] = torch.from_numpy(result.terminated | result.truncated).float()
        episodes.extend(result.episodes)
        obs = result.obs
    with torch.no_grad():
        last_values = policy.value(torch.from_numpy(obs))
    return Rollout(**buffers), obs, episodes, last_values
