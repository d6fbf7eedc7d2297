"""How well the placement-error check (`design/tolerance.py`) predicts the arm's failures.

    .venv/bin/python benchmarks/placement_tolerance.py [--json docs/placement_tolerance.json]
        [BENCHMARK.json ...]  (default: docs/robot_builds_policy_as_designed*.json)

Each input is a run of `benchmarks/robot_builds.py --designer policy --as-designed`: the arm
built the policy's own design on each width. Each random width's design is made again (the
design simulator is deterministic) and checked, and so is the oracle's design of the same
width, which the arm builds on every width of the oracle's benchmarks. Prints, per input and
in all, [failing the check, designs] among the policy's designs that the arm did not build
and that it built, and among the oracle's designs.
"""

from __future__ import annotations

import argparse
import glob
import json

from robot_builds import PAPER_WIDTHS  # the benchmark's first rows; its random widths follow

from bridgecraft.config import SceneConfig
from bridgecraft.designers import OracleDesigner, make_design
from bridgecraft.designers.policy import PolicyDesigner
from bridgecraft.shipped import shipped_model_path


def tolerant(designer, width: float, center: float, scene: SceneConfig) -> bool | None:
    """Whether the designer's structure tolerates the errors; None where it does not stand."""
    design = make_design(width, center, designer, scene=scene)
    return design.tolerant if design.outcome.success else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("benchmarks", nargs="*")
    parser.add_argument("--checkpoint", default=str(shipped_model_path()))
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    paths = args.benchmarks or sorted(glob.glob("docs/robot_builds_policy_as_designed*.json"))
    scene, policy = SceneConfig(), PolicyDesigner(args.checkpoint)
    rows = []
    for path in paths:
        with open(path) as handle:
            builds = json.load(handle)["builds"][len(PAPER_WIDTHS):]
        for build in builds:
            source = build.get("choice", {}).get("source", "own")  # older runs: no choice
            if source != "own":
                parser.error(f"{path} built a {source!r} design at width {build['width']}: "
                             f"give runs made with --as-designed")
            if not build["design_success"]:
                continue
            width, center = build["width"], build["center"]
            rows.append({"benchmark": path, "width": width, "center": center,
                         "arm_built": bool(build["success"]),
                         "policy_tolerant": tolerant(policy, width, center, scene),
                         "oracle_tolerant": tolerant(OracleDesigner(), width, center, scene)})
            print(json.dumps(rows[-1]), flush=True)
    summary = {path: _confusion([r for r in rows if r["benchmark"] == path]) for path in paths}
    summary["all"] = _confusion(rows)
    print(json.dumps(summary, indent=2))
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"summary": summary, "designs": rows}, handle, indent=2)


def _confusion(rows: list[dict]) -> dict:
    """[designs failing the check, designs] among those the arm did and did not build, and
    among the oracle's designs of the same widths."""
    def failing(selected, key):
        return [sum(r[key] is not True for r in selected), len(selected)]
    return {"arm_failed": failing([r for r in rows if not r["arm_built"]], "policy_tolerant"),
            "arm_built": failing([r for r in rows if r["arm_built"]], "policy_tolerant"),
            "oracle": failing(rows, "oracle_tolerant")}


if __name__ == "__main__":
    main()
