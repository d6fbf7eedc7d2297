"""How well the margin check (`design/robustness.py`) predicts what the arm builds, beside the
older placement-error check (`design/tolerance.py`).

    .venv/bin/python benchmarks/robust_agreement.py [--json docs/robust_agreement.json]

Each input is a committed run of `benchmarks/robot_builds.py`: the oracle's (the arm built
every design) and the shipped policy's `--as-designed` runs (the arm built its own design on
each width). The arm is not run again: each random width's design is made again (the design
simulator is deterministic), the structure the arm built is taken from it
(`buildable_structure`, as `make_design` does) and both checks judge it against the arm's
committed outcome. Only designs that stand in the design simulator count, as in the robot
benchmark. Reports, per input, per designer and development / held-out split, and in all, a
confusion matrix (robust & built, robust & not built, not robust & built, not robust & not
built), accuracy, and precision / recall for "built"; the same for the old check beside it.

The check's definition was iterated on seeds 0 and 1 (`HELD_OUT` is not among them).
"""

from __future__ import annotations

import argparse
import json
import time

from robot_builds import PAPER_WIDTHS  # the benchmark's first rows; its random widths follow

from bridgecraft.config import SceneConfig
from bridgecraft.design.robustness import robust_margin, structure_is_robust
from bridgecraft.designers import OracleDesigner, make_design
from bridgecraft.shipped import shipped_model_path

INPUTS = (("docs/robot_builds.json", "oracle"), ("docs/robot_builds_seed1.json", "oracle"),
          ("docs/robot_builds_policy_as_designed.json", "policy"),
          ("docs/robot_builds_policy_as_designed_seed1.json", "policy"),
          ("docs/robot_builds_policy_as_designed_seed2.json", "policy"))
HELD_OUT = ("docs/robot_builds_policy_as_designed_seed2.json",)  # first judged once frozen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=str(shipped_model_path()))
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    from bridgecraft.designers.policy import PolicyDesigner  # torch only here

    scene = SceneConfig()
    designers = {"oracle": OracleDesigner(), "policy": PolicyDesigner(args.checkpoint)}
    rows = []
    for path, designer in INPUTS:
        with open(path) as handle:
            builds = json.load(handle)["builds"][len(PAPER_WIDTHS):]
        for build in builds:
            if build.get("choice", {}).get("source", "own") != "own":
                parser.error(f"{path} built another design than its designer's own at width "
                             f"{build['width']}: give runs made with --as-designed")
            if not build["design_success"]:
                continue
            width, center = build["width"], build["center"]
            design = make_design(width, center, designers[designer], scene=scene)
            start = time.perf_counter()
            robust = design.outcome.success and structure_is_robust(design.structure, scene,
                                                                    width, center)
            seconds = time.perf_counter() - start
            rows.append({"benchmark": path, "designer": designer, "width": width,
                         "center": center, "blocks": len(design.structure),
                         "held_out": path in HELD_OUT, "arm_built": bool(build["success"]),
                         "robust": bool(robust), "check_s": round(seconds, 4),
                         "margin": robust_margin(design.structure, scene, width, center),
                         "old_check": bool(design.tolerant)})
            print(json.dumps(rows[-1]), flush=True)
    summary = {path: _agreement([r for r in rows if r["benchmark"] == path])
               for path, _ in INPUTS}
    for designer in designers:
        for split, held in (("seeds 0-1", False), ("held out (seed 2)", True)):
            selected = [r for r in rows if r["designer"] == designer and r["held_out"] == held]
            if selected:
                summary[f"{designer}, {split}"] = _agreement(selected)
        summary[f"{designer}, all"] = _agreement([r for r in rows if r["designer"] == designer])
    summary["all"] = _agreement(rows)
    times = sorted(r["check_s"] for r in rows)
    timing = {"median_s": times[len(times) // 2], "max_s": times[-1],
              "max_blocks": max(r["blocks"] for r in rows)}
    print(json.dumps({"summary": summary, "check_time": timing}, indent=2))
    if args.json:
        notes = ("The margin check's definition (design/robustness.py) was iterated on the "
                 "seed 0 and seed 1 runs; the policy's seed 2 run is held out (judged once, "
                 "after the definition was frozen). 'robust' and 'old_check' are judged on "
                 "the structure the arm built; 'built' is the arm's committed outcome.")
        with open(args.json, "w") as handle:
            json.dump({"notes": notes, "summary": summary, "check_time": timing,
                       "designs": rows}, handle, indent=2)
            handle.write("\n")


def _agreement(rows: list[dict]) -> dict:
    """The margin check and the old check against the arm's outcome on `rows`."""
    return {"designs": len(rows), "built": sum(r["arm_built"] for r in rows),
            "robust": _confusion(rows, "robust"), "old_check": _confusion(rows, "old_check")}


def _confusion(rows: list[dict], key: str) -> dict:
    """Confusion matrix of `key` (predicting "built") against the arm, with accuracy and
    precision / recall for "built" (None where undefined)."""
    def count(predicted: bool, built: bool) -> int:
        return sum(r[key] == predicted and r["arm_built"] == built for r in rows)

    hit, false_alarm = count(True, True), count(True, False)
    miss, rejected = count(False, True), count(False, False)
    return {"robust_built": hit, "robust_not_built": false_alarm,
            "not_robust_built": miss, "not_robust_not_built": rejected,
            "accuracy": _ratio(hit + rejected, len(rows)),
            "precision_built": _ratio(hit, hit + false_alarm),
            "recall_built": _ratio(hit, hit + miss)}


def _ratio(numerator: int, denominator: int) -> float | None:
    return round(numerator / denominator, 3) if denominator else None


if __name__ == "__main__":
    main()
