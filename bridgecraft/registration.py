"""Gymnasium registration; cheap (the environment module is imported only by gym.make)."""

import gymnasium as gym

ENV_ID = "bridgecraft/Bridge-v0"


def register_envs() -> None:
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="bridgecraft.env.bridge_env:BridgeEnv")
