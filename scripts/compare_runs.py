"""Two or more training runs side by side at the same env steps, as a Markdown table.

    .venv/bin/python scripts/compare_runs.py training/ppg_shared_s0 \
        training/ablation_ls20/ppg_shared_s0

One row every `--every` iterations (5, the default `eval_every`) and one for the last
iteration that all runs have reached: the deterministic hard-case evaluation logged at that
iteration ("-" where the run did not evaluate there: runs from before the periodic evaluation,
or an `--every` that is not a multiple of the run's `eval_every`), and the training columns
averaged over the iterations since the previous row, so that one noisy iteration does not
decide a comparison. Columns are labelled by the run paths given. The runs must log the
same env steps per iteration.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

TRAINING_COLUMNS = (("episode_success", "train success"), ("episode_return", "train return"),
                    ("hard_success_rate", "train hard success"))
EVAL_COLUMN = "eval_hard_success"


def read(run: Path) -> list[dict]:
    with (run / "progress.csv").open() as handle:
        return list(csv.DictReader(handle))


def window_mean(rows: list[dict], start: int, stop: int, column: str) -> float:
    values = [float(r[column]) for r in rows[start:stop] if r.get(column) not in (None, "")]
    return sum(values) / len(values) if values else float("nan")


def table(runs: list[Path], every: int) -> str:
    logs = [read(run) for run in runs]
    length = min(len(log) for log in logs)
    steps = [[r["env_steps"] for r in log[:length]] for log in logs]
    if any(s != steps[0] for s in steps):
        raise SystemExit("the runs log different env steps per iteration; not comparable")
    marks = sorted(set(range(every - 1, length, every)) | {length - 1})
    header = ["env steps"] + [f"{name} ({run})" for run in runs
                              for name in ("eval hard",
                                           *(title for _, title in TRAINING_COLUMNS))]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    previous = 0
    for mark in marks:
        cells = [f"{int(logs[0][mark]['env_steps']):.3g}"]
        for log in logs:
            evaluation = log[mark].get(EVAL_COLUMN)
            cells.append(f"{float(evaluation):.2f}" if evaluation not in (None, "") else "-")
            cells += [f"{window_mean(log, previous, mark + 1, column):.3f}"
                      for column, _ in TRAINING_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
        previous = mark + 1
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--every", type=int, default=5, help="iterations per row")
    args = parser.parse_args()
    if args.every < 1:
        raise SystemExit(f"--every must be >= 1, got {args.every}")
    print(table(args.runs, args.every))


if __name__ == "__main__":
    main()
