"""The learning agents (torch): attention blueprint policy, PPO, PPG, curriculum."""
