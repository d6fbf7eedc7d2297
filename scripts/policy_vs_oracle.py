"""The policy's finished bridges against the oracle's, case by case, under the paper's reward.

    .venv/bin/python scripts/policy_vs_oracle.py [--checkpoint models/ppg_shared.pt]
        [--cases hard] [--episodes 100] [--json FILE]

On the evaluation's fixed cases (`bridgecraft evaluate`'s, same seeds), runs the
deterministic policy for the full horizon and the oracle's minimal design, and compares, by
bridge size (the oracle's number of blocks), over the cases both solve: blocks used, the
deck's total height variation, the share of flat decks (variation below the paper's d) and
the reward of the final state, which every further step of the episode earns again. The
reward is the paper's, whatever the policy was trained with.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bridgecraft.agents.checkpoint import load_policy_and_tasks
from bridgecraft.designers import OracleDesigner, run_design
from bridgecraft.designers.policy import PolicyDesigner
from bridgecraft.env import case_set
from bridgecraft.env.tasks import EVAL_EPISODES
from bridgecraft.shipped import shipped_model_path


def compare(checkpoint: Path, cases: str, episodes: int) -> dict:
    _, scene, task = load_policy_and_tasks(checkpoint)  # with the paper's reward
    policy, oracle = PolicyDesigner(checkpoint), OracleDesigner()
    by_size: dict[int, list[dict]] = {}
    for seed, case in enumerate(case_set(episodes, 0, scene, task, cases)):
        outcomes = {d.name: run_design(case.gap, d, case.center, seed, scene=scene, task=task)
                    for d in (policy, oracle)}
        if all(o.success for o in outcomes.values()):
            by_size.setdefault(outcomes["oracle"].blocks_used, []).append(outcomes)
    summary = {}
    for size, rows in sorted(by_size.items()):
        summary[str(size)] = {"cases_both_solve": len(rows), **{
            name: {"mean_blocks": float(np.mean([r[name].blocks_used for r in rows])),
                   "mean_roughness_m": float(np.mean([r[name].roughness_m for r in rows])),
                   "flat_deck_rate": float(np.mean([r[name].roughness_m < task.flat_tolerance
                                                    for r in rows])),
                   "mean_final_step_reward": float(np.mean([r[name].final_step_reward
                                                            for r in rows]))}
            for name in ("policy", "oracle")}}
    return {"checkpoint": str(checkpoint), "cases": cases, "episodes": episodes,
            "by_oracle_blocks": summary}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=shipped_model_path())
    parser.add_argument("--cases", choices=["hard", "all"], default="hard")
    parser.add_argument("--episodes", type=int, default=EVAL_EPISODES)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    result = compare(args.checkpoint, args.cases, args.episodes)
    text = json.dumps(result, indent=2)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")


if __name__ == "__main__":
    main()
