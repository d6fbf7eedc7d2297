"""Zero-shot reach: the shipped policy, trained on 7 blocks and gaps up to 3.5 l, on more
blocks and wider gaps, with no training on them (issue 49, part 4).

    .venv/bin/python benchmarks/zero_shot_reach.py [--cases-per-bin 20] [--blocks 7 9 12]
        [--search K] [--lookahead W] [--search-from 2.5] [--seed 0] [--json FILE]
    .venv/bin/python benchmarks/zero_shot_reach.py --table FILE   # FILE's figures, as Markdown

Gaps are binned by 0.5 l from 0.5 l to 4.5 l (l = 0.12 m); every bin draws its cases, gap
uniform in the bin and centre uniform in +-5 cm, from numpy's generator seeded with
(seed, bin), so that every block count meets the same cases (a bin wider than N blocks can
span, 4 l for 7, is left out). All valleys lie inside today's +-0.35 m action grid.

For each block count and bin: the success rate (the paper's ray test at the end of the
30-step episode) of the shipped policy acting deterministically, the designer `bridgecraft
design --blocks N` uses by default, batched over the cases; the share solved with a deck
flat within the paper's d; and the oracle's mean minimal block count, the reference. With
`--search K`, also the designer of `bridgecraft design --search K` (the best of the policy's
deterministic design and K - 1 samples, the arm's margin check among the criteria,
`designers/search.py`), and with `--lookahead W` the designer of `design --lookahead W` (the
rollout search, `designers/lookahead.py`), on the bins from `--search-from` l up. Also the
headline: success
over 3.5-4.5 l for each block count and designer. Prints JSON (and writes it with --json).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from bridgecraft.agents.checkpoint import load_policy_and_tasks
from bridgecraft.agents.evaluate import run_episodes
from bridgecraft.commands.designing import named_designer
from bridgecraft.config import SceneConfig
from bridgecraft.design import min_blocks_or_none
from bridgecraft.designers import run_design
from bridgecraft.env.tasks import Case
from bridgecraft.shipped import shipped_model_path

BIN_EDGES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5)  # in block lengths l
CENTER_SHIFT = 0.05  # metres, as the task's
HEADLINE = (3.5, 4.5)  # the bins of the target: 9 blocks solve >= 0.70 of these


def bin_cases(low: float, high: float, count: int, seed: int, index: int,
              unit: float) -> list[Case]:
    rng = np.random.default_rng((seed, index))
    return [Case(float(rng.uniform(low * unit, high * unit)),
                 float(rng.uniform(-CENTER_SHIFT, CENTER_SHIFT))) for _ in range(count)]


def summary(records: list[dict], flat_tolerance: float) -> dict:
    least = [r["min_blocks"] for r in records if r["min_blocks"] is not None]
    return {"cases": len(records),
            "success_rate": float(np.mean([bool(r["success"]) for r in records])),
            "flat_success_rate": float(np.mean([bool(r["success"]) and r["roughness_m"]
                                                < flat_tolerance for r in records])),
            "mean_blocks_used_solved": (float(np.mean([r["blocks_used"] for r in records
                                                       if r["success"]]))
                                        if any(r["success"] for r in records) else None),
            "oracle_mean_min_blocks": float(np.mean(least)) if least else None,
            "oracle_no_design": sum(r["min_blocks"] is None for r in records)}


def searched(cases: list[Case], scene: SceneConfig, task, search: int = 0,
             lookahead: int = 0) -> list[dict]:
    """`design --search K`'s (or `--lookahead W`'s) designs of the cases, one design episode
    each."""
    designer = named_designer("policy", search=search, lookahead=lookahead)
    records = []
    for case in cases:
        outcome = run_design(case.gap, designer, center=case.center, scene=scene, task=task)
        records.append({"success": outcome.success, "roughness_m": outcome.roughness_m,
                        "blocks_used": outcome.blocks_used,
                        "min_blocks": min_blocks_or_none(case.gap, case.center, scene, task)})
    return records


def headline(rows: list[dict], key: str) -> dict | None:
    """Success over the HEADLINE bins' cases together (bins of equal size)."""
    inside = [row for row in rows if HEADLINE[0] <= row["bin_l"][0] and row["bin_l"][1]
              <= HEADLINE[1] and key in row]
    if not inside:
        return None
    cases = sum(row[key]["cases"] for row in inside)
    solved = sum(row[key]["success_rate"] * row[key]["cases"] for row in inside)
    return {"cases": cases, "success_rate": solved / cases}


def percent(figures: dict | None) -> str:
    return "–" if figures is None else f"{100 * figures['success_rate']:.0f} %"


def searchers(search: int, lookahead: int) -> dict[str, dict]:
    """The designers measured beside the policy: name -> `searched`'s keyword arguments."""
    named = {f"policy + search {search}": {"search": search},
             f"policy + lookahead {lookahead}": {"lookahead": lookahead}}
    return {name: how for name, how in named.items() if any(how.values())}


def table(figures: dict) -> str:
    """Success by gap bin (rows) for each block count and designer (columns), then the
    headline row, as Markdown."""
    names = ["policy", *searchers(figures["search"], figures.get("lookahead", 0))]
    columns = [(blocks, name) for blocks in figures["by_blocks"] for name in names]
    bins = sorted({tuple(row["bin_l"]) for each in figures["by_blocks"].values()
                   for row in each["bins"]})
    lines = ["| gap (l) | " + " | ".join(f"{blocks} blocks, {name}" for blocks, name in columns)
             + " |", "|---" * (len(columns) + 1) + "|"]
    for low, high in bins:
        cells = []
        for blocks, name in columns:
            row = next((r for r in figures["by_blocks"][blocks]["bins"]
                        if tuple(r["bin_l"]) == (low, high)), None)
            cells.append(percent(None if row is None else row.get(name)))
        lines.append(f"| {low:g}–{high:g} | " + " | ".join(cells) + " |")
    headline_cells = [percent(figures["by_blocks"][blocks]["headline_3.5_4.5_l"].get(name))
                      for blocks, name in columns]
    lines.append(f"| **{HEADLINE[0]:g}–{HEADLINE[1]:g}** | "
                 + " | ".join(f"**{cell}**" for cell in headline_cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases-per-bin", type=int, default=20)
    parser.add_argument("--blocks", type=int, nargs="+", default=[7, 9, 12])
    parser.add_argument("--search", type=int, default=0,
                        help="also `design --search K` (default 0: the policy alone)")
    parser.add_argument("--lookahead", type=int, default=0,
                        help="also `design --lookahead W` (default 0: not measured)")
    parser.add_argument("--search-from", type=float, default=2.5,
                        help="lowest bin (in l) the search designs (default 2.5)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="write the figures here too")
    parser.add_argument("--table", type=Path,
                        help="print this JSON's figures as a Markdown table, measure nothing")
    args = parser.parse_args()
    if args.table:
        print(table(json.loads(args.table.read_text())))
        return
    if args.cases_per_bin < 1 or min(args.search, args.lookahead, args.seed) < 0:
        parser.error("--cases-per-bin must be >= 1, --search, --lookahead and --seed >= 0")
    torch.set_num_threads(1)
    policy, _, task = load_policy_and_tasks(shipped_model_path())
    unit = SceneConfig().block_length
    searches = searchers(args.search, args.lookahead)
    figures = {"checkpoint": "the shipped model", "cases_per_bin": args.cases_per_bin,
               "seed": args.seed, "search": args.search, "lookahead": args.lookahead,
               "search_from_l": args.search_from, "by_blocks": {}}
    for blocks in args.blocks:
        scene = SceneConfig(num_blocks=blocks)
        rows, start = [], time.perf_counter()
        for index, (low, high) in enumerate(zip(BIN_EDGES, BIN_EDGES[1:])):
            if high * unit > scene.max_span() + 1e-9:
                continue
            cases = bin_cases(low, high, args.cases_per_bin, args.seed, index, unit)
            row = {"bin_l": [low, high],
                   "policy": summary(run_episodes(policy, cases, scene, task),
                                     task.flat_tolerance)}
            for name, how in searches.items():
                if low >= args.search_from:
                    row[name] = summary(searched(cases, scene, task, **how),
                                        task.flat_tolerance)
            rows.append(row)
            print(json.dumps({"blocks": blocks, **row}), flush=True)
        figures["by_blocks"][str(blocks)] = {
            "bins": rows, "seconds": round(time.perf_counter() - start, 1),
            "headline_3.5_4.5_l": {name: headline(rows, name)
                                   for name in ("policy", *searches)}}
    print(json.dumps(figures, indent=1))
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1) + "\n")


if __name__ == "__main__":
    main()
