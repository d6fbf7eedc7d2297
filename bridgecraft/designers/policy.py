"""A trained blueprint policy as a designer (imports torch: import this module only where a
policy is used)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from bridgecraft.agents.checkpoint import load_policy
from bridgecraft.agents.policy import BlueprintPolicy, sees_sizes
from bridgecraft.config import TaskConfig
from bridgecraft.env import BridgeEnv
from bridgecraft.shipped import shipped_model_path


class PolicyDesigner:
    """Acts for the whole horizon, deterministically unless `stochastic`. Without a
    `checkpoint`, the shipped model (models/README.md says how it was trained): the default of
    `bridgecraft design`, `build`, `demo` and `evaluate`."""

    name = "policy"

    def __init__(self, checkpoint: str | Path | None = None, stochastic: bool = False,
                 seed: int = 0):
        self.checkpoint = Path(checkpoint) if checkpoint is not None else shipped_model_path()
        self.deterministic = not stochastic
        self.seed = seed
        self.policy = None

    @property
    def observes_sizes(self) -> bool:
        """Whether the episode's env must show block lengths: the policy's tokens have them
        (a model trained on blocks of several lengths, `bridgecraft.env.sized`)."""
        return sees_sizes(self._loaded(None))

    def _loaded(self, task) -> BlueprintPolicy:
        if self.policy is None:
            task = task if task is not None else TaskConfig()
            self.policy = load_policy(self.checkpoint, task.y_grid.count, task.z_grid.count,
                                      task.angle_grid.count)
        return self.policy

    def start(self, env: BridgeEnv) -> None:
        policy = self._loaded(env.task)
        if sees_sizes(policy) != env.observe_sizes:  # run_design makes them agree
            has = "have" if sees_sizes(policy) else "lack"
            raise ValueError(f"{self.checkpoint}: its tokens {has} block lengths, the env's "
                             f"do not (observe_sizes={env.observe_sizes})")
        torch.manual_seed(self.seed)

    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = torch.from_numpy(observation).unsqueeze(0)
        return self.policy.act(obs, deterministic=self.deterministic)[0][0].numpy()
