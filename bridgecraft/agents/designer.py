"""A trained blueprint policy as a designer (the closed-loop Designer interface)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from bridgecraft.agents.checkpoint import load_policy
from bridgecraft.env import BridgeEnv

# The trained model shipped in the repository (models/README.md says how it was trained);
# `bridgecraft design`, `build` and `demo` use it unless told otherwise.
SHIPPED_MODEL = Path(__file__).resolve().parents[2] / "models" / "ppg_shared.pt"


class PolicyDesigner:
    """Acts for the whole horizon, deterministically unless `stochastic`."""

    name = "policy"

    def __init__(self, checkpoint: str | Path, stochastic: bool = False, seed: int = 0):
        self.checkpoint = Path(checkpoint)
        self.deterministic = not stochastic
        self.seed = seed
        self.policy = None

    def start(self, env: BridgeEnv) -> None:
        grids = env.task
        if self.policy is None:
            self.policy = load_policy(self.checkpoint, grids.y_grid.count, grids.z_grid.count,
                                      grids.angle_grid.count)
        torch.manual_seed(self.seed)

    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = torch.from_numpy(observation).unsqueeze(0)
        return self.policy.act(obs, deterministic=self.deterministic)[0][0].numpy()
