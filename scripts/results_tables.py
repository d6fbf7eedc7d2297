"""Rewrite the results tables in README.md, docs/RESULTS.md and docs/results/*.md from the
committed JSON and CSV files.

    .venv/bin/python scripts/results_tables.py           # rewrite the tables in place
    .venv/bin/python scripts/results_tables.py --check   # exit 1 if a page is out of date

A table lives between two marker comments, `<!-- table:NAME -->` and `<!-- /table:NAME -->`;
everything between them is replaced by the table NAME below. Nothing outside the markers is
touched, so running it twice changes nothing. Sources:

- models/ppg_shared.json: the shipped policy's evaluation (written by `bridgecraft.agents.ship`)
- docs/results/policy.json: documented figures held by no other JSON (the model shipped
  before, the stages' descriptions, `scripts/policy_vs_oracle.py`'s table, the targets)
- training/ablation_ls20/table.json: Table I (`bridgecraft ablation --report-only`)
- training/**/progress.csv, config.json, branched_from.json: the training runs and trials
- docs/robot_builds*.json: `benchmarks/robot_builds.py`
- docs/placement_tolerance.json: `benchmarks/placement_tolerance.py`
- training/design_quality/*/progress.csv: issue 47's ablation rows (periodic val evaluations)
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGES = ("README.md", "docs/RESULTS.md", "docs/results/*.md")
MARKER = re.compile(r"(<!-- table:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /table:(?P=name) -->)",
                    re.DOTALL)

EVALUATE = ".venv/bin/bridgecraft evaluate --checkpoint models/ppg_shared.pt --episodes 100"
ROBOT = ".venv/bin/python benchmarks/robot_builds.py --count 20"
SEEDS = ("", "_seed1", "_seed2")  # benchmark file suffixes: --seed 0 (default), 1, 2
TRIAL_BOOKKEEPING = {"total_steps", "snapshot_every", "checkpoint_every", "eval_every",
                     "eval_episodes", "workers"}


def load(path: str) -> dict:
    return json.loads((ROOT / path).read_text())


def rows_to_table(header: list[str], rows: list[list[str]]) -> str:
    if any("|" in cell for row in [header, *rows] for cell in row):
        raise ValueError("a '|' inside a cell splits a Markdown table row")
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def pct(x: float | None) -> str:
    if x is None:
        return "–"
    text = f"{100 * x:.1f}".rstrip("0").rstrip(".")
    return f"{text} %"


def rate(x: float) -> str:
    return f"{x:.2f}"


def ms(seconds: float) -> str:
    return f"{1000 * seconds:.1f} ms"


def mm(metres: float) -> str:
    return f"{1000 * metres:.1f} mm"


def signed(x: float) -> str:
    return f"{x:+.2f}".replace("-", "−")


def fraction(built: int, total: int) -> str:
    return f"{built} / {total} = {round(100 * built / total)} %" if total else f"{built} / 0"


def sci(x: float) -> str:
    """3 significant digits, 5.01e6 rather than 5.01e+06."""
    mantissa, _, exponent = f"{x:.3g}".partition("e")
    return f"{mantissa}e{int(exponent)}" if exponent else mantissa


# --- the shipped policy -------------------------------------------------------------------

def solved_by_size(ev: dict) -> dict[str, tuple[int, int]]:
    if "solved_by_min_blocks" in ev:
        return {k: tuple(v) for k, v in ev["solved_by_min_blocks"].items()}
    return {k: (round(v["success_rate"] * v["episodes"]), v["episodes"])
            for k, v in ev["success_by_min_blocks"].items()}


def by_size(ev: dict) -> str:
    return ", ".join(f"{k}: {s}/{n}" for k, (s, n) in sorted(solved_by_size(ev).items(),
                                                            key=lambda kv: int(kv[0])))


def blocks_used(ev: dict) -> str:
    used = ev.get("blocks_used_by_min_blocks")
    if not used:
        return "–"
    parts = []
    for size, counts in sorted(used.items(), key=lambda kv: int(kv[0])):
        ordered = sorted(counts.items(), key=lambda kv: int(kv[0]))
        cells = ", ".join(f"{n} × {b}" for b, n in ordered)
        parts.append(f"{size}-block gaps: {cells}")
    return "; ".join(parts)


def solved(ev: dict) -> int:
    return round(ev["success_rate"] * ev["episodes"])


def minimal(ev: dict) -> str:
    text = pct(ev["minimal_material_rate"])
    if "success_by_min_blocks" in ev:  # exact counts only from a full evaluation
        n = solved(ev)
        text += f" ({round(ev['minimal_material_rate'] * n)} of {n})"
    return text


def shipped() -> dict:
    return load("models/ppg_shared.json")


def table_policy() -> str:
    ship = shipped()["evaluation"]
    extra = load("docs/results/policy.json")
    before = extra["previous_model"]["evaluation"]
    targets = extra["targets"]
    paper = next(r for r in load("training/ablation_ls20/table.json")["rows"]
                 if r["variant"] == "ppg_shared")
    figures = [
        ("success rate", lambda e: rate(e["success_rate"]),
         f"≥ {targets['hard_success_rate']:.2f} on hard cases (paper's PPG shared at 2e7 steps: "
         f"{paper['paper_mean']:.3f} ± {paper['paper_std']:.3f})"),
        ("solved by bridge size (the oracle's minimum blocks)", by_size, ""),
        ("blocks used, by bridge size (`blocks_used_by_min_blocks`)", blocks_used, ""),
        ("mean blocks in the valley", lambda e: f"{e['mean_blocks_used']:.2f}", ""),
        ("mean excess blocks over the oracle (solved cases)",
         lambda e: signed(e["mean_excess_blocks"]), ""),
        ("minimal material: solved with at most the oracle's blocks", minimal,
         f"≥ {pct(targets['hard_minimal_material_rate'])} on hard cases"),
        ("flat decks: solved with a height variation under d = 0.1 m",
         lambda e: pct(e["flat_deck_rate"]), ""),
        ("mean height variation of the deck (solved cases)",
         lambda e: f"{e['mean_roughness_m']:.3f} m", ""),
        ("correction rate (a placed block moved again)", lambda e: pct(e["correction_rate"]), ""),
        ("removal rate (a placed block sent back to staging)",
         lambda e: pct(e["removal_rate"]), ""),
    ]
    header = ["figure", "shipped: 100 hard cases", "shipped: 100 cases, whole task space",
              "7e6 model: hard", "7e6 model: whole task space", "target"]
    rows = [[name, f(ship["hard"]), f(ship["all"]), f(before["hard"]), f(before["all"]), target]
            for name, f, target in figures]
    return rows_to_table(header, rows)


def run_summary(run: str) -> dict:
    path = ROOT / run
    with (path / "progress.csv").open() as handle:
        log = list(csv.DictReader(handle))
    config = json.loads((path / "config.json").read_text())
    branch = path / "branched_from.json"
    parent = json.loads(branch.read_text()) if branch.exists() else None
    last = log[-1]
    evaluated = [r for r in log if r.get("eval_hard_success")]
    final_eval = evaluated[-1] if evaluated and evaluated[-1] is last else None
    start_steps = parent["env_steps"] if parent else 0
    start_wall = parent["wall_clock_s"] if parent else 0.0
    change = []
    if parent:
        old = parent["train_config"]
        for key in sorted(set(config) | set(old)):
            if key in TRIAL_BOOKKEEPING or config.get(key) == old.get(key):
                continue
            value = config.get(key)
            change.append(f"`{key}={json.dumps(value) if isinstance(value, dict) else value}`")
    return {
        "run": run,
        "parent": str(Path(parent["snapshot"]).parent) if parent else "–",
        "change": ", ".join(change) or "–",
        "iterations": int(last["iteration"]) - (parent["iteration"] if parent else 0),
        "env_steps": int(last["env_steps"]),
        "run_steps": int(last["env_steps"]) - start_steps,
        "budget": config["total_steps"],
        "wall_s": float(last["wall_clock_s"]) - start_wall,
        "hard": float(final_eval["eval_hard_success"]) if final_eval else None,
        "material": (float(final_eval["eval_minimal_material_rate"])
                     if final_eval and final_eval.get("eval_minimal_material_rate") else None),
        "flat": (float(final_eval["eval_flat_deck_rate"])
                 if final_eval and final_eval.get("eval_flat_deck_rate") else None),
    }


def table_stages() -> str:
    rows = []
    for number, stage in enumerate(load("docs/results/policy.json")["stages"], 1):
        s = run_summary(stage["run"])
        rows.append([str(number), f"`{s['run']}`", stage["change"], sci(s["env_steps"]),
                     f"{s['wall_s']:,.0f} s",
                     rate(s["hard"]) if s["hard"] is not None else "–", pct(s["material"])])
    total = run_summary(load("docs/results/policy.json")["stages"][-1]["run"])
    total_wall = float(shipped()["wall_clock_s"])
    rows.append(["all", "", "", f"{shipped()['env_steps']:,}", f"{total_wall:,.0f} s "
                 f"({total_wall / 3600:.1f} h)", rate(total["hard"]), pct(total["material"])])
    header = ["stage", "run", "change (training only)", "env steps at its end",
              "training wall-clock", "hard-case success at its end",
              "minimal material at its end"]
    return rows_to_table(header, rows)


def table_trials() -> str:
    runs = sorted(p.parent.relative_to(ROOT).as_posix()
                  for p in (ROOT / "training/trials").glob("*/progress.csv"))
    summaries = sorted((run_summary(r) for r in runs),
                       key=lambda s: (s["env_steps"] - s["run_steps"], s["env_steps"]))
    rows = [[f"`{Path(s['run']).name}`", f"`{s['parent'].removeprefix('training/trials/')}`",
             s["change"],
             f"{sci(s['run_steps'])} ({sci(s['env_steps'])}; budget {sci(s['budget'])})",
             f"{s['wall_s']:,.0f} s", rate(s["hard"]) if s["hard"] is not None else "–",
             pct(s["material"]), pct(s["flat"]) if s["hard"] is not None else "–"]
            for s in summaries]
    header = ["run (`training/trials/`)", "branched from", "change (training only)",
              "env steps run (chain's at its end; budget)", "wall-clock",
              "hard-case success at its end",
              "minimal material", "flat decks"]
    return rows_to_table(header, rows)


def table_policy_vs_oracle() -> str:
    data = load("docs/results/policy.json")["policy_vs_oracle"]
    rows = [[f"{r['size']} ({r['cases']})", f"{r['n'][0]} / {r['n'][1]}",
             f"{r['blocks'][0]:.2f} / {r['blocks'][1]:.2f}",
             f"{pct(r['flat'][0])} / {pct(r['flat'][1])}",
             " / ".join(f"{x:.3f}" for x in r["reward"])] for r in data["rows"]]
    header = ["bridge size (oracle's blocks)", "cases: 7e6 / shipped",
              "blocks: 7e6 / shipped", "flat decks: 7e6 / shipped",
              "reward per step: 7e6 / shipped / oracle"]
    return rows_to_table(header, rows)


# --- Table I and the input scale -----------------------------------------------------------

def table_table1() -> str:
    table = load("training/ablation_ls20/table.json")
    rows = []
    for r in table["rows"]:
        runs = r["runs"]
        steps = sorted({run["env_steps"] for run in runs})
        rows.append([r["variant"], f"{r['paper_mean']:.3f} ± {r['paper_std']:.3f}",
                     f"**{r['mean']:.3f} ± {r['std']:.3f}**",
                     ", ".join(rate(run["success_rate"]) for run in runs),
                     ", ".join(signed(run["mean_excess_blocks"]) for run in runs),
                     f"{r['seeds']} ({', '.join(sci(s) for s in steps)} steps"
                     f"{'' if all(run['finished'] for run in runs) else ', unfinished'})"])
    header = ["variant", "paper (3 seeds, 2e7 steps)", "ours (mean ± std)",
              "ours, per seed", "mean excess blocks over the oracle, per seed",
              "seeds (env steps each)"]
    return (f"Success on {table['episodes']} {table['cases']} cases "
            f"({'deterministic' if table['deterministic'] else 'stochastic'}).\n\n"
            + rows_to_table(header, rows))


def table_length_scale() -> str:
    spec = importlib.util.spec_from_file_location("compare_runs", ROOT / "scripts/compare_runs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    cwd = os.getcwd()
    os.chdir(ROOT)  # the table labels its columns by the run paths as given
    try:
        return module.table([Path("training/ppg_shared_s0"),
                             Path("training/ablation_ls20/ppg_shared_s0")], 10)
    finally:
        os.chdir(cwd)


# --- the robot -----------------------------------------------------------------------------

def bench(name: str) -> dict:
    return load(f"docs/{name}.json")


def random_counts(summary: dict) -> tuple[int, int]:
    standing = summary["random_designs_standing"]
    return round(summary["random_built_rate"] * standing), standing


def paper_widths(summary: dict) -> str:
    return ", ".join(f"{float(w):.2f} {'✓' if ok else '✗'}"
                     for w, ok in summary["paper_widths_built"].items())


def robot_rows(names: list[str]) -> list[list[str]]:
    rows = []
    for name in names:
        s = bench(name)["summary"]
        built, standing = random_counts(s)
        seed = name[-1] if name.endswith(("_seed1", "_seed2")) else "0"
        rows.append([f"`--seed {seed}` (`docs/{name}.json`)", paper_widths(s),
                     fraction(built, standing),
                     f"{ms(s['planning_time_median_s'])} (p90 {ms(s['planning_time_p90_s'])}, "
                     f"{s['moves_planned']} moves)",
                     mm(s["placement_error_median_of_max_m"])])
    return rows


def total_row(names: list[str]) -> list[str]:
    built = standing = 0
    for name in names:
        b, n = random_counts(bench(name)["summary"])
        built, standing = built + b, standing + n
    return ["**all**", "", f"**{fraction(built, standing)}**", "", ""]


ROBOT_HEADER = ["benchmark", "paper widths built standing",
                "random widths: built standing / designs that stand",
                "median planning time per move", "placement error (median of the worst per build)"]


def table_robot_oracle() -> str:
    names = ["robot_builds", "robot_builds_seed1"]
    return rows_to_table(ROBOT_HEADER, robot_rows(names) + [total_row(names)])


def table_robot_policy() -> str:
    out = []
    for title, prefix in (("as designed (`--as-designed`)", "robot_builds_policy_as_designed"),
                          ("with the design check (default)", "robot_builds_policy")):
        names = [prefix + suffix for suffix in SEEDS]
        rows = robot_rows(names) + [total_row(names)]
        out.append(rows_to_table([f"{ROBOT_HEADER[0]}: {title}"] + ROBOT_HEADER[1:], rows))
    sources: dict[str, list[int]] = {}
    for suffix in SEEDS:
        counts = bench("robot_builds_policy" + suffix)["summary"]["random_sources"]
        for key, (b, n) in counts.items():
            sources.setdefault(key, [0, 0])
            sources[key][0] += b
            sources[key][1] += n
    names = {"own": "the policy's own design", "sample": "a sampled design of the policy",
             "fallback": "the oracle's (fallback)"}
    out.append(rows_to_table(["with the design check: where the built design came from",
                              "built standing / designs"],
                             [[names.get(k, k), fraction(b, n)] for k, (b, n) in sources.items()]))
    return "\n\n".join(out)


def table_placement_check() -> str:
    summary = load("docs/placement_tolerance.json")["summary"]
    rows = []
    for key, s in summary.items():
        label = "**all**" if key == "all" else f"`{key}`"
        rows.append([label, f"{s['arm_failed'][0]} of {s['arm_failed'][1]}",
                     f"{s['arm_built'][0]} of {s['arm_built'][1]}",
                     f"{s['oracle'][0]} of {s['oracle'][1]}"])
    header = ["as-designed benchmark", "designs the arm did not build, failing the check",
              "designs the arm built, failing the check",
              "the oracle's designs of the same widths, failing the check"]
    return rows_to_table(header, rows)


# --- the headline (README and docs/RESULTS.md) ---------------------------------------------

def table_design_quality() -> str:
    """Issue 47's targets against the shipped model on the val split."""
    figures = load("docs/results/design_quality.json")
    hard, whole = figures["hard"], figures["all"]
    rows = [
        ["success", rate(hard["success_rate"]), rate(whole["success_rate"]), "≥ 0.95 each"],
        ["flat success (solved, deck variation < d = 0.1 m)", pct(hard["flat_success_rate"]),
         pct(whole["flat_success_rate"]), "≥ 90 %"],
        ["flat success within 1 cm", pct(hard["flat_success_rate_1cm"]),
         pct(whole["flat_success_rate_1cm"]), ""],
        ["minimal material (solved with ≤ the oracle's blocks)",
         pct(hard["minimal_material_rate"]), pct(whole["minimal_material_rate"]), "≥ 90 %"],
        ["robust (solved, passes the arm's margin check)", pct(hard["robust_rate"]),
         pct(whole["robust_rate"]), "the arm builds ≥ 95 %"],
    ]
    return rows_to_table(["figure (val split, 100 cases)", "hard cases", "whole task space",
                          "target"], rows)


DESIGNER_COLUMNS = ["success", "flat success", "minimal material", "robust",
                    "design s (median)", "design s (max)"]


def designer_rows(figures: dict) -> list[tuple[str, dict]]:
    """`benchmarks/search_designer.py`'s rows: one per designer, by name (its per-case
    `designs` are not a row)."""
    return [(name, row) for name, row in figures.items()
            if isinstance(row, dict) and "success_rate" in row]


def designer_cells(row: dict) -> list[str]:
    """A designer's case count, then DESIGNER_COLUMNS."""
    return [str(row["cases"]), rate(row["success_rate"]), pct(row["flat_success_rate"]),
            pct(row["minimal_material_rate"]), pct(row["robust_rate"]),
            f"{row['design_seconds_median']:.1f}", f"{row['design_seconds_max']:.1f}"]


def table_search() -> str:
    """The policy alone and with design-time search, on val cases."""
    figures = load("docs/results/search_val_hard.json")
    rows = [[name, *designer_cells(row)] for name, row in designer_rows(figures)]
    return rows_to_table([f"designer ({figures['split']} {figures['cases']} cases)", "cases",
                          *DESIGNER_COLUMNS], rows)


# The design-quality runs' policies alone and with lookahead (`benchmarks/search_designer.py
# --lookahead W`): the JSON of each on val hard and whole-space cases.
LOOKAHEAD_FILES = ("docs/results/lookahead_val_{cases}.json",
                   "docs/results/lookahead_sealed_b100_val_{cases}.json",
                   "docs/results/lookahead_sealed_b100_it165_val_{cases}.json")


def table_lookahead() -> str:
    """The design-quality runs' policies alone and with lookahead, on val hard and
    whole-space cases."""
    rows = []
    for pattern in LOOKAHEAD_FILES:
        for cases in ("hard", "all"):
            figures = load(pattern.format(cases=cases))
            run = Path(figures["checkpoint"]).parent.name
            policy = f"{run}, iteration {figures['iteration']} ({sci(figures['env_steps'])})"
            kind = {"hard": "hard", "all": "whole space"}[cases]
            rows += [[policy, name, kind, *designer_cells(row)]
                     for name, row in designer_rows(figures)]
    return rows_to_table(["policy (steps)", "designer", "val cases", "count",
                          *DESIGNER_COLUMNS], rows)


QUALITY_RUNS = "training/design_quality"
QUALITY_PRESET = "configs/design_quality.json"
QUALITY_STEP = 25  # iterations between the rows compared at equal steps (the snapshots')


def quality_change(config: dict) -> str:
    """What a design-quality run changes from the preset, in words ("the preset": nothing):
    every training field it sets otherwise than the preset does (its defaults included), the
    step budget and the bookkeeping aside."""
    from bridgecraft.agents.train_config import TrainConfig, describe_stages

    preset = TrainConfig.from_dict(json.loads((ROOT / QUALITY_PRESET).read_text())).to_dict()
    run = TrainConfig.from_dict(config).to_dict()
    changed = []
    for key in sorted(run):
        if key in TRIAL_BOOKKEEPING or run[key] == preset[key]:
            continue
        if key == "stages":
            changed.append(describe_stages(run[key]).removeprefix(" then "))
        elif isinstance(run[key], dict) and isinstance(preset[key], dict):
            # A nested config (the task): the fields it changes, not all of it.
            changed += [f"{field} {json.dumps(run[key][field])}" for field in sorted(run[key])
                        if run[key][field] != preset[key].get(field)]
        else:
            changed.append(f"{key} {json.dumps(run[key])}")
    return ", ".join(changed) or "the preset"


def table_quality_rows() -> str:
    """Issue 47's ablation rows: every design-quality run's periodic evaluation (val hard
    cases) every QUALITY_STEP iterations and at its latest, with training success and p. A
    run branched from another's snapshot shows its own iterations only (the rows before are
    its parent's)."""
    rows = []
    for run_dir in sorted(path.parent for path in (ROOT / QUALITY_RUNS).glob("*/progress.csv")):
        config = json.loads((run_dir / "config.json").read_text())
        with (run_dir / "progress.csv").open() as handle:
            progress = list(csv.DictReader(handle))
        change = quality_change(config)
        start = 0
        if (run_dir / "branched_from.json").exists():
            parent = json.loads((run_dir / "branched_from.json").read_text())
            start = parent["iteration"]
            snapshot = Path(parent["snapshot"])  # <run>/snapshots/<file> or <run>/<file>
            source = (snapshot.parents[1] if snapshot.parent.name == "snapshots"
                      else snapshot.parent).name
            change = f"{change}; branched from {source} at {start}"
        evaluated = [r for r in progress
                     if r.get("eval_hard_success") and int(r["iteration"]) > start]
        shown = [r for r in evaluated if int(r["iteration"]) % QUALITY_STEP == 0]
        if evaluated and evaluated[-1] not in shown:
            shown.append(evaluated[-1])
        for row in shown:
            recent = [float(r["episode_success"])
                      for r in progress[max(0, int(row["iteration"]) - 5):int(row["iteration"])]]
            rows.append([run_dir.name, change, row["iteration"],
                         sci(float(row["env_steps"])), rate(float(row["eval_hard_success"])),
                         rate(float(row["eval_flat_success_rate"]))
                         if row.get("eval_flat_success_rate") else "–",
                         rate(float(row["eval_sealed_success_rate"]))
                         if row.get("eval_sealed_success_rate") else "–",
                         pct(float(row["eval_minimal_material_rate"])
                             if row["eval_minimal_material_rate"] else None),
                         rate(float(row["eval_robust_rate"])) if row.get("eval_robust_rate")
                         else "–",
                         rate(sum(recent) / len(recent)), f"{float(row['hard_case_prob']):.2f}"])
    return rows_to_table(["run", "changed from the preset", "iteration", "env steps",
                          "success, val hard", "flat success", "sealed success",
                          "minimal material (solved)",
                          "robust", "training success (5 it.)", "p"], rows)


def table_headline() -> str:
    ev = shipped()["evaluation"]
    extra = load("docs/results/policy.json")
    targets = extra["targets"]
    table1 = load("training/ablation_ls20/table.json")["rows"]
    hard, whole = ev["hard"], ev["all"]

    def robot_total(prefix: str, suffixes=SEEDS) -> tuple[int, int, str]:
        built = standing = 0
        papers = []
        for suffix in suffixes:
            s = bench(prefix + suffix)["summary"]
            b, n = random_counts(s)
            built, standing = built + b, standing + n
            papers.append(sum(s["paper_widths_built"].values()))
        return built, standing, f"paper widths {min(papers)}/3"

    last_stage = extra["stages"][-1]["run"]
    with (ROOT / last_stage / "progress.csv").open() as handle:
        log = list(csv.DictReader(handle))
    start = json.loads((ROOT / last_stage / "branched_from.json").read_text())["iteration"]
    flats = [float(r["eval_flat_deck_rate"]) for r in log
             if int(r["iteration"]) > start and r.get("eval_flat_deck_rate")]
    flat_range = f"{round(100 * min(flats))}–{round(100 * max(flats))} %"
    ob, on, op = robot_total("robot_builds", ("", "_seed1"))
    db, dn, dp = robot_total("robot_builds_policy_as_designed")
    cb, cn, cp = robot_total("robot_builds_policy")
    failed = [f"{float(w):.2f} m" for w, ok in
              bench("robot_builds_policy")["summary"]["paper_widths_built"].items() if not ok]
    i1 = " · ".join(f"{r['variant']} {r['mean']:.3f}" for r in table1)
    p1 = " · ".join(f"{r['paper_mean']:.3f}" for r in table1)
    robot_target = f"≥ {pct(targets['robot_built_rate'])}"
    rows = [
        ["shipped policy: success on the 100 hard cases", f"**{rate(hard['success_rate'])}**",
         f"≥ {targets['hard_success_rate']:.2f}; paper (PPG shared, 2e7 steps) "
         f"{table1[0]['paper_mean']:.3f}", f"`{EVALUATE} --cases hard`"],
        ["shipped policy: success over the whole task space", f"**{rate(whole['success_rate'])}**",
         "", f"`{EVALUATE} --cases all`"],
        ["shipped policy: minimal material (solved hard cases with ≤ the oracle's blocks)",
         f"**{minimal(hard)}**", f"≥ {pct(targets['hard_minimal_material_rate'])}",
         f"`{EVALUATE} --cases hard`"],
        ["shipped policy: flat decks on the hard cases", f"**{pct(hard['flat_deck_rate'])}** "
         f"(its last stage's periodic evaluations: {flat_range}); the rest are ramps of tilted "
         "blocks", "the oracle: 100 %", f"`{EVALUATE} --cases hard`"],
        ["Table I, 5e6 steps, 3 seeds: mean hard-case success", i1, f"paper (2e7 steps): {p1}",
         "`.venv/bin/bridgecraft ablation --out training/ablation_ls20 --report-only "
         "--total-steps 5000000 --set length_scale=20`"],
        ["robot: oracle designs built standing (40 random widths)",
         f"**{fraction(ob, on)}**, {op}", robot_target, f"`{ROBOT}`, and with `--seed 1`"],
        ["robot: shipped policy's designs, as designed (59 that stand)",
         f"**{fraction(db, dn)}**, {dp}", robot_target,
         f"`{ROBOT} --designer policy --as-designed`, and with `--seed 1`, `--seed 2`"],
        ["robot: shipped policy's designs, with the design check",
         f"**{fraction(cb, cn)}**, {cp} ({', '.join(failed)} ✗)", robot_target,
         f"`{ROBOT} --designer policy`, and with `--seed 1`, `--seed 2`"],
    ]
    return rows_to_table(["figure", "measured", "target / paper", "command"], rows)


TABLES = {
    "headline": table_headline,
    "policy": table_policy,
    "stages": table_stages,
    "trials": table_trials,
    "policy-vs-oracle": table_policy_vs_oracle,
    "table1": table_table1,
    "length-scale": table_length_scale,
    "robot-oracle": table_robot_oracle,
    "robot-policy": table_robot_policy,
    "placement-check": table_placement_check,
    "design-quality": table_design_quality,
    "search": table_search,
    "lookahead": table_lookahead,
    "quality-rows": table_quality_rows,
}


def render(text: str, cache: dict[str, str]) -> str:
    def replace(match: re.Match) -> str:
        name = match["name"]
        if name not in TABLES:
            raise SystemExit(f"unknown table {name!r}; known: {', '.join(TABLES)}")
        if name not in cache:
            cache[name] = TABLES[name]()
        return f"{match.group(1)}{cache[name]}\n{match.group(4)}"
    return MARKER.sub(replace, text)


def pages() -> list[Path]:
    found = []
    for pattern in PAGES:
        found += sorted(ROOT.glob(pattern))
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if a page's tables are out of date")
    args = parser.parse_args()
    cache: dict[str, str] = {}
    stale = []
    for page in pages():
        text = page.read_text()
        new = render(text, cache)
        if new != text:
            stale.append(page.relative_to(ROOT).as_posix())
            if not args.check:
                page.write_text(new)
    if args.check:
        if stale:
            print("out of date (run scripts/results_tables.py):", ", ".join(stale))
            return 1
        print("all results tables are up to date")
        return 0
    print("rewrote:", ", ".join(stale) if stale else "nothing (all up to date)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
