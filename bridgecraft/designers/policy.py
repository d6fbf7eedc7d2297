"""A trained blueprint policy as a designer (imports torch: import this module only where a
policy is used)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from bridgecraft.agents.checkpoint import file_sees_sizes, load_policy
from bridgecraft.agents.policy import sees_sizes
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
        return (sees_sizes(self.policy) if self.policy is not None
                else file_sees_sizes(self.checkpoint))

    def start(self, env: BridgeEnv) -> None:
        grids = env.task
        if self.policy is None:
            self.policy = load_policy(self.checkpoint, grids.y_grid.count, grids.z_grid.count,
                                      grids.angle_grid.count)
        if sees_sizes(self.policy) != env.observe_sizes:  # run_design makes them agree
            has = {True: "have", False: "lack"}
            raise ValueError(f"{self.checkpoint}: its tokens {has[sees_sizes(self.policy)]} "
                             f"block lengths and the env's {has[env.observe_sizes]} them")
        torch.manual_seed(self.seed)

    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = torch.from_numpy(observation).unsqueeze(0)
        return self.policy.act(obs, deterministic=self.deterministic)[0][0].numpy()
