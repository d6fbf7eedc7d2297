"""Bridges under the oracle's count: a T with a ramp down to each cliff, on 5-block gaps.

    .venv/bin/python scripts/ramp_bridges.py [--cases hard] [--episodes 100] [--json FILE]
        [--image docs/images/four_block_ramp_bridge.png]

The oracle's design is the fewest blocks for a *flat* deck; the paper's success test asks
only that every ray over the gap hit a block above the cliffs, which a ramp also does. On
the evaluation's fixed cases (`bridgecraft evaluate`'s, same seeds) whose oracle design has
5 blocks, this searches 4-block bridges through the env's own actions: a pillar under the
gap's centre, a flat deck on it, then one block tilted from each cliff's edge onto the
deck's end, mirrored, over a small grid of ramp positions, heights and angles. It reports
how many of those cases have one, and the first one found for each; --image draws the
bridge of the first case that has one.
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.design import min_blocks_or_none
from bridgecraft.env import BridgeEnv, case_set
from bridgecraft.env.tasks import EVAL_EPISODES

ORACLE_BLOCKS = 5  # the bridge size this searches below
RAMP_ANGLES = (15.0, 30.0)  # degrees of the left ramp; the right one is mirrored
RAMP_DROP_HEIGHTS = (0.01, 0.03)  # m above the deck's top where a ramp's centre is placed


def t_with_ramps(env: BridgeEnv, center: float) -> list[list[Instruction]]:
    """Candidate designs, each four grid-aligned instructions, for a gap centred at `center`."""
    scene, task = env.scene, env.task
    y, z = task.y_grid, task.z_grid
    axis = y.value(y.index_of(center))
    deck_top = scene.cliff_height + scene.block_thickness
    pillar = Instruction(0, axis, z.value(z.index_of(scene.block_length / 2)), 90.0)
    deck = Instruction(1, axis, z.value(z.index_of(scene.cliff_height
                                                   + scene.block_thickness / 2)), 0.0)
    # Ramp centres between the deck's end and the far side of the cliff edge.
    offsets = np.arange(scene.block_length / 2, scene.block_length * 1.5, y.step)
    designs = []
    for offset, rise, angle in itertools.product(offsets, RAMP_DROP_HEIGHTS, RAMP_ANGLES):
        ramp_z = z.value(z.index_of(deck_top + rise))
        left = Instruction(2, y.value(y.index_of(axis - offset)), ramp_z, angle)
        right = Instruction(3, y.value(y.index_of(axis + offset)), ramp_z, -angle)
        designs.append([pillar, deck, left, right])
    return designs


def first_standing(env: BridgeEnv, case, designs: list[list[Instruction]], seed: int):
    """The first design whose last placement leaves a successful bridge of 4 blocks."""
    for design in designs:
        env.reset(seed=seed, options={"gap": case.gap, "center": case.center})
        for instruction in design:
            _, _, _, _, info = env.step(env.encode(instruction))
        if info["success"] and info["blocks_used"] == len(design):
            return design
    return None


def draw(row: dict, path: Path) -> None:
    from bridgecraft.sim.render import save_image

    env = BridgeEnv(render_mode="rgb_array")
    env.reset(seed=row["seed"], options={"gap": row["gap"], "center": row["center"]})
    for instruction in row["four_block_design"]:
        env.step(env.encode(Instruction.from_dict(instruction)))
    save_image(path, env.render())
    env.close()


def search(cases: str, episodes: int) -> dict:
    scene, task = SceneConfig(), TaskConfig()
    env = BridgeEnv(scene, task)
    rows = []
    for seed, case in enumerate(case_set(episodes, 0, scene, task, cases)):
        if min_blocks_or_none(case.gap, case.center, scene, task) != ORACLE_BLOCKS:
            continue
        found = first_standing(env, case, t_with_ramps(env, case.center), seed)
        rows.append({"seed": seed, "gap": case.gap, "center": case.center,
                     "four_block_design": [i.to_dict() for i in found] if found else None})
    solved = [r for r in rows if r["four_block_design"]]
    return {"cases": cases, "episodes": episodes, "oracle_blocks": ORACLE_BLOCKS,
            "cases_of_that_size": len(rows), "with_a_four_block_bridge": len(solved),
            "widest_gap_solved_m": max((r["gap"] for r in solved), default=None),
            "narrowest_gap_unsolved_m": min((r["gap"] for r in rows
                                            if not r["four_block_design"]), default=None),
            "rows": rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", choices=["hard", "all"], default="hard")
    parser.add_argument("--episodes", type=int, default=EVAL_EPISODES)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--image", type=Path)
    args = parser.parse_args()
    result = search(args.cases, args.episodes)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    solved = [r for r in result["rows"] if r["four_block_design"]]
    if args.image and solved:
        draw(solved[0], args.image)
    print(json.dumps({k: v for k, v in result.items() if k != "rows"}, indent=2))


if __name__ == "__main__":
    main()
