"""Why designs fail the arm's margin check: does the paper's ray test pass cracks?

    .venv/bin/python benchmarks/sealed_decks.py --checkpoint PATH [--cases hard|all]
        [--episodes 100] [--lookahead 0] [--json FILE]

The paper's rays fall a centimetre apart, so a deck laid with gaps of a few millimetres
between its blocks passes wherever no ray falls into one. For each val case (never the test
cases) the designer of `bridgecraft design --lookahead W` (W = 0: the deterministic policy)
designs the gap, and each design that stands is judged twice: sealed (`BridgeSim.is_sealed`:
rays `crack_width` apart, no crack wider than that) and the arm's margin check
(`design/robustness.py`), with the first replay that fails it and the test that fails
(`first_failure`: the ray test, a lying block's support, a leaning block's hold).
Reported: the designs counted by (sealed, robust), the failures by test, and the widest gap
between neighbouring decks at the deck level.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

import numpy as np

from bridgecraft.blueprint import Instruction
from bridgecraft.commands.designing import named_designer
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.design.margins import buildable_structure
from bridgecraft.design.robustness import first_failure
from bridgecraft.designers import standing_designs
from bridgecraft.env.tasks import case_set
from bridgecraft.sim.replay import replay

DECK_BAND = 0.005  # m about the deck level (a block lying on the cliff tops) of a deck


def widest_crack(structure: list[Instruction], scene: SceneConfig) -> float | None:
    """The widest gap (m) between neighbouring decks lying at the deck level, shorter than
    a block (None: fewer than two such decks)."""
    deck_z = scene.cliff_height + scene.block_thickness / 2
    decks = sorted((i for i in structure if i.kind == "deck" and abs(i.z - deck_z) < DECK_BAND),
                   key=lambda i: i.y)
    lengths = scene.lengths
    cracks = [(right.y - lengths[right.block] / 2) - (left.y + lengths[left.block] / 2)
              for left, right in zip(decks, decks[1:])]
    cracks = [crack for crack in cracks if crack < scene.block_length]
    return max(cracks) if cracks else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--cases", choices=["hard", "all"], default="hard")
    parser.add_argument("--episodes", type=int, default=100, help="val cases (default 100)")
    parser.add_argument("--lookahead", type=int, default=0,
                        help="lookahead width W (default 0: the policy alone)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    scene, task = SceneConfig(), TaskConfig()
    designer = named_designer("policy", args.checkpoint, lookahead=args.lookahead)
    designs = []
    cases = case_set(args.episodes, 0, scene, task, args.cases, split="val")
    for case, outcome in standing_designs(designer, cases):
        gap, center = case.gap, case.center
        sealed = replay(outcome.instructions, scene, gap, center).sim.is_sealed()
        structure = buildable_structure(outcome.instructions, scene, gap, center)
        failure = (first_failure(structure, scene, gap, center) if structure
                   else None)
        designs.append({
            "gap": gap, "center": center, "blocks": outcome.blocks_used,
            "flat": outcome.roughness_m < task.flat_tolerance, "sealed": sealed,
            "widest_crack_m": widest_crack(structure, scene),
            "robust": bool(structure) and failure is None,
            "failure": None if failure is None else {
                "index": failure.index, "error": failure.error, "test": failure.reason},
            "unbuildable": not structure})
    pairs = Counter(f"sealed {d['sealed']}, robust {d['robust']}" for d in designs)
    tests = Counter(("with no error: " if d["failure"]["index"] is None else "one block off: ")
                    + d["failure"]["test"] for d in designs if d["failure"])
    cracks = [d["widest_crack_m"] for d in designs if d["widest_crack_m"] is not None]
    summary = {"split": "val", "cases": args.cases, "episodes": args.episodes,
               "checkpoint": str(args.checkpoint), "lookahead": args.lookahead,
               "designs_standing": len(designs),
               "by_sealed_and_robust": dict(sorted(pairs.items())),
               "margin_failures_by_test": dict(sorted(tests.items())),
               "unbuildable": sum(d["unbuildable"] for d in designs),
               "widest_crack_m_median": float(np.median(cracks)) if cracks else None,
               "widest_crack_m_max": max(cracks) if cracks else None}
    print(json.dumps(summary, indent=1))
    if args.json:
        args.json.write_text(json.dumps({**summary, "designs": designs}, indent=1) + "\n")


if __name__ == "__main__":
    main()
