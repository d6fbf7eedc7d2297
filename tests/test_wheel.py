"""The package as a wheel installs it: with its shipped model, importable from anywhere.

The wheel is built without build isolation and installed with --no-deps into a temporary
directory put first on PYTHONPATH; its dependencies (torch, mujoco, ...) come from the
current virtual environment, so nothing is downloaded.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# What a source distribution of the project holds: enough to build the wheel.
SOURCES = ("pyproject.toml", "README.md", "LICENSE", "bridgecraft", "models")


def _listed_packages() -> set[str]:
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    config = tomllib.loads((REPO / "pyproject.toml").read_text())
    return set(config["tool"]["setuptools"]["packages"])


def test_every_package_is_listed_for_the_wheel():
    """pyproject.toml lists the packages by hand (it maps models/ to bridgecraft.models): a
    new package left out of the list would be missing from every wheel."""
    found = {".".join(init.parent.relative_to(REPO).parts)
             for init in (REPO / "bridgecraft").rglob("__init__.py")}
    missing = found - _listed_packages()
    assert not missing, f"add {sorted(missing)} to [tool.setuptools] packages in pyproject.toml"


def test_a_missing_shipped_model_is_named_with_the_way_to_get_it():
    from bridgecraft.shipped import shipped_model_path

    assert shipped_model_path().is_file()  # this checkout's, through the editable install
    with pytest.raises(FileNotFoundError, match=r"no_such_model\.pt.*--checkpoint"):
        shipped_model_path("no_such_model.pt")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    """A non-editable install of the working tree; the environment that imports it first."""
    root = tmp_path_factory.mktemp("wheel")
    source = root / "source"  # built from a copy: the build leaves build/ and egg-info behind
    source.mkdir()
    for name in SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, source / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        else:
            shutil.copy2(REPO / name, source / name)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input", "-q"]
    subprocess.run([*pip, "wheel", "--no-deps", "--no-build-isolation", "--no-index",
                    "-w", str(root / "dist"), str(source)], check=True)
    wheel = next((root / "dist").glob("bridgecraft-*.whl"))
    site = root / "site"
    subprocess.run([*pip, "install", "--no-deps", "--no-index", "--target", str(site),
                    str(wheel)], check=True)
    env = {**os.environ, "PYTHONPATH": str(site), "MUJOCO_GL": "egl"}
    work = root / "elsewhere"  # not the repository: nothing resolves against the checkout
    work.mkdir()
    return {"site": site, "env": env, "cwd": work}


def _python(installed: dict, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], env=installed["env"], cwd=installed["cwd"],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_the_installed_copy_carries_the_shipped_model(installed):
    done = _python(installed, "-c",
                   "import json, bridgecraft\n"
                   "from bridgecraft.shipped import shipped_model_path\n"
                   "print(json.dumps({'package': bridgecraft.__file__,\n"
                   "                  'model': str(shipped_model_path()),\n"
                   "                  'version': bridgecraft.__version__}))")
    assert done.returncode == 0, done.stderr
    found = json.loads(done.stdout)
    site = installed["site"].resolve()
    assert Path(found["package"]).resolve().is_relative_to(site)
    model = Path(found["model"]).resolve()
    assert model == site / "bridgecraft" / "models" / "ppg_shared.pt"
    assert model.read_bytes() == (REPO / "models" / "ppg_shared.pt").read_bytes()
    # The wheel's metadata took its version from the package (pyproject.toml's dynamic one).
    assert (site / f"bridgecraft-{found['version']}.dist-info").is_dir()


@pytest.mark.slow
def test_the_installed_cli_designs_with_the_shipped_model(installed):
    done = _python(installed, "-c",
                   "import sys, bridgecraft\n"
                   "print('imported from', bridgecraft.__file__, file=sys.stderr)\n"
                   "from bridgecraft.cli import main\n"
                   "sys.exit(main(['design', '--width', '0.22', '--json']))")
    assert done.returncode == 0, done.stderr
    marker = next(line for line in done.stderr.splitlines() if line.startswith("imported from"))
    imported_from = Path(marker.removeprefix("imported from ")).resolve()
    assert imported_from.is_relative_to(installed["site"].resolve())
    outcome = json.loads(done.stdout)
    assert outcome["designer"] == "policy" and outcome["success"]
