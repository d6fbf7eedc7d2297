"""Whether two runs of `benchmarks/robot_builds.py` built the same bridges, timings aside.

    .venv/bin/python benchmarks/compare_builds.py OLD.json NEW.json

Run the benchmark on old and new code on the same machine (old code with
`PYTHONPATH=<old checkout>`), then compare: every figure but the wall-clock ones (build
seconds, planning times) must be equal, and so must the number of moves planned per build.
The builds are deterministic on one machine, so equal placement errors (to the last bit of the
float) mean equal builds. Exits 1 and names the first difference otherwise.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

WALL_CLOCK = {"wall_s", "planning_times_s", "planning_time_median_s", "planning_time_p90_s"}


def without_wall_clock(value):
    if isinstance(value, dict):
        return {k: without_wall_clock(v) for k, v in value.items() if k not in WALL_CLOCK}
    if isinstance(value, list):
        return [without_wall_clock(v) for v in value]
    return value


def first_difference(old, new, path: str = "") -> str | None:
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(old.keys() | new.keys()):
            if key not in old or key not in new:
                return f"{path}.{key}: only in {'new' if key not in old else 'old'}"
            found = first_difference(old[key], new[key], f"{path}.{key}")
            if found:
                return found
        return None
    if isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            return f"{path}: {len(old)} items vs {len(new)}"
        for index, (a, b) in enumerate(zip(old, new)):
            found = first_difference(a, b, f"{path}[{index}]")
            if found:
                return found
        return None
    return None if old == new else f"{path}: {old!r} vs {new!r}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", help="robot_builds.py --json output of the old code")
    parser.add_argument("new", help="robot_builds.py --json output of the new code")
    args = parser.parse_args()
    old, new = (json.loads(Path(path).read_text()) for path in (args.old, args.new))
    moves = [(len(a["planning_times_s"]), len(b["planning_times_s"]))
             for a, b in zip(old["builds"], new["builds"])]
    difference = first_difference(without_wall_clock(old), without_wall_clock(new))
    if difference is None and any(a != b for a, b in moves):
        difference = f"moves planned per build: {[a for a, _ in moves]} vs {[b for _, b in moves]}"
    if difference:
        print(f"different: {difference}")
        return 1
    print(f"same builds: {len(new['builds'])} builds, {sum(b for _, b in moves)} moves planned, "
          f"every figure but the wall-clock ones equal")
    return 0


if __name__ == "__main__":
    sys.exit(main())
