"""Layers only look down: every import in the package, function-local ones included, goes to
its own layer or one below (issue 46).

From the bottom: the plain modules every layer shares, sim, design, env, then agents and
robot side by side (neither imports the other), bench, and the composition layer (designers,
then the commands built on them), with the CLI on top. A module marked `__deprecated_for__`
(a shim kept for one release) may also import the module it names, but only inside a function,
so that importing the shim does not import the layer above.
"""

from __future__ import annotations

import ast
import importlib
from dataclasses import dataclass
from pathlib import Path

import pytest

import bridgecraft

# The package imported, so that PYTHONPATH can point the check at another checkout.
PACKAGE_ROOT = Path(bridgecraft.__file__).resolve().parent

# Top-level module or subpackage of the package -> (rank, layer). An import may go to a lower
# rank or to its own layer; layers of equal rank are siblings that must not import each other.
LAYERS = {
    # Plain data and machinery every layer may use: `blueprint` is the interface between
    # designing and constructing; `registration` names the env by a string that only
    # gym.make resolves (no import), so the package's `__init__` can register it cheaply;
    # `shipped` only locates the package's model files.
    "__init__": (0, "base"), "config": (0, "base"), "blueprint": (0, "base"),
    "registration": (0, "base"), "shipped": (0, "base"), "models": (0, "base"),
    "deprecation": (0, "base"),
    "sim": (1, "sim"),
    "design": (2, "design"),  # the oracle, structure and placement checks replay in the sim
    "env": (3, "env"),
    "agents": (4, "agents"), "robot": (4, "robot"),
    "bench": (5, "bench"),  # measures env and agents; the bench command runs it
    "designers": (6, "designers"),  # the composition layer: designers, episode, choice
    "commands": (7, "commands"),  # what each CLI command does, on top of the designers
    "cli": (8, "cli"),
}
SHIM_MARKER = "__deprecated_for__"


@dataclass(frozen=True)
class Import:
    target: str  # the dotted module imported
    line: int
    local: bool  # inside a function: runs only when it is called
    fallback: bool  # in an `except ImportError:` handler: for other versions of the package


def layer_violations(root: Path, layers: dict = LAYERS) -> list[str]:
    """Every import in the package at `root` (a directory holding `__init__.py`; its name is
    the package's) that goes up a layer or to a sibling layer, as "module:line imports
    target (layer -> layer)"; also modules that `layers` does not place."""
    package = root.name
    problems = []
    for path in sorted(root.rglob("*.py")):
        module = _module_name(root, path)
        own = _layer_of(module, package, layers)
        if own is None:
            problems.append(f"{module} is in no layer: add it to the layer map")
            continue
        tree = ast.parse(path.read_text(), filename=str(path))
        shim_target = _shim_target(tree)
        for each in _imports(tree, module, path.name == "__init__.py", root):
            theirs = _layer_of(each.target, package, layers)
            if theirs is None or not _looks_up(own, theirs):
                continue
            lazy_shim_import = (shim_target is not None and each.local
                                and _is_within(each.target, shim_target))
            if not lazy_shim_import:
                problems.append(f"{module}:{each.line} imports {each.target} "
                                f"({own[1]} -> {theirs[1]})")
    return problems


def _module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _layer_of(module: str, package: str, layers: dict) -> tuple[int, str] | None:
    """The layer of a module of the package (None for a module outside it, or unplaced)."""
    parts = module.split(".")
    if parts[0] != package:
        return None
    return layers.get(parts[1] if len(parts) > 1 else "__init__")


def _looks_up(own: tuple[int, str], theirs: tuple[int, str]) -> bool:
    return theirs[0] > own[0] or (theirs[0] == own[0] and theirs[1] != own[1])


def _is_within(module: str, parent: str) -> bool:
    return module == parent or module.startswith(parent + ".")


def _shim_target(tree: ast.Module) -> str | None:
    for node in tree.body:
        if (isinstance(node, ast.Assign) and len(node.targets) == 1
                and isinstance(node.targets[0], ast.Name) and node.targets[0].id == SHIM_MARKER
                and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)):
            return node.value.value
    return None


def _imports(tree: ast.Module, module: str, is_package: bool, root: Path) -> list[Import]:
    """The modules `module` imports: import statements anywhere in it (absolute and
    relative; `from p import m` counts as p.m where m is a module of the package) and
    importlib.import_module / __import__ calls with a literal name."""
    found = []

    def visit(node: ast.AST, local: bool, fallback: bool) -> None:
        local = local or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        fallback = fallback or (isinstance(node, ast.ExceptHandler) and node.type is not None
                                and "ImportError" in ast.unparse(node.type))
        if isinstance(node, ast.Import):
            found.extend(Import(alias.name, node.lineno, local, fallback)
                         for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(node.module, node.level, module, is_package)
            for alias in node.names:
                candidate = f"{base}.{alias.name}"
                found.append(Import(candidate if _is_module(candidate, root) else base,
                                    node.lineno, local, fallback))
        elif isinstance(node, ast.Call) and _literal_import(node) is not None:
            found.append(Import(_literal_import(node), node.lineno, local, fallback))
        for child in ast.iter_child_nodes(node):
            visit(child, local, fallback)

    visit(tree, False, False)
    return found


def _absolute(name: str | None, level: int, module: str, is_package: bool) -> str:
    if level == 0:
        return name or ""
    parts = module.split(".")
    base = parts if is_package else parts[:-1]  # a package's own name is its package
    base = base[:len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _is_module(dotted: str, root: Path) -> bool:
    relative = Path(*dotted.split(".")[1:]) if "." in dotted else Path()
    return (root / relative).with_suffix(".py").is_file() or (root / relative / "__init__.py"
                                                              ).is_file()


def _literal_import(call: ast.Call) -> str | None:
    function = call.func
    name = (function.attr if isinstance(function, ast.Attribute)
            else function.id if isinstance(function, ast.Name) else None)
    if name not in ("import_module", "__import__") or not call.args:
        return None
    first = call.args[0]
    return first.value if isinstance(first, ast.Constant) and isinstance(first.value, str) else None


def test_no_module_of_bridgecraft_imports_upwards():
    problems = layer_violations(PACKAGE_ROOT)
    assert not problems, "imports against the layer order:\n" + "\n".join(problems)


def _fake_package(root: Path, files: dict[str, str]) -> Path:
    package = root / "bridgecraft"
    for name, text in {"__init__.py": "", "config.py": "", **files}.items():
        path = package / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    for directory in [p for p in package.rglob("*") if p.is_dir()]:
        (directory / "__init__.py").touch()
    return package


def test_the_check_fails_on_upward_and_sibling_imports(tmp_path):
    package = _fake_package(tmp_path, {
        "sim/physics.py": "from bridgecraft.config import X\n"
                          "def f():\n    from bridgecraft.env import bridge_env\n",
        "env/bridge_env.py": "import bridgecraft.sim.physics\n",
        "agents/policy.py": "from ..robot import arm\n",
        "robot/arm.py": "import importlib\nimportlib.import_module('bridgecraft.cli')\n",
        "cli.py": "from bridgecraft.agents import policy\n",
        "extra.py": "",
    })
    assert layer_violations(package) == [
        "bridgecraft.agents.policy:1 imports bridgecraft.robot.arm (agents -> robot)",
        "bridgecraft.extra is in no layer: add it to the layer map",
        "bridgecraft.robot.arm:2 imports bridgecraft.cli (robot -> cli)",
        "bridgecraft.sim.physics:3 imports bridgecraft.env.bridge_env (sim -> env)",
    ]


def test_a_shim_may_import_its_new_home_only_lazily(tmp_path):
    shim = ('__deprecated_for__ = "bridgecraft.designers"\n'
            "def __getattr__(name):\n    import bridgecraft.designers as new\n"
            "    return getattr(new, name)\n")
    package = _fake_package(tmp_path, {
        "designers/episode.py": "", "commands/run.py": "",
        "design/episode.py": shim,
        "design/eager.py": '__deprecated_for__ = "bridgecraft.designers"\n'
                           "import bridgecraft.designers\n",
        "design/other.py": shim.replace("import bridgecraft.designers as new",
                                        "from bridgecraft.commands import run as new"),
    })
    assert layer_violations(package) == [
        "bridgecraft.design.eager:2 imports bridgecraft.designers (design -> designers)",
        "bridgecraft.design.other:3 imports bridgecraft.commands.run (design -> commands)",
    ]


@pytest.mark.parametrize("old, name, new", [
    ("bridgecraft.design.episode", "run_design", "bridgecraft.designers"),
    ("bridgecraft.design.episode", "OracleDesigner", "bridgecraft.designers"),
    ("bridgecraft.robot.design_choice", "choose_design", "bridgecraft.designers.choice"),
    ("bridgecraft.agents.designer", "PolicyDesigner", "bridgecraft.designers.policy"),
])
def test_the_old_paths_warn_and_give_the_new_objects(old, name, new):
    with pytest.warns(DeprecationWarning, match=new.replace(".", r"\.")):
        moved = getattr(importlib.import_module(old), name)
    assert moved is getattr(importlib.import_module(new), name)


def test_nothing_but_the_shims_uses_an_old_path():
    """The package, the benchmarks and the scripts import the new paths (a fallback for an
    older version of the package aside)."""
    repo = PACKAGE_ROOT.parent
    old = ("bridgecraft.design.episode", "bridgecraft.robot.design_choice",
           "bridgecraft.agents.designer", "bridgecraft.robot.margins",
           "bridgecraft.robot.tolerance", "bridgecraft.robot.executor")
    users = []
    for folder in ("bridgecraft", "benchmarks", "scripts"):
        for path in sorted((repo / folder).rglob("*.py")):
            module = _module_name(PACKAGE_ROOT, path) if folder == "bridgecraft" else path.stem
            if module in old:
                continue
            for each in _imports(ast.parse(path.read_text()), module,
                                 path.name == "__init__.py", PACKAGE_ROOT):
                if not each.fallback and any(_is_within(each.target, name) for name in old):
                    users.append(f"{path.relative_to(repo)}:{each.line} imports {each.target}")
    assert not users, "\n".join(sorted(set(users)))
