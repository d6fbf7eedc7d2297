"""Does training's placement noise fail the designs that the arm's margin check fails?

    .venv/bin/python benchmarks/noise_survival.py --checkpoint PATH [--cases hard|all]
        [--episodes 30] [--lookahead 4] [--seeds 10] [--noise-mm 2 4] [--noise-deg 1]
        [--json FILE]

The placement-noise row (`configs/design_quality_noise.json`) trains in a teleport whose
every placement lands off by Gaussian noise (`TaskConfig.placement_noise_m`, `_deg`). It can
only teach margin for the arm if the noise brings down the designs that lack it. For each
val case (never the test cases) the designer of `bridgecraft design --lookahead W` (W = 0:
the deterministic policy) designs the gap; each design that stands is judged by the arm's
margin check (`design/robustness.py: robust`) and replayed, action for action, in the
training env with each noise level, `--seeds` times (the noise drawn from the episode's
seed).
Reported per noise level: the share of replays still standing (the ray test), for the
designs that pass the margin check and for those that fail it. Where both shares are high,
that noise gives no signal against what the margin check fails. Also, per group, the median
of each design's least support margin in the noise-free teleport (`support_margins`: how far
a lying block's centre of mass is inside what holds it up), a signal training could pay
for.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from bridgecraft.blueprint import Instruction
from bridgecraft.commands.designing import named_designer
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.design.robustness import robust, support_margins
from bridgecraft.designers import standing_designs
from bridgecraft.env import BridgeEnv
from bridgecraft.env.tasks import case_set
from bridgecraft.sim.replay import replay


def standing_share(instructions: list[Instruction], gap: float, center: float,
                   task: TaskConfig, seeds: int) -> float:
    """The share of `seeds` noisy replays of `instructions`, as the training env plays them
    (its noise drawn from each episode's seed), that end standing."""
    env = BridgeEnv(task=task)
    try:
        actions = [env.encode(instruction) for instruction in instructions]
        standing = 0
        for seed in range(seeds):
            env.reset(seed=seed, options={"gap": gap, "center": center})
            for action in actions:
                env.step(action)
            standing += bool(env.sim.is_success())
        return standing / seeds
    finally:
        env.close()


def least_support_margin(instructions: list[Instruction], scene: SceneConfig, gap: float,
                         center: float) -> float | None:
    """The smallest `support_margins` of the design's lying blocks, replayed without noise
    (None: no block lies on a support)."""
    margins = support_margins(replay(instructions, scene, gap, center).sim)
    return min(margins.values()) if margins else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--cases", choices=["hard", "all"], default="hard")
    parser.add_argument("--episodes", type=int, default=30, help="val cases (default 30)")
    parser.add_argument("--lookahead", type=int, default=4,
                        help="lookahead width W (default 4; 0: the policy alone)")
    parser.add_argument("--seeds", type=int, default=10, help="noisy replays per design")
    parser.add_argument("--noise-mm", type=float, nargs="+", default=[2.0, 4.0],
                        help="placement noise standard deviations in mm (default 2 4)")
    parser.add_argument("--noise-deg", type=float, default=1.0,
                        help="angle noise standard deviation in degrees (default 1)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    scene, task = SceneConfig(), TaskConfig()
    designer = named_designer("policy", args.checkpoint, lookahead=args.lookahead)
    designs = []
    cases = case_set(args.episodes, 0, scene, task, args.cases, split="val")
    for case, outcome in standing_designs(designer, cases):
        instructions, gap, center = outcome.instructions, case.gap, case.center
        row = {"gap": gap, "center": center, "blocks": outcome.blocks_used,
               "flat": outcome.roughness_m < task.flat_tolerance,
               "robust": robust(instructions, scene, gap, center),
               "least_support_margin_m": least_support_margin(instructions, scene, gap, center)}
        for mm in args.noise_mm:
            noisy = replace(task, placement_noise_m=mm / 1000, placement_noise_deg=args.noise_deg)
            row[f"standing_{mm:g}mm"] = standing_share(instructions, gap, center, noisy,
                                                       args.seeds)
        designs.append(row)
    summary = {"split": "val", "cases": args.cases, "episodes": args.episodes,
               "checkpoint": str(args.checkpoint), "lookahead": args.lookahead,
               "seeds": args.seeds, "noise_deg": args.noise_deg,
               "designs_standing": len(designs),
               "designs_robust": sum(d["robust"] for d in designs)}
    groups = {"robust": [d for d in designs if d["robust"]],
              "not_robust": [d for d in designs if not d["robust"]]}
    for label, group in groups.items():
        for mm in args.noise_mm:
            key = f"standing_{mm:g}mm"
            summary[f"{key}_{label}"] = (float(np.mean([d[key] for d in group]))
                                         if group else None)
        margins = [d["least_support_margin_m"] for d in group
                   if d["least_support_margin_m"] is not None]
        summary[f"least_support_margin_median_m_{label}"] = (float(np.median(margins))
                                                             if margins else None)
    print(json.dumps(summary, indent=1))
    if args.json:
        args.json.write_text(json.dumps({**summary, "designs": designs}, indent=1) + "\n")


if __name__ == "__main__":
    main()
