"""Ship a training run's policy as `models/<name>.pt` plus `models/<name>.json`.

    .venv/bin/python -m bridgecraft.agents.ship RUN_DIR [--name ppg_shared] [--models models]

The model file holds the policy alone (loadable with weights_only=True). The JSON holds the
training configuration; the env steps and wall-clock it took (for a branched run, counted
from the start of the run it branched from, whose configuration is under `branched_from`);
the hardware; and the deterministic evaluation on the 100 hard cases and on 100 cases of the
whole task space, measured here on the exported file.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path

import torch

from bridgecraft.agents import checkpoint as ckpt
from bridgecraft.agents.checkpoint import load_policy_and_tasks
from bridgecraft.agents.evaluate import evaluate
from bridgecraft.agents.train import BRANCH, CHECKPOINT, MODEL
from bridgecraft.env.tasks import EVAL_EPISODES


def hardware() -> str:
    return (f"{platform.machine()} CPU, {os.cpu_count()} cores, {platform.system()}, "
            f"torch {torch.__version__}")


def ship(run_dir: Path, models: Path, name: str) -> dict:
    source = run_dir / (MODEL if (run_dir / MODEL).is_file() else CHECKPOINT)
    payload = ckpt.load(source)
    facts = ckpt.run_facts(payload)
    policy, _, _ = ckpt.policy_and_tasks(payload, source)
    target = models / f"{name}.pt"
    ckpt.save_model(policy, target, facts)
    shipped, scene, task = load_policy_and_tasks(target)  # evaluate what is shipped
    figures = {cases: evaluate(shipped, scene, task, cases=cases, episodes=EVAL_EPISODES)
               for cases in ("hard", "all")}
    branch = run_dir / BRANCH
    history = ({"branched_from": json.loads(branch.read_text())} if branch.is_file() else {})
    card = {"model": target.name, "source_run": str(run_dir), "source_file": source.name,
            "finished": ckpt.run_finished(facts), **facts, **history,
            "hardware": hardware(),  # trained and shipped on the same machine
            "evaluation": figures,
            "evaluate_command": f"bridgecraft evaluate --checkpoint {target} --cases hard "
                                f"--episodes {EVAL_EPISODES}"}
    (models / f"{name}.json").write_text(json.dumps(card, indent=2) + "\n")
    return card


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--name", default="ppg_shared")
    parser.add_argument("--models", type=Path, default=Path("models"))
    args = parser.parse_args()
    card = ship(args.run_dir, args.models, args.name)
    print(json.dumps({k: card[k] for k in ("model", "env_steps", "wall_clock_s")}))
    for cases, figures in card["evaluation"].items():
        print(cases, json.dumps(figures))


if __name__ == "__main__":
    main()
