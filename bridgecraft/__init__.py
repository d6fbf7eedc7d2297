"""bridgecraft: design and build bridges with no blueprint."""

import os

# Offscreen rendering must pick its GL backend before mujoco is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

from bridgecraft.registration import ENV_ID, register_envs  # noqa: E402

register_envs()

__version__ = "0.1.0"
__all__ = ["ENV_ID", "__version__"]
