"""bridgecraft: design and build bridges with no blueprint."""

import os

# Offscreen rendering must pick its GL backend before mujoco is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

from bridgecraft.registration import ENV_ID, register_envs  # noqa: E402

register_envs()

# The one copy of the version: pyproject.toml reads it from here (a literal, so the build
# reads it without importing the package); CHANGELOG.md says what each version changed.
__version__ = "0.2.0"
__all__ = ["ENV_ID", "__version__"]
