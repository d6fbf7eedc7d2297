"""Build designed bridges with the arm over random widths of the task space.

    .venv/bin/python benchmarks/robot_builds.py [--designer oracle|policy] [--as-designed]
        [--lookahead W] [--count 20] [--seed 0] [--block-sizes SPEC] [--json FILE]

The designer (the oracle, or the shipped policy) designs each width in the design simulator;
the arm builds the structure the design leaves standing, leaning blocks' holds on corners
widened (`buildable_structure`), as `bridgecraft build` does. For the policy, that is the
design `choose_policy_design` picks: its own where it tolerates the arm's placement errors,
else a sampled one, else the oracle's (`--as-designed`: its own, unchecked; `--lookahead W`:
its own is the rollout search's, as `build --lookahead W` designs). Reports, over
the widths whose design stands, the share the arm builds standing (the same ray-cast test),
the median RRT-Connect planning time per move and the largest placement error, plus the three
paper widths (0.10, 0.22, 0.32 m). Each build also names the first block that, put in the build's
order onto those before it in the design simulator, does not stay (`first_unsupported_block`):
such a design needs a temporary support, which the arm does not provide. The summary gives
the built share of the designs that need none, and how often the margin check
(`structure_is_robust`, judged on the structure built) agrees with the arm.

`--block-sizes SPEC` (as `bridgecraft build` takes it, `commands/blocks.py`) offers blocks of
other lengths: `mixed` draws each case's blocks from 0.08, 0.12 and 0.16 m with the case's
build seed (--seed plus the case's index), so `bridgecraft build --width W --center C
--block-sizes mixed --seed S` builds the same case. A drawn mix that the oracle has no design
for counts among the cases without a standing design. The staging camera measures every
staged block's length before a build; the summary gives the largest and the median error of
those measurements, and of the lengths of the blocks the arm took against the designed ones.
No shipped policy designs for blocks of several lengths: `--designer policy` with them is
refused unless `--checkpoint` is a model whose tokens carry lengths.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from bridgecraft.commands.blocks import BLOCK_SIZES_HELP, block_spec, scene_for
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.design import DesignError
from bridgecraft.design.robustness import structure_is_robust
from bridgecraft.design.structure import first_unsupported_block
from bridgecraft.designers import choose_design, choose_policy_design, make_designer
from bridgecraft.designers.lookahead import MAX_WIDTH
from bridgecraft.designers.models import check_policy_fits
from bridgecraft.env.tasks import gap_range
from bridgecraft.robot.build import Builder
from bridgecraft.shipped import shipped_model_path

PAPER_WIDTHS = (0.10, 0.22, 0.32)


def build(width: float, center: float, seed: int, choose, scene: SceneConfig) -> dict:
    start = time.perf_counter()
    lengths = None if scene.block_lengths is None else list(scene.lengths)
    try:
        choice = choose(width, center, scene)
    except DesignError as error:  # the oracle has no design with a drawn mix
        choice = None
        no_design = str(error)
    if choice is None or not choice.outcome.success:
        return {"width": width, "center": center, "block_lengths": lengths,
                "design_success": False,
                "choice": None if choice is None else choice.to_dict(),
                "no_design": None if choice is not None else no_design, "success": None,
                "planning_times_s": [], "placement_error_max_m": None, "placed": 0,
                "instructions": 0, "failures": [], "first_unsupported_block": None,
                "seen_lengths": [], "taken_lengths": [],
                "wall_s": time.perf_counter() - start}
    designed = choice.outcome
    structure = choice.structure
    robust = structure_is_robust(structure, scene, width, center)  # the check's prediction
    report = Builder(scene, width, center, seed=seed).build(structure)
    return {"width": width, "center": center, "block_lengths": lengths, "design_success": True,
            "design_blocks": designed.blocks_used, "choice": choice.to_dict(),
            "robust": robust, "success": report.success,
            "blocks_used": report.blocks_used,
            "placed": sum(p.status.startswith("placed") for p in report.placements),
            "instructions": len(report.placements),
            "planning_times_s": [t for p in report.placements for t in p.planning_times_s],
            "placement_error_max_m": report.placement_error_max_m,
            "failures": [p.status for p in report.placements if not p.status.startswith("placed")],
            "first_unsupported_block": first_unsupported_block(structure, scene, width, center),
            # (measured, true) of every staged block before the build, from the report
            "seen_lengths": [[seen.measured_m, seen.true_m] for seen in report.seen_lengths],
            # (designed, measured) of every block the arm took
            "taken_lengths": [[p.length_m, p.measured_length_m] for p in report.placements
                              if p.measured_length_m is not None],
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
    parser.add_argument("--block-sizes", default=None, metavar="SPEC", help=BLOCK_SIZES_HELP)
    parser.add_argument("--lookahead", type=int, default=0, metavar="W",
                        help="the policy's designs by rollout search of width W "
                             "(designers/lookahead.py; default 0: off)")
    args = parser.parse_args()
    if not 0 <= args.lookahead <= MAX_WIDTH:
        parser.error(f"--lookahead must be in [0, {MAX_WIDTH}], got {args.lookahead}")
    if args.lookahead and args.designer != "policy":
        parser.error(f"--lookahead applies to --designer policy only, got {args.designer}")
    if args.as_designed and args.designer != "policy":
        parser.error(f"--as-designed applies to --designer policy only, got {args.designer}")
    try:
        spec = block_spec(None, args.block_sizes)
        if args.designer == "policy":
            check_policy_fits(spec.unit_blocks, args.checkpoint, hint="use --designer oracle")
    except ValueError as error:
        parser.error(str(error))
    if args.designer == "policy":
        def choose(width, center, scene):
            # The paper's blocks are the policy's default scene, as in `bridgecraft build`.
            blocks = {} if scene == SceneConfig() else {"scene": scene}
            return choose_policy_design(width, center, args.checkpoint, args.as_designed,
                                        lookahead=args.lookahead, **blocks)
    else:
        def choose(width, center, scene):
            return choose_design(width, center, make_designer("oracle"), samples=0,
                                 scene=scene)
    rng = np.random.default_rng(args.seed)
    task = TaskConfig()
    cases = [(w, 0.0) for w in PAPER_WIDTHS]
    cases += [(float(rng.uniform(*gap_range(SceneConfig(), task))),
               float(rng.uniform(-task.center_shift, task.center_shift)))
              for _ in range(args.count)]
    rows = []
    for i, (width, center) in enumerate(cases):
        scene = scene_for(spec, seed=args.seed + i)  # `mixed`: drawn with the build's seed
        row = build(width, center, seed=args.seed + i, choose=choose, scene=scene)
        rows.append(row)
        if row["choice"] is None:
            print(f"width {width:.3f} center {center:+.3f}, blocks {row['block_lengths']}: "
                  f"{row['no_design']}", flush=True)
            continue
        verdict = ("design does not stand" if not row["design_success"] else
                   "built" if row["success"] else "NOT built")
        blocks = "" if row["block_lengths"] is None else f", blocks {row['block_lengths']}"
        print(f"width {width:.3f} center {center:+.3f}{blocks}: {row['choice']['designer']}'s "
              f"design ({row['choice']['source']}, {row['choice']['designs_tried']} made): "
              f"{verdict}, {row['placed']}/"
              f"{row['instructions']} placed, max error "
              f"{(row['placement_error_max_m'] or 0) * 1000:.1f} mm, {row['wall_s']:.0f} s "
              f"{row['failures']}, first block needing support: "
              f"{row['first_unsupported_block']}", flush=True)
    random_rows = [r for r in rows[len(PAPER_WIDTHS):] if r["design_success"]]
    without_support = [r for r in random_rows if r["first_unsupported_block"] is None]
    times = [t for r in rows for t in r["planning_times_s"]]
    seen_errors = [abs(measured - true) for r in rows for measured, true in r["seen_lengths"]]
    taken_errors = [abs(measured - designed) for r in rows
                    for designed, measured in r["taken_lengths"]]
    summary = {
        "designer": args.designer,
        "checkpoint": _as_committed(args.checkpoint) if args.designer == "policy" else None,
        "lookahead": args.lookahead,
        "block_sizes": args.block_sizes,
        "random_widths": args.count,
        # a drawn mix the oracle has no design with
        "random_without_design": sum(r["choice"] is None for r in rows[len(PAPER_WIDTHS):]),
        "random_designs_standing": len(random_rows),
        "random_built": sum(bool(r["success"]) for r in random_rows),
        "random_built_rate": (float(np.mean([r["success"] for r in random_rows]))
                              if random_rows else None),
        # designs that, in the build's order, need no temporary support
        "random_designs_without_support": len(without_support),
        "random_without_support_built_rate": (
            float(np.mean([r["success"] for r in without_support])) if without_support else None),
        # where the built designs came from: the policy's own, a sample, the fallback
        "random_sources": _by_source(random_rows),
        # the margin check (design/robustness.py) against the arm, on the structures built
        "random_robust_agreement": _robust_agreement(random_rows),
        "paper_widths_built": {r["width"]: r["success"] for r in rows[:len(PAPER_WIDTHS)]},
        # the staging camera's length of every staged block before each build, against the
        # model's (read for this figure only)
        "blocks_measured": len(seen_errors),
        "length_error_max_m": max(seen_errors) if seen_errors else None,
        "length_error_median_m": float(np.median(seen_errors)) if seen_errors else None,
        # the blocks the arm took: their seen length against the designed block's
        "taken_length_error_max_m": max(taken_errors) if taken_errors else None,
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


def _as_committed(path: str) -> str:
    """The path relative to the working directory where it is inside it: the committed JSON
    names the repository's file, not one machine's absolute path to it."""
    resolved = Path(path).resolve()
    return str(resolved.relative_to(Path.cwd())) if resolved.is_relative_to(Path.cwd()) else path


def _robust_agreement(rows: list[dict]) -> dict:
    """{"robust built", "robust not built", "not robust built", "not robust not built"}
    counts, and the share where the check and the arm agree (None without rows)."""
    counts = {f"{'' if robust else 'not '}robust {'' if built else 'not '}built":
              sum(r["robust"] == robust and bool(r["success"]) == built for r in rows)
              for robust in (True, False) for built in (True, False)}
    agreed = counts["robust built"] + counts["not robust not built"]
    return {**counts, "agreement": agreed / len(rows) if rows else None}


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
