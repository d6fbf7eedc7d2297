"""Time the placement-error check on two checkouts, alternately, in one run.

    .venv/bin/python benchmarks/replay_speed.py --baseline OLD_CHECKOUT [--code-root NEW]
        [--rounds 5] [--repeats 2]

Times `tolerates_placement_errors` and `placement_tolerance` on the oracle's 0.22 and 0.32 m
structures and on the shipped policy's 0.396 m structure (leaning blocks), each checkout in
its own subprocess (`PYTHONPATH=<checkout>`), the two taking turns round by round so that
the machine's load falls on both alike. Prints per case the median seconds of each, their
ratio, the answers (they must agree) and how many MuJoCo scene models each call compiled.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

# The shipped policy's 0.396 m structure (tests/test_margins.py): its leaning blocks make
# replays settle longer than the oracle's decks and pillars do.
POLICY_GAP, POLICY_CENTER = 0.39625566574424986, -0.014220480329092976
POLICY_STRUCTURE = [(0, -0.07098, 0.05982, 90.0), (1, 0.10124, 0.05986, 90.0),
                    (2, -0.07032, 0.14459, 0.0), (5, -0.18255, 0.17014, 28.017),
                    (3, 0.05101, 0.16790, -25.384), (4, 0.17171, 0.16727, -24.154)]
ORACLE_GAPS = (0.22, 0.32)
CHECKS = ("tolerates_placement_errors", "placement_tolerance")


def worker(repeats: int) -> dict:
    """In the checkout on PYTHONPATH: per case and check, seconds per call, models compiled
    per call and the answer."""
    import bridgecraft
    from bridgecraft.blueprint import Instruction
    from bridgecraft.config import SceneConfig
    from bridgecraft.design import design
    from bridgecraft.design.structure import final_structure
    from bridgecraft.sim import scene as scene_lib

    try:
        from bridgecraft.design import tolerance
    except ImportError:  # before issue 46 the check lived with the robot
        from bridgecraft.robot import tolerance

    compiled, compiled_in_process = [0], [0]
    build_model = scene_lib.build_model

    def counting_build_model(config):
        compiled[0] += 1
        compiled_in_process[0] += 1
        return build_model(config)

    scene_lib.build_model = counting_build_model  # the simulator looks it up on the module
    scene = SceneConfig()
    cases = {f"oracle {gap:.2f} m": (final_structure(design(gap, 0.0, scene), scene, gap),
                                     gap, 0.0) for gap in ORACLE_GAPS}
    cases[f"policy {POLICY_GAP:.3f} m"] = ([Instruction(*i) for i in POLICY_STRUCTURE],
                                           POLICY_GAP, POLICY_CENTER)
    figures = {}
    for name, (structure, gap, center) in cases.items():
        for check in CHECKS:
            seconds, models = [], []
            for _ in range(repeats):
                compiled[0] = 0
                start = time.perf_counter()
                answer = getattr(tolerance, check)(structure, scene, gap, center)
                seconds.append(time.perf_counter() - start)
                models.append(compiled[0])
            figures[f"{name} | {check}"] = {"seconds": seconds, "models": models,
                                            "answer": answer, "blocks": len(structure)}
    return {"bridgecraft": bridgecraft.__file__, "figures": figures,
            "models_in_process": compiled_in_process[0]}


def run_worker(code_root: str, repeats: int) -> dict:
    env = dict(os.environ, PYTHONPATH=code_root)
    command = [sys.executable, str(Path(__file__).resolve()), "--worker",
               "--repeats", str(repeats)]
    output = subprocess.run(command, env=env, cwd=code_root, check=True, capture_output=True,
                            text=True).stdout
    return json.loads(output)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="checkout of the old code (required)")
    parser.add_argument("--code-root", default=str(Path(__file__).resolve().parents[1]),
                        help="checkout of the new code (default: this one)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=2, help="calls per case and round")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.repeats)))
        return
    if args.baseline is None:
        parser.error("--baseline is required")
    roots = {"old": str(Path(args.baseline).resolve()), "new": str(Path(args.code_root).resolve())}
    runs: dict[str, list[dict]] = {"old": [], "new": []}
    for round_index in range(args.rounds):
        order = ("old", "new") if round_index % 2 == 0 else ("new", "old")
        for label in order:
            runs[label].append(run_worker(roots[label], args.repeats))
    for label in runs:
        print(f"{label}: {runs[label][0]['bridgecraft']}, models compiled per process "
              f"(structures and every call): {runs[label][0]['models_in_process']}")
    print(f"{args.rounds} rounds x {args.repeats} calls, medians in seconds")
    print(f"{'case | check':58} {'blocks':>6} {'old s':>8} {'new s':>8} {'new/old':>8} "
          f"{'models old':>10} {'new':>4}  answers")
    for case in runs["old"][0]["figures"]:
        per = {label: [run["figures"][case] for run in runs[label]] for label in runs}
        median = {label: statistics.median(s for f in per[label] for s in f["seconds"])
                  for label in per}
        models = {label: sorted({m for f in per[label] for m in f["models"]}) for label in per}
        answers = {label: {json.dumps(f["answer"]) for f in per[label]} for label in per}
        agree = "same" if answers["old"] == answers["new"] and len(answers["old"]) == 1 \
            else f"DIFFER {answers}"
        print(f"{case:58} {per['old'][0]['blocks']:>6} {median['old']:8.3f} "
              f"{median['new']:8.3f} {median['new'] / median['old']:8.2f} "
              f"{','.join(map(str, models['old'])):>10} "
              f"{','.join(map(str, models['new'])):>4}  {agree}")


if __name__ == "__main__":
    main()
