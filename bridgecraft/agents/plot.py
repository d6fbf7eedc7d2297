"""Learning curves from run directories vs env steps. Two sets of figures: the paper's
(deterministic success on the fixed hard cases where the run evaluated them, training
success on hard cases, episode return) and the design-quality ones (success, flat success,
minimal material and robust rate of the periodic evaluations, with the curriculum's p).

Runs with the same configuration apart from the seed form one curve: the mean over seeds,
with a band of one standard deviation, on a common grid of env steps (each run's training
curves are smoothed with a moving average over `smooth` iterations; evaluations are used
as they are; both are interpolated onto the grid).
"""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from dataclasses import asdict
from pathlib import Path

import numpy as np

from bridgecraft.agents.train_config import describe_stages
from bridgecraft.config import TaskConfig

# column, title, smoothed, a rate in [0, 1]
CURVES = (("eval_hard_success", "success on the 100 hard cases (deterministic)", False, True),
          ("hard_success_rate", "training success on hard cases (sampled)", True, True),
          ("episode_success", "training success, all episodes (sampled)", True, True),
          ("episode_return", "mean training episode return", True, False))
# The periodic evaluation's figures of issue 47 (on the run's eval split: val for new runs).
QUALITY_CURVES = (
    ("eval_hard_success", "success on the hard eval cases (deterministic)", False, True),
    ("eval_flat_success_rate", "flat success (deck variation < d), hard eval cases", False,
     True),
    ("eval_sealed_success_rate", "sealed success (no crack over 2 mm), hard eval cases",
     False, True),
    ("eval_minimal_material_rate", "solved with no more blocks than the oracle", False, True),
    ("eval_robust_rate", "robust rate (margin check), hard eval cases", False, True),
    ("episode_success", "training success, all episodes (sampled)", True, True),
    ("hard_case_prob", "curriculum: hard-case probability p", False, True))
FIGURE_SETS = {"paper": CURVES, "design-quality": QUALITY_CURVES}
PANEL_COLUMNS = 2


def run_label(run_dir: Path) -> str:
    """The run's configuration apart from its seed: runs with one label are one curve."""
    config = json.loads((run_dir / "config.json").read_text())
    label = f"{config['algo'].upper()} {config['arch']}"
    if config.get("autoregressive"):
        label += " AR"
    if not config.get("curriculum", True):
        label += " w/o CL"
    if config.get("length_scale", 1.0) != 1.0:
        label += f" lengths x{config['length_scale']:g}"
    defaults = asdict(TaskConfig())
    task = {k: v for k, v in sorted(config.get("task", {}).items())
            if k not in defaults or _as_listed(defaults[k]) != _as_listed(v)}
    if task:
        label += " " + " ".join(f"{k}={_as_listed(v)}" for k, v in task.items())
    if config.get("memory_reset_prob"):
        label += f" memory {config['memory_reset_prob']:g}"
    return label + describe_stages(config.get("stages", []))


def _as_listed(value) -> str:
    """A config value as a label shows it: numbers in %g, sequences as lists of them."""
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_as_listed(v) for v in value) + "]"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{value:g}"
    return str(value)


def read_progress(run_dir: Path) -> dict[str, np.ndarray]:
    path = run_dir / "progress.csv"
    if not path.is_file():
        raise ValueError(f"{run_dir} is not a run directory (no progress.csv)")
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    if not rows:
        raise ValueError(f"{path} has no rows yet")

    def column(name):
        return np.array([float(r[name]) if r.get(name) not in (None, "") else np.nan
                         for r in rows])

    return {"env_steps": column("env_steps"),
            **{key: column(key) for curves in FIGURE_SETS.values() for key, *_ in curves}}


def _smooth(values: np.ndarray, window: int) -> np.ndarray:
    out = np.empty_like(values)
    for i in range(len(values)):
        chunk = values[max(0, i - window + 1): i + 1]
        chunk = chunk[~np.isnan(chunk)]
        out[i] = chunk.mean() if len(chunk) else np.nan
    return out


def plot_runs(run_dirs: list[Path], out: Path, smooth: int = 5,
              figures: str = "paper") -> Path:
    """One panel per curve of the figure set `figures` (FIGURE_SETS); a run without a
    column (older runs lack the design-quality ones) is left out of that panel."""
    if figures not in FIGURE_SETS:
        raise ValueError(f"figures must be one of {sorted(FIGURE_SETS)}, got {figures!r}")
    curves = FIGURE_SETS[figures]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[dict]] = defaultdict(list)
    for run_dir in run_dirs:
        groups[run_label(run_dir)].append(read_progress(run_dir))
    rows = -(-len(curves) // PANEL_COLUMNS)
    figure, axes = plt.subplots(rows, PANEL_COLUMNS, figsize=(6 * PANEL_COLUMNS, 4 * rows))
    axes = axes.ravel()
    # One colour per curve in every panel, and one legend for the figure: a panel may lack
    # a curve whose run did not record that column.
    colors = {label: f"C{i}" for i, label in enumerate(sorted(groups))}
    last_step = max(float(np.nanmax(r["env_steps"])) for runs in groups.values() for r in runs)
    for axis, (key, title, smoothed, rate) in zip(axes, curves):
        for label, runs in sorted(groups.items()):
            # Each run's points where the column has values (evaluations are periodic).
            series = [(r["env_steps"][~np.isnan(r[key])],
                       (_smooth(r[key], smooth) if smoothed else r[key])[~np.isnan(r[key])])
                      for r in runs]
            series = [(x, y) for x, y in series if len(x)]
            if not series:
                continue
            end = min(x[-1] for x, _ in series)
            grid = np.linspace(min(x[0] for x, _ in series), end, 200)
            stacked = np.stack([np.interp(grid, x, y) for x, y in series])
            mean, std = np.nanmean(stacked, axis=0), np.nanstd(stacked, axis=0)
            axis.plot(grid, mean, color=colors[label])
            axis.fill_between(grid, mean - std, mean + std, color=colors[label], alpha=0.2)
        axis.set_xlim(0, last_step)
        axis.set_xlabel("env steps")
        axis.set_title(title)
        axis.grid(alpha=0.3)
        if rate:
            axis.set_ylim(-0.02, 1.02)
    for axis in axes[len(curves):]:
        axis.set_visible(False)
    handles = [plt.Line2D([], [], color=colors[label],
                          label=f"{label} ({len(runs)} seed{'s' * (len(runs) > 1)})")
               for label, runs in sorted(groups.items())]
    legend_height = 0.02 + 0.035 * len(handles) / rows
    figure.legend(handles=handles, loc="lower center", frameon=False)
    figure.tight_layout(rect=(0, legend_height, 1, 1))
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=120)
    plt.close(figure)
    return out
