"""Parallel experience collection and GAE.

`ParallelEnvs` runs E environments in W worker processes, each stepping its slice of the
environments in turn, while the learner batches the policy over all E. On 2 cores this beats
one process per environment (Gymnasium's AsyncVectorEnv): see docs/BENCHMARKS.md. With
`workers=0` everything runs in the calling process. `agents/distributed.py` has the same
backend with each worker a Ray actor (`make_envs` picks one).

Environment e is seeded with `seed + e` at its first reset and draws every later case from
its own generator, so the experience does not depend on the number of workers. Episodes
reset in the same step in which they end; the last observation of an episode cut by the time
limit is returned so that the learner can bootstrap from it.

A worker that dies (its process killed, its Ray actor or node lost) makes the backend raise
`RolloutWorkerLost`; `collect_recovering` then has the backend restart it, puts every
environment back as it was when the iteration began and collects the iteration again, so the
run goes on exactly as it would have without the loss.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import sys
from dataclasses import dataclass

import numpy as np
import torch

from bridgecraft.agents.memory_resets import EnvMemory, MemoryResetConfig
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.env import BridgeEnv
from bridgecraft.env.observation import object_dim, sizes_observed

# Restarts of lost workers within one iteration before the run gives up: a worker that keeps
# dying is a broken node or a bug, not bad luck.
MAX_RESTARTS = 3
MEMORY_STREAM = 0x4D454D  # "MEM": memory draws' seed stream, apart from the env's cases


class RolloutWorkerLost(RuntimeError):
    """Workers `workers` (indices of their slices) died; their environments are gone until
    the backend's `recover`."""

    def __init__(self, workers: list[int], reason: str):
        super().__init__(f"rollout worker(s) {workers} lost: {reason}")
        self.workers = workers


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

    def __init__(self, start: int, count: int, scene: SceneConfig, task: TaskConfig,
                 memory: MemoryResetConfig | None = None):
        self.start = start
        self.envs = [BridgeEnv(scene, task, observe_sizes=sizes_observed(scene, task))
                     for _ in range(count)]
        self.hard = [False] * count
        self.returns = [0.0] * count
        self.memory = memory
        self.memories: list[EnvMemory] = []  # made at reset, seeded from the run's seed
        self.from_memory = [False] * count

    def reset(self, seed: int) -> np.ndarray:
        observations = []
        for i, env in enumerate(self.envs):
            obs, info = env.reset(seed=seed + self.start + i)
            self.hard[i], self.returns[i] = info["hard"], 0.0
            observations.append(obs)
        if self.memory is not None:  # a stream of its own per env, whatever the slicing
            self.memories = [EnvMemory(self.memory, [seed, self.start + i, MEMORY_STREAM])
                             for i in range(len(self.envs))]
        return np.stack(observations)

    def _restart(self, i: int) -> np.ndarray:
        """Env i's next episode: from a stored state (memory resets) or a fresh case."""
        env = self.envs[i]
        stored = self.memories[i].draw() if self.memories else None
        self.returns[i] = 0.0
        if stored is None:
            obs, info = env.reset()
            self.hard[i], self.from_memory[i] = info["hard"], False
            return obs
        # The env's case generator and curriculum stay its own: fresh cases are drawn
        # exactly as in a run without resets.
        own = env.get_state()
        env.set_state({**stored["env"], "rng": own["rng"],
                       "hard_case_prob": own["hard_case_prob"]})
        self.hard[i], self.from_memory[i] = stored["hard"], True
        return env.current_observation()

    def remember(self, priorities: np.ndarray) -> None:
        """(S, count) priorities of this iteration's steps: each env keeps its best states."""
        for i, memory in enumerate(self.memories):
            memory.remember(priorities[:, i])

    def step(self, actions: np.ndarray):
        observations, rewards, terminated, truncated = [], [], [], []
        final_obs, episodes = {}, []
        for i, (env, action) in enumerate(zip(self.envs, actions)):
            if self.memories:  # an episode's first state is what a fresh case gives anyway
                self.memories[i].record({"env": env.get_state(), "hard": self.hard[i]}
                                        if env.step_count >= 1 else None)
            obs, reward, term, trunc, info = env.step(action)
            self.returns[i] += reward
            if term or trunc:
                episodes.append({
                    "success": info["success"], "hard": self.hard[i],
                    "return": self.returns[i], "length": env.step_count,
                    "blocks_used": info["blocks_used"], "gap": env.case.gap,
                    "from_memory": self.from_memory[i],
                    **{f"final_{k}": v for k, v in info["reward_terms"].items()}})
                if trunc and not term:
                    final_obs[self.start + i] = obs
                obs = self._restart(i)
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
        states = [{"env": env.get_state(), "hard": hard, "return": ret}
                  for env, hard, ret in zip(self.envs, self.hard, self.returns)]
        for state, memory, restarted in zip(states, self.memories, self.from_memory):
            state["memory"], state["from_memory"] = memory.get_state(), restarted
        return states

    def set_state(self, states: list) -> None:
        if self.memory is not None and not self.memories:
            # A restarted worker's (its states are set below), or a branch that turned memory
            # on: seeded from each env's saved case generator, which derives from the run's seed.
            self.memories = [EnvMemory(self.memory, [_generator_word(state["env"]["rng"]),
                                                     self.start + i, MEMORY_STREAM])
                             for i, state in enumerate(states)]
        for i, (env, state) in enumerate(zip(self.envs, states)):
            env.set_state(state["env"])
            self.hard[i], self.returns[i] = state["hard"], state["return"]
            if self.memories and "memory" in state:  # a run saved before it had memory: empty
                self.memories[i].set_state(state["memory"])
                self.from_memory[i] = state["from_memory"]

    def observe(self) -> np.ndarray:
        return np.stack([env.current_observation() for env in self.envs])


def _generator_word(rng_state: dict) -> int:
    """The 128-bit state of a saved PCG64 generator (Gymnasium's `np_random`)."""
    return int(rng_state["state"]["state"])


def _worker(connection, start, count, scene, task, memory):
    torch.set_num_threads(1)
    envs = _EnvSlice(start, count, scene, task, memory)
    while True:
        command, argument = connection.recv()
        if command == "close":
            connection.close()
            return
        try:
            connection.send((True, getattr(envs, command)(*argument)))
        except Exception as error:  # a bug, not a lost worker: the learner raises it
            connection.send((False, error))


# What a dead worker process's pipe raises, on send or on receive.
_PIPE_ERRORS = (BrokenPipeError, ConnectionResetError, EOFError)


class ParallelEnvs:
    """E environments in W slices, each stepped by one worker process (W = 0: by this one).

    A backend for other kinds of worker (`distributed.RayEnvs`) overrides `_start`, `_call`
    and `_stop`; the slicing, the merging of results and the recovery are shared."""

    def __init__(self, num_envs: int, workers: int, scene: SceneConfig | None = None,
                 task: TaskConfig | None = None, memory: MemoryResetConfig | None = None):
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if not 0 <= workers <= num_envs:
            raise ValueError(f"workers must be in [0, {num_envs}] for {num_envs} envs, "
                             f"got {workers}")
        self.scene = scene if scene is not None else SceneConfig()
        self.task = task if task is not None else TaskConfig()
        self.memory = memory  # memory resets (training only), None: every episode fresh
        self.num_envs = num_envs
        self.observation_shape = (self.scene.num_blocks + 2,
                                  object_dim(sizes_observed(self.scene, self.task)))
        self.restarts = 0  # workers restarted after a loss, over the backend's life
        self._hard_case_prob: float | None = None  # the last set: a restarted worker's too
        self._lost: set[int] = set()
        self._local: _EnvSlice | None = None
        self._workers: list = []
        if workers == 0:
            self._local = _EnvSlice(0, num_envs, self.scene, self.task, memory)
            self._slices = [(0, num_envs)]
            return
        bounds = np.linspace(0, num_envs, workers + 1).round().astype(int)
        self._slices = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        self._workers = [self._start(index) for index in range(workers)]

    # How a worker is started, called and stopped: processes and pipes here.
    def _start(self, index: int):
        start, stop = self._slices[index]
        context = multiprocessing.get_context("spawn")
        parent, child = context.Pipe()
        process = context.Process(target=_worker, daemon=True,
                                  args=(child, start, stop - start, self.scene, self.task,
                                        self.memory))
        process.start()
        child.close()
        return parent, process

    def _call(self, command: str, per_worker_args: list[tuple]) -> list:
        """Every worker's answer to `command`, in slice order; RolloutWorkerLost if any
        died, after the others have answered (their pipes stay in step)."""
        if self._local is not None:
            return [getattr(self._local, command)(*per_worker_args[0])]
        lost = set(self._lost)
        for index, ((connection, _), args) in enumerate(zip(self._workers, per_worker_args)):
            if index not in lost:
                try:
                    connection.send((command, args))
                except _PIPE_ERRORS:
                    lost.add(index)
        answers = []
        for index, (connection, _) in enumerate(self._workers):
            answer = (True, None)
            if index not in lost:
                try:
                    answer = connection.recv()
                except _PIPE_ERRORS:
                    lost.add(index)
            answers.append(answer)
        self._raise_if_lost(lost, "its process exited")
        for ok, value in answers:
            if not ok:
                raise value
        return [value for _, value in answers]

    def _stop(self, index: int) -> None:
        connection, process = self._workers[index]
        with contextlib.suppress(*_PIPE_ERRORS):  # unless the worker is gone already
            connection.send(("close", ()))
        process.join(timeout=5)
        if process.is_alive():
            process.terminate()
            process.join(timeout=5)

    # Shared by every backend.
    def _raise_if_lost(self, lost: set[int], reason: str) -> None:
        if lost:
            self._lost |= lost
            raise RolloutWorkerLost(sorted(self._lost), reason)

    def _broadcast(self, command: str, *args) -> list:
        return self._call(command, [args] * len(self._slices))

    def reset(self, seed: int) -> np.ndarray:
        return np.concatenate(self._broadcast("reset", seed))

    def observe(self) -> np.ndarray:
        return np.concatenate(self._broadcast("observe"))

    def step(self, actions: np.ndarray) -> StepResult:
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
        self._hard_case_prob = p
        # A worker lost now is found again by the next step, which recovers it with p.
        with contextlib.suppress(RolloutWorkerLost):
            self._broadcast("set_hard_case_prob", p)

    def get_state(self) -> list:
        return [state for part in self._broadcast("get_state") for state in part]

    def remember(self, priorities: np.ndarray) -> None:
        """Memory resets: (S, E) priorities of the iteration just collected."""
        self._call("remember", [(priorities[:, a:b],) for a, b in self._slices])

    def set_state(self, states: list) -> None:
        if len(states) != self.num_envs:
            raise ValueError(f"saved state holds {len(states)} envs, this run has "
                             f"{self.num_envs}")
        self._call("set_state", [(states[a:b],) for a, b in self._slices])

    def recover(self, states: list) -> None:
        """After RolloutWorkerLost: restart the lost workers, then put every environment in
        `states` (from `get_state`) under the hard-case probability set last."""
        for index in sorted(self._lost):
            with contextlib.suppress(Exception):  # what is left of it, if anything
                self._stop(index)
            self._workers[index] = self._start(index)
            self._lost.discard(index)
            self.restarts += 1
        self.set_state(states)
        if self._hard_case_prob is not None:
            self._broadcast("set_hard_case_prob", self._hard_case_prob)

    def close(self) -> None:
        for index in range(len(self._workers)):
            self._stop(index)
        self._workers = []


def make_envs(num_envs: int, workers: int, scene: SceneConfig, task: TaskConfig,
              ray_address: str | None = None,
              memory: MemoryResetConfig | None = None) -> ParallelEnvs:
    """The environments of a run: worker processes on this machine, or with `ray_address`
    (see `distributed.connect`) Ray actors on the cluster there."""
    if ray_address is None:
        return ParallelEnvs(num_envs, workers, scene, task, memory)
    from bridgecraft.agents.distributed import RayEnvs  # Ray is optional: imported on use

    return RayEnvs(num_envs, workers, scene, task, address=ray_address, memory=memory)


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


def collect_recovering(envs: ParallelEnvs, policy, obs: np.ndarray, n_steps: int,
                       gamma: float, states: list, max_restarts: int = MAX_RESTARTS):
    """`collect`, from the environments' `states` (`envs.get_state()` when `obs` was
    observed), collected again from there whenever a worker is lost.

    The states are the ones at the end of the previous collection, not a fresh read here,
    so that a worker lost during the update is recovered too; with torch's RNG taken here,
    a re-collected iteration is exactly the one a run without the loss collects. Returns
    collect's four results and the states at the end: the next call's, and what a
    checkpoint saves."""
    rng = torch.get_rng_state()
    for attempt in range(max_restarts + 1):
        try:
            if attempt:
                envs.recover(states)
                torch.set_rng_state(rng)
            return (*collect(envs, policy, obs, n_steps, gamma), envs.get_state())
        except RolloutWorkerLost as lost:
            if attempt == max_restarts:
                raise RuntimeError(
                    f"{lost}; workers were lost {max_restarts + 1} times while collecting one "
                    f"iteration, so the run stops here: --resume continues it from its last "
                    f"checkpoint") from lost
            print(f"bridgecraft: {lost}; restarting it and collecting the iteration again",
                  file=sys.stderr, flush=True)


def remember_recovering(envs: ParallelEnvs, priorities: np.ndarray, states: list,
                        max_restarts: int = MAX_RESTARTS) -> list:
    """Memory resets' `envs.remember(priorities)` after a collection whose end `states`
    (`collect_recovering`) hold the iteration's candidates: a worker lost here is restarted
    from them and asked again. Returns the states after it, what a checkpoint saves."""
    for attempt in range(max_restarts + 1):
        try:
            if attempt:
                envs.recover(states)
            envs.remember(priorities)
            return envs.get_state()
        except RolloutWorkerLost as lost:
            if attempt == max_restarts:
                raise RuntimeError(f"{lost}; workers were lost {max_restarts + 1} times while "
                                   f"storing memory states, so the run stops here: --resume "
                                   f"continues it from its last checkpoint") from lost
    raise AssertionError("unreachable")
