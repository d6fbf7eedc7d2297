"""The paper's ablation (Table I): five variants over seeds, at one budget, one table.

`run_ablation` trains every (variant, seed) in its own run directory under `out`, in the
order the compute should go (all seeds of PPG shared, then one seed of every other variant,
then their remaining seeds), resuming any run that was interrupted and skipping any that
has finished. `write_report` evaluates whatever exists (a finished run's final policy, or an
unfinished run's latest checkpoint, flagged with the steps it reached) deterministically on
the 100 hard cases and writes `table.md`, `table.json` and `curves.png`. The mean and the
curves are of the finished runs; an unfinished run is listed beside them.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from bridgecraft.agents import checkpoint as ckpt
from bridgecraft.agents.evaluate import evaluate
from bridgecraft.agents.plot import plot_runs
from bridgecraft.agents.train import CHECKPOINT, MODEL, train
from bridgecraft.agents.train_config import TrainConfig
from bridgecraft.env.tasks import EVAL_EPISODES

# name: (TrainConfig fields, the paper's Table I mean and std over its 3 seeds at 2e7 steps)
VARIANTS: dict[str, tuple[dict, tuple[float, float]]] = {
    "ppg_shared": ({"algo": "ppg", "arch": "shared"}, (0.803, 0.091)),
    "ppo_shared": ({"algo": "ppo", "arch": "shared"}, (0.747, 0.067)),
    "ppg_dual": ({"algo": "ppg", "arch": "dual"}, (0.803, 0.184)),
    "ppo_dual": ({"algo": "ppo", "arch": "dual"}, (0.067, 0.050)),
    "ppg_shared_no_cl": ({"algo": "ppg", "arch": "shared", "curriculum": False},
                         (0.430, 0.220)),
}


def schedule(variants: list[str], seeds: list[int]) -> list[tuple[str, int]]:
    """The first variant on every seed, then every other on the first seed, then the rest."""
    first, rest = variants[0], variants[1:]
    return ([(first, s) for s in seeds] + [(v, seeds[0]) for v in rest]
            + [(v, s) for s in seeds[1:] for v in rest])


def run_dir(out: Path, variant: str, seed: int) -> Path:
    return Path(out) / f"{variant}_s{seed}"


def check_variants(variants: list[str]) -> None:
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        raise ValueError(f"unknown variant(s) {unknown}; valid: {list(VARIANTS)}")
    if not variants:
        raise ValueError(f"no variants given; valid: {list(VARIANTS)}")


def run_ablation(base: TrainConfig, out: Path, variants: list[str], seeds: list[int],
                 progress: bool = True) -> None:
    check_variants(variants)
    for variant, seed in schedule(variants, seeds):
        directory = run_dir(out, variant, seed)
        if (directory / MODEL).is_file():
            continue  # finished
        if (directory / CHECKPOINT).is_file():
            train(None, directory, resume=True, progress=progress)
        else:
            config = replace(base, seed=seed, **VARIANTS[variant][0])
            train(config, directory, progress=progress)


def _run_figures(directory: Path, episodes: int) -> dict:
    path = directory / (MODEL if (directory / MODEL).is_file() else CHECKPOINT)
    payload = ckpt.load(path)
    policy, scene, task = ckpt.policy_and_tasks(payload, path)
    figures = evaluate(policy, scene, task, cases="hard", episodes=episodes,
                       margins=False)  # Table I is the paper's comparison: success alone
    facts = ckpt.run_facts(payload)
    return {"run": directory.name, "finished": ckpt.run_finished(facts),
            "env_steps": facts["env_steps"],
            "budget": facts["train_config"]["total_steps"],
            "success_rate": figures["success_rate"],
            "mean_excess_blocks": figures["mean_excess_blocks"]}


def write_report(out: Path, variants: list[str], seeds: list[int],
                 episodes: int = EVAL_EPISODES) -> dict:
    """Evaluate every run there is; write table.md, table.json and curves.png in `out`."""
    check_variants(variants)
    out = Path(out)
    rows, run_dirs = [], []
    for variant in variants:
        runs = []
        for seed in seeds:
            directory = run_dir(out, variant, seed)
            if (directory / CHECKPOINT).is_file() or (directory / MODEL).is_file():
                runs.append(_run_figures(directory, episodes))
                if runs[-1]["finished"]:  # the curves average seeds over their common steps
                    run_dirs.append(directory)
        rows.append(table_row(variant, runs))
    table = {"episodes": episodes, "cases": "hard", "deterministic": True, "rows": rows}
    (out / "table.json").write_text(json.dumps(table, indent=2) + "\n")
    (out / "table.md").write_text(format_table(table))
    if run_dirs:
        plot_runs(run_dirs, out / "curves.png")
    return table


def table_row(variant: str, runs: list[dict]) -> dict:
    """The variant's row: mean and std over its finished runs (a run stopped early is not a
    seed at the budget), and every run's figures."""
    rates = [r["success_rate"] for r in runs if r["finished"]]
    paper_mean, paper_std = VARIANTS[variant][1]
    return {"variant": variant, "paper_mean": paper_mean, "paper_std": paper_std,
            "mean": float(np.mean(rates)) if rates else None,
            "std": float(np.std(rates)) if len(rates) > 1 else None,  # one seed has no spread
            "seeds": len(rates), "runs": runs}


def format_table(table: dict) -> str:
    lines = [f"Success on {table['episodes']} hard cases (deterministic), mean ± std over "
             f"the seeds that finished. Paper: 3 seeds at 2e7 env steps, 32 workers.", "",
             "| variant | paper | ours | seeds | env steps per run (budget) | unfinished runs: "
             "success at env steps |",
             "|---|---|---|---|---|---|"]
    for row in table["rows"]:
        paper = f"{row['paper_mean']:.3f} ± {row['paper_std']:.3f}"
        if not row["runs"]:
            lines.append(f"| {row['variant']} | {paper} | not run | 0 | | |")
            continue
        finished = [r for r in row["runs"] if r["finished"]]
        spread = "" if row["std"] is None else f" ± {row['std']:.3f}"
        ours = f"{row['mean']:.3f}{spread}" if finished else "none finished"
        steps = ", ".join(f"{r['env_steps']:.3g}" for r in finished)
        unfinished = ", ".join(f"{r['run']}: {r['success_rate']:.3f} at {r['env_steps']:.3g}"
                               for r in row["runs"] if not r["finished"])
        budget = row["runs"][0]["budget"]
        lines.append(f"| {row['variant']} | {paper} | {ours} | {row['seeds']} | {steps} "
                     f"({budget:.3g}) | {unfinished} |")
    return "\n".join(lines) + "\n"
