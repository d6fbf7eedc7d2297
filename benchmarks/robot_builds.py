"""Build designed bridges with the arm over random widths of the task space.

    .venv/bin/python benchmarks/robot_builds.py [--designer oracle|policy] [--as-designed]
        [--count 20] [--seed 0] [--json FILE]

The designer (the oracle, or the shipped policy) designs each width in the design simulator;
the arm builds the structure the design leaves standing, leaning blocks' holds on corners
widened (`buildable_structure`), as `bridgecraft build` does. For the policy, that is the
design `choose_policy_design` picks: its own where it tolerates the arm's placement errors,
else a sampled one, else the oracle's (`--as-designed`: its own, unchecked). Reports, over
the widths whose design stands, the share the arm builds standing (the same ray-cast test),
the median RRT-Connect planning time per move and the largest placement error, plus the three
paper widths (0.10, 0.22, 0.32 m). Each build also names the first block that, put in the build's
order onto those before it in the design simulator, does not stay (`first_unsupported_block`):
such a design needs a temporary support, which the arm does not provide. The summary gives
the built share of the designs that need none.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.design.structure import first_unsupported_block
from bridgecraft.designers import choose_design, choose_policy_design, make_designer
from bridgecraft.env.tasks import gap_range
from bridgecraft.robot.build import Builder
from bridgecraft.shipped import shipped_model_path

PAPER_WIDTHS = (0.10, 0.22, 0.32)


def build(width: float, center: float, seed: int, choose) -> dict:
    start = time.perf_counter()
    scene = SceneConfig()
    choice = choose(width, center)
    designed = choice.outcome
    if not designed.success:
        return {"width": width, "center": center, "design_success": False,
                "choice": choice.to_dict(), "success": None,
                "planning_times_s": [], "placement_error_max_m": None, "placed": 0,
                "instructions": 0, "failures": [], "first_unsupported_block": None,
                "wall_s": time.perf_counter() - start}
    structure = choice.structure
    report = Builder(scene, width, center, seed=seed).build(structure)
    return {"width": width, "center": center, "design_success": True,
            "design_blocks": designed.blocks_used, "choice": choice.to_dict(),
            "success": report.success,
            "blocks_used": report.blocks_used,
            "placed": sum(p.status.startswith("placed") for p in report.placements),
            "instructions": len(report.placements),
            "planning_times_s": [t for p in report.placements for t in p.planning_times_s],
            "placement_error_max_m": report.placement_error_max_m,
            "failures": [p.status for p in report.placements if not p.status.startswith("placed")],
            "first_unsupported_block": first_unsupported_block(structure, scene, width, center),
            "wall_s": time.perf_counter() - start}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", default=None)
    parser.add_argument("--designer", choices=["oracle", "policy"], default="oracle")
    parser.add_argument("--checkpoint", default=str(shipped_model_path()))
    parser.add_argument("--as-designed", action="store_true",
                        help="build the policy's own designs, unchecked (designers/choice.py)")
    args = parser.parse_args()
    if args.as_designed and args.designer != "policy":
        parser.error(f"--as-designed applies to --designer policy only, got {args.designer}")
    if args.designer == "policy":
        def choose(width, center):
            return choose_policy_design(width, center, args.checkpoint, args.as_designed)
    else:
        def choose(width, center):
            return choose_design(width, center, make_designer("oracle"), samples=0)
    rng = np.random.default_rng(args.seed)
    scene, task = SceneConfig(), TaskConfig()
    cases = [(w, 0.0) for w in PAPER_WIDTHS]
    cases += [(float(rng.uniform(*gap_range(scene, task))),
               float(rng.uniform(-task.center_shift, task.center_shift)))
              for _ in range(args.count)]
    rows = []
    for i, (width, center) in enumerate(cases):
        row = build(width, center, seed=args.seed + i, choose=choose)
        rows.append(row)
        verdict = ("design does not stand" if not row["design_success"] else
                   "built" if row["success"] else "NOT built")
        print(f"width {width:.3f} center {center:+.3f}: {row['choice']['designer']}'s design "
              f"({row['choice']['source']}, {row['choice']['designs_tried']} made): "
              f"{verdict}, {row['placed']}/"
              f"{row['instructions']} placed, max error "
              f"{(row['placement_error_max_m'] or 0) * 1000:.1f} mm, {row['wall_s']:.0f} s "
              f"{row['failures']}, first block needing support: "
              f"{row['first_unsupported_block']}", flush=True)
    random_rows = [r for r in rows[len(PAPER_WIDTHS):] if r["design_success"]]
    without_support = [r for r in random_rows if r["first_unsupported_block"] is None]
    times = [t for r in rows for t in r["planning_times_s"]]
    summary = {
        "designer": args.designer,
        "random_widths": args.count,
        "random_designs_standing": len(random_rows),
        "random_built_rate": float(np.mean([r["success"] for r in random_rows])),
        # designs that, in the build's order, need no temporary support
        "random_designs_without_support": len(without_support),
        "random_without_support_built_rate": (
            float(np.mean([r["success"] for r in without_support])) if without_support else None),
        # where the built designs came from: the policy's own, a sample, the fallback
        "random_sources": _by_source(random_rows),
        "paper_widths_built": {r["width"]: r["success"] for r in rows[:len(PAPER_WIDTHS)]},
        "planning_time_median_s": float(np.median(times)),
        "planning_time_p90_s": float(np.percentile(times, 90)),
        "moves_planned": len(times),
        "placement_error_max_m": max(r["placement_error_max_m"] or 0 for r in rows),
        "placement_error_median_of_max_m": float(np.median(
            [r["placement_error_max_m"] or 0 for r in rows])),
    }
    print(json.dumps(summary, indent=2))
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"summary": summary, "builds": rows}, handle, indent=2)


def _by_source(rows: list[dict]) -> dict:
    """{source kind: [built, designs]}, a source kind being "own", "sample" or "fallback"."""
    tally = {}
    for row in rows:
        kind = row["choice"]["source"].split()[0]
        built, designs = tally.get(kind, (0, 0))
        tally[kind] = [built + bool(row["success"]), designs + 1]
    return tally


if __name__ == "__main__":
    main()
