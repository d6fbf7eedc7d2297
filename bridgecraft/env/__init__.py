"""The blueprint-design MDP with the Gymnasium API (numpy only, no torch)."""

from bridgecraft.env.bridge_env import BridgeEnv
from bridgecraft.env.tasks import Case, case_set, sample_case

__all__ = ["BridgeEnv", "Case", "case_set", "sample_case"]
