"""Learning curves from run directories vs env steps: deterministic success on the fixed
hard cases (where the run evaluated them), training success on hard cases, episode return.

Runs with the same configuration apart from the seed form one curve: the mean over seeds,
with a band of one standard deviation, on a common grid of env steps (each run's training
curves are smoothed with a moving average over `smooth` iterations; evaluations are used
as they are; both are interpolated onto the grid).
"""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

# column, title, smoothed, a rate in [0, 1]
CURVES = (("eval_hard_success", "success on the 100 hard cases (deterministic)", False, True),
          ("hard_success_rate", "training success on hard cases (sampled)", True, True),
          ("episode_success", "training success, all episodes (sampled)", True, True),
          ("episode_return", "mean training episode return", True, False))
PANEL_COLUMNS = 2


def run_label(run_dir: Path) -> str:
    config = json.loads((run_dir / "config.json").read_text())
    label = f"{config['algo'].upper()} {config['arch']}"
    if config.get("autoregressive"):
        label += " AR"
    if not config.get("curriculum", True):
        label += " w/o CL"
    if config.get("length_scale", 1.0) != 1.0:
        label += f" lengths x{config['length_scale']:g}"
    return label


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

    return {"env_steps": column("env_steps"), **{key: column(key) for key, *_ in CURVES}}


def _smooth(values: np.ndarray, window: int) -> np.ndarray:
    out = np.empty_like(values)
    for i in range(len(values)):
        chunk = values[max(0, i - window + 1): i + 1]
        chunk = chunk[~np.isnan(chunk)]
        out[i] = chunk.mean() if len(chunk) else np.nan
    return out


def plot_runs(run_dirs: list[Path], out: Path, smooth: int = 5) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[dict]] = defaultdict(list)
    for run_dir in run_dirs:
        groups[run_label(run_dir)].append(read_progress(run_dir))
    rows = -(-len(CURVES) // PANEL_COLUMNS)
    figure, axes = plt.subplots(rows, PANEL_COLUMNS, figsize=(6 * PANEL_COLUMNS, 4 * rows))
    axes = axes.ravel()
    for axis, (key, title, smoothed, rate) in zip(axes, CURVES):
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
            curves = np.stack([np.interp(grid, x, y) for x, y in series])
            mean, std = np.nanmean(curves, axis=0), np.nanstd(curves, axis=0)
            axis.plot(grid, mean, label=f"{label} ({len(series)} seed"
                                        f"{'s' * (len(series) > 1)})")
            axis.fill_between(grid, mean - std, mean + std, alpha=0.2)
        axis.set_xlabel("env steps")
        axis.set_title(title)
        axis.grid(alpha=0.3)
        if rate:
            axis.set_ylim(-0.02, 1.02)
    axes[1].legend()
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=120)
    plt.close(figure)
    return out
