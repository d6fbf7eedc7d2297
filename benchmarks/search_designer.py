"""The policy alone against the policy with design-time search, on the val split.

    .venv/bin/python benchmarks/search_designer.py [--checkpoint PATH] [--cases hard|all]
        [--episodes 100] [--search 8] [--lookahead 0] [--depth 12] [--rollout-steps 10]
        [--json FILE]

For each case of the val split (never the test cases: this is for choosing), the designer of
`bridgecraft design` (the deterministic policy), `design --search K` (K > 0) and
`design --lookahead W` (W > 0) each design the gap;
reported per designer: success, flat success (deck variation under the paper's d), minimal
material (solved with no more blocks than the oracle), `robust` (solved, passes the arm's
margin check, `design/robustness.py`), the median and largest design time in seconds and,
for the lookahead, the median and largest number of rollouts per design. The JSON keeps
each case's figures too (`designs`), so that two runs can be compared case by case.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch

from bridgecraft.commands.designing import named_designer
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.design import min_blocks_or_none
from bridgecraft.design.robustness import robust
from bridgecraft.designers import run_design
from bridgecraft.designers.lookahead import DEFAULT_DEPTH, DEFAULT_ROLLOUT_STEPS, LookaheadDesigner
from bridgecraft.env.tasks import case_set


def row(designs: list[dict]) -> dict:
    solved = [d for d in designs if d["success"]]
    minimal = [d["blocks_used"] <= d["min_blocks"] for d in solved if d["min_blocks"]]
    times = [d["seconds"] for d in designs]
    return {"cases": len(designs),
            "success_rate": len(solved) / len(designs),
            "flat_success_rate": sum(d["flat"] for d in designs) / len(designs),
            "minimal_material_rate": sum(minimal) / len(minimal) if minimal else None,
            "robust_rate": sum(d["robust"] for d in designs) / len(designs),
            "design_seconds_median": statistics.median(times),
            "design_seconds_max": max(times),
            # the lookahead's cost in rollouts, which a busy machine's seconds do not show
            **({"rollouts_median": statistics.median(d["rollouts"] for d in designs),
                "rollouts_max": max(d["rollouts"] for d in designs)}
               if "rollouts" in designs[0] else {})}


def checkpoint_progress(checkpoint: Path | None) -> dict:
    """A training checkpoint's iteration and env steps (it moves on as its run resumes); a
    shipped model's file has none."""
    if checkpoint is None:
        return {}
    saved = torch.load(checkpoint, map_location="cpu", weights_only=False)
    return {key: saved[key] for key in ("iteration", "env_steps") if key in saved}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, help="the policy (default: the shipped model)")
    parser.add_argument("--cases", choices=["hard", "all"], default="hard")
    parser.add_argument("--episodes", type=int, default=100, help="val cases (default 100)")
    parser.add_argument("--search", type=int, default=8,
                        help="candidates K (default 8; 0: no such row)")
    parser.add_argument("--lookahead", type=int, default=0,
                        help="lookahead width W (default 0: no such row)")
    parser.add_argument("--depth", type=int, default=DEFAULT_DEPTH,
                        help=f"lookahead depth (default {DEFAULT_DEPTH}, `design`'s)")
    parser.add_argument("--rollout-steps", type=int, default=DEFAULT_ROLLOUT_STEPS,
                        help=f"lookahead rollout steps (default {DEFAULT_ROLLOUT_STEPS}, "
                             f"`design`'s)")
    parser.add_argument("--json", type=Path, help="write the figures here too")
    args = parser.parse_args()
    scene, task = SceneConfig(), TaskConfig()
    d = task.flat_tolerance
    designers = {"policy": named_designer("policy", args.checkpoint)}
    if args.search:
        designers[f"policy + search {args.search}"] = named_designer(
            "policy", args.checkpoint, search=args.search)
    if args.lookahead:
        # `design --lookahead W`'s designer, with this depth and these rollouts.
        cli = named_designer("policy", args.checkpoint, lookahead=args.lookahead)
        designers[f"policy + lookahead {args.lookahead}"] = LookaheadDesigner(
            cli.policy, args.lookahead, args.depth, args.rollout_steps, cli.margin)
    results: dict[str, list[dict]] = {name: [] for name in designers}
    for case in case_set(args.episodes, 0, scene, task, args.cases, split="val"):
        least = min_blocks_or_none(case.gap, case.center, scene, task)
        for name, designer in designers.items():
            start = time.perf_counter()
            outcome = run_design(case.gap, designer, center=case.center, scene=scene, task=task)
            seconds = time.perf_counter() - start
            results[name].append({
                "gap": case.gap, "success": outcome.success, "blocks_used": outcome.blocks_used,
                "min_blocks": least, "seconds": seconds,
                "flat": outcome.success and outcome.roughness_m < d,
                "robust": outcome.success and robust(outcome.instructions, scene, case.gap,
                                                     case.center),
                **({"rollouts": designer.rollout_count}
                   if isinstance(designer, LookaheadDesigner) else {})})
    figures = {"split": "val", "cases": args.cases, "checkpoint": str(args.checkpoint or
               "the shipped model"), **checkpoint_progress(args.checkpoint),
               **{name: row(rows) for name, rows in results.items()}}
    print(json.dumps(figures, indent=1))
    if args.json:
        figures["designs"] = results
        args.json.write_text(json.dumps(figures, indent=1) + "\n")


if __name__ == "__main__":
    main()
