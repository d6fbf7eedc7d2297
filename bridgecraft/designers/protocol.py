"""The closed-loop interface every designer offers to the design episode."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from bridgecraft.env import BridgeEnv


class Designer(Protocol):
    """Closed-loop interface: `start` for a new case, then `act` until it returns None."""

    name: str

    def start(self, env: BridgeEnv) -> None: ...

    def act(self, observation: np.ndarray) -> np.ndarray | None: ...
