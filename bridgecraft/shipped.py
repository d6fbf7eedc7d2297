"""The trained models shipped inside the package.

The repository keeps them in `models/` (with their model card, `models/README.md`); the build
installs that directory as the package `bridgecraft.models` (pyproject.toml's `package-dir`),
so a wheel carries the shipped model and an editable install reads it from the checkout.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

SHIPPED_PACKAGE = "bridgecraft.models"
DEFAULT_MODEL = "ppg_shared.pt"


def shipped_model_path(name: str = DEFAULT_MODEL) -> Path:
    """The path of the shipped model file `name` (`ppg_shared.pt`: the default policy).

    Raises FileNotFoundError, naming the file and how to get it, where the installed
    package lacks it (an install from a tree without `models/`, or a name that was never
    shipped).
    """
    try:
        # A real file in both a wheel install and an editable one (zip imports are not
        # supported: torch.load and the CLI need a path).
        candidate = Path(str(resources.files(SHIPPED_PACKAGE) / name))
    except ModuleNotFoundError:
        candidate = None
    if candidate is None or not candidate.is_file():
        where = candidate if candidate is not None else f"package {SHIPPED_PACKAGE}"
        raise FileNotFoundError(
            f"the shipped model {name} is missing ({where}): reinstall bridgecraft from a "
            f"checkout whose models/ holds it (`pip install .`, or `make` for the editable "
            f"install), or pass --checkpoint PATH to use another model")
    return candidate
