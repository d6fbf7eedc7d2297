"""Command line: `bridgecraft design | build | demo | train | evaluate | ablation | plot | bench`.

This module parses the command line and prints; what each command does is in
`bridgecraft.commands`. Bad input ends with one line on stderr that names the value and the
valid range, and exit status 2; nothing is written before the input has been checked.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bridgecraft.config import SceneConfig
from bridgecraft.env.tasks import EVAL_EPISODES, SEED_BITS, SPLITS

EXIT_BAD_INPUT = 2
EXIT_NO_DESIGN = 1  # `design`: the oracle has no design with the blocks offered
SHIPPED = "the shipped model, models/ppg_shared.pt"
# bridgecraft.agents.device.DEVICES, spelt out: importing it would load torch for every command.
DEVICES = ("auto", "cpu", "cuda")


class BadInput(ValueError):
    """User input the command refuses: reported as one line, no traceback."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own usage errors: one line too
        raise BadInput(message)


def _width(text: str) -> float:
    """A number; its range depends on the blocks offered (`_blocks_scene` checks it)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in metres, got {text!r}") from None


def _block_count(text: str) -> int:
    from bridgecraft.config import MAX_BLOCKS

    return _whole_number(text, 1, MAX_BLOCKS)


def _block_sizes(text: str):
    from bridgecraft.commands.blocks import parse_block_sizes

    try:
        return parse_block_sizes(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _add_blocks(command: argparse.ArgumentParser) -> None:
    from bridgecraft.commands.blocks import BLOCK_SIZES_HELP, BLOCKS_HELP

    command.add_argument("--blocks", type=_block_count, metavar="N", help=BLOCKS_HELP)
    command.add_argument("--block-sizes", type=_block_sizes, metavar="SPEC",
                         help=BLOCK_SIZES_HELP)


def _blocks_scene(args) -> SceneConfig:
    """The scene of --blocks and --block-sizes (`mixed` drawn from --seed), with --width
    checked against what its blocks can span and the action grid's y range holds."""
    from bridgecraft.commands.blocks import block_spec, scene_for
    from bridgecraft.config import TaskConfig
    from bridgecraft.sim.physics import describe_lengths

    scene = scene_for(block_spec(args.blocks, args.block_sizes), args.seed)
    grid = TaskConfig().y_grid
    span, reach = scene.max_span(), grid.high - grid.low
    if scene.unit_blocks:
        why = f"what {scene.num_blocks} blocks of {scene.block_length} m can span"
    else:
        why = f"what {scene.num_blocks} blocks of {describe_lengths(scene)} can span"
    if reach < span:
        span, why = reach, "the widest valley the action grid's y range holds"
    if not 0 < args.width <= span + 1e-9:
        raise BadInput(f"argument --width: must be in (0, {span:.2f}] m ({why}), got "
                       f"{args.width}")
    return scene


def _whole_number(text: str, low: int, high: int | None = None) -> int:
    """`text` as an int in [low, high] (no upper bound without `high`), else one clear error."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < low or (high is not None and value > high):
        valid = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise argparse.ArgumentTypeError(f"must be {valid}, got {value}")
    return value


def _seed(text: str) -> int:
    return _whole_number(text, 0)  # numpy's and Gymnasium's seeds are non-negative


def _candidates(text: str) -> int:
    from bridgecraft.designers.search import MAX_CANDIDATES

    return _whole_number(text, 0, MAX_CANDIDATES)


def _lookahead_width(text: str) -> int:
    from bridgecraft.designers.lookahead import MAX_WIDTH

    return _whole_number(text, 0, MAX_WIDTH)


def _add_gap(command: argparse.ArgumentParser) -> None:
    command.add_argument("--width", type=_width, required=True,
                         help="gap between the cliffs in metres: in (0, what the blocks can "
                              "span], 0.48 for the paper's 7 blocks, at most 0.70 (the action "
                              "grid's y range)")
    command.add_argument("--center", type=float, default=0.0,
                         help="y of the gap's middle in metres (default 0); the gap's edges "
                              "must lie on the action grid's y range")
    command.add_argument("--designer",
                         help="policy (the shipped trained model, or --checkpoint) or oracle "
                              "(default: the policy where a shipped model fits the blocks, "
                              "today blocks all 0.12 m long; else the oracle)")
    command.add_argument("--checkpoint", type=Path,
                         help=f"model or checkpoint of the policy (default: {SHIPPED})")


def _add_ray(command: argparse.ArgumentParser, what: str) -> None:
    command.add_argument("--ray", nargs="?", const="auto", metavar="ADDRESS",
                         help=f"{what} on a Ray cluster: ADDRESS is its head's HOST:PORT (as "
                              "`ray start --head` prints it), 'local' starts Ray on this "
                              "machine, and a bare --ray joins the cluster `ray start` runs "
                              "here (or $RAY_ADDRESS). Needs pip install "
                              "'bridgecraft[distributed]'")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="bridgecraft", description="Design and build bridges with no "
                     "blueprint.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    design = commands.add_parser("design", help="design a bridge for one cliff distance")
    _add_gap(design)
    _add_blocks(design)
    design.add_argument("--stochastic", action="store_true", help="sample the policy")
    design.add_argument("--seed", type=_seed, default=0,
                        help="seed of the episode and of the policy's samples (default 0)")
    design.add_argument("--search", type=_candidates, default=0, metavar="K",
                        help="the best of K designs of the policy (its deterministic one and "
                             "K - 1 samples, seeded --seed + 1 ...), judged in the design "
                             "simulator (default 0: the deterministic design alone)")
    design.add_argument("--lookahead", type=_lookahead_width, default=0, metavar="W",
                        help="rollout search: at each of the first steps, the policy's W "
                             "most probable actions with distinct outcomes, each followed by "
                             "the policy's own design, judged in the design simulator (W in "
                             "[0, 16], 4 the measured choice; default 0: off)")
    design.add_argument("--image", type=Path, help="PNG of the final scene")
    design.add_argument("--video", type=Path, help="GIF or MP4, one frame per instruction")
    design.add_argument("--json", action="store_true", help="print one JSON object")

    demo = commands.add_parser("demo", help="the main job: design the paper's three bridges "
                               "and write a picture of each")
    demo.add_argument("--out", type=Path, default=Path("out"),
                      help="directory of the pictures (default: out)")

    build = commands.add_parser("build", help="design (or load) a blueprint and build it with "
                                "the simulated Jaco arm")
    _add_gap(build)
    _add_blocks(build)
    build.add_argument("--blueprint", type=Path, help="JSON list of {block, y, z, angle}")
    build.add_argument("--as-designed", action="store_true",
                       help="build the policy's own design even where it does not tolerate "
                            "the arm's placement errors (default: a sampled one that does, or "
                            "the oracle's)")
    build.add_argument("--lookahead", type=_lookahead_width, default=0, metavar="W",
                       help="the policy's design by rollout search, as `design --lookahead W` "
                            "(W in [0, 16]; default 0: off)")
    build.add_argument("--seed", type=_seed, default=0,
                       help="seed of the design episode and of the arm's errors (default 0)")
    build.add_argument("--image", type=Path, help="PNG of the built bridge")
    build.add_argument("--video", type=Path, help="GIF or MP4 of the construction")
    build.add_argument("--json", action="store_true", help="print one JSON object")

    train = commands.add_parser("train", help="train a blueprint policy (PPG or PPO)")
    train.add_argument("--algo", choices=["ppg", "ppo"], help="learning algorithm (default ppg)")
    train.add_argument("--arch", choices=["shared", "dual"],
                       help="one network for policy and value, or two (default shared)")
    train.add_argument("--autoregressive", action="store_true", default=None,
                       help="condition the target bins on the chosen block")
    train.add_argument("--no-curriculum", dest="curriculum", action="store_false", default=None,
                       help="hard cases with fixed probability 0.91")
    train.add_argument("--total-steps", type=int, help="env steps to train for")
    train.add_argument("--workers", type=int,
                       help="rollout processes, 0 to step every environment in this process "
                            "(default: one per core, at most --num-envs)")
    train.add_argument("--num-envs", type=int, help="parallel environments (default 32)")
    train.add_argument("--seed", type=_seed, help="seed of the run (default 0)")
    train.add_argument("--config", type=Path, help="JSON file of TrainConfig fields")
    train.add_argument("--set", action="append", default=[], metavar="FIELD=JSON",
                       help="override any TrainConfig field, e.g. --set n_epochs=4")
    train.add_argument("--out", type=Path, required=True, help="run directory")
    train.add_argument("--resume", action="store_true", help="continue the run in --out")
    train.add_argument("--branch-from", type=Path, metavar="SNAPSHOT",
                       help="start --out from a run's snapshots/checkpoint_NNNN.pt, with that "
                       "run's configuration changed by --config/--set")
    train.add_argument("--max-iterations", type=int, help="stop after this many iterations")
    _add_ray(train, "run the --workers rollout workers as Ray actors (1 CPU each; the learner "
                    "stays in this process)")
    # cpu by default: a plain `train --resume` must not move a CPU run onto a GPU unasked,
    # which would end its bit-exact resumption.
    train.add_argument("--device", choices=DEVICES, default="cpu",
                       help="where the update runs: cpu (default), cuda, or auto (cuda where "
                            "torch sees a device, else cpu); collection acts on the CPU. A run "
                            "may resume on another device; only a CPU run is bit-exact")
    train.add_argument("--update-threads", type=int, default=None, metavar="N",
                       help="torch threads of a CPU update, in [1, this machine's cores] "
                            "(default: all of them); 1 keeps the update fast where other "
                            "jobs share the cores. Results match only between runs with the "
                            "same N")
    train.add_argument("--no-progress", action="store_true", help="print no progress lines")

    evaluate = commands.add_parser("evaluate", help="evaluate a policy on fixed cases")
    evaluate.add_argument("--checkpoint", type=Path,
                          help=f"model or checkpoint to evaluate (default: {SHIPPED}, the "
                               "designer `bridgecraft design` uses)")
    evaluate.add_argument("--cases", choices=["hard", "all"], default="hard",
                          help="hard cases only, or gaps uniform on the task space (default "
                               "hard)")
    evaluate.add_argument("--episodes", type=int, default=EVAL_EPISODES,
                          help=f"cases evaluated (default {EVAL_EPISODES})")
    evaluate.add_argument("--split", choices=SPLITS, default="test",
                          help="test: the cases of every documented figure; val: cases drawn "
                               "apart from them, for every choice made while developing "
                               "(default test)")
    evaluate.add_argument("--seed", type=int, default=0,
                          help=f"which case set of the split, in [0, 2**{SEED_BITS}) (default "
                               "0; test seed 0: the documented figures). The cases are drawn "
                               f"by numpy's generator seeded with seed + stream * 2**{SEED_BITS} "
                               "(stream: test 0, val 1): test seed K draws what seed K drew "
                               "before splits existed, and no (split, seed) pair draws "
                               "another's cases")
    evaluate.add_argument("--stochastic", action="store_true",
                          help="sample the policy instead of taking its likeliest actions")
    evaluate.add_argument("--oracle-budget", action="store_true",
                          help="offer each case only the oracle's number of blocks (a "
                          "diagnostic of material, not the paper's test)")
    _add_blocks(evaluate)  # `mixed`: drawn for every case, from the case set's --seed
    evaluate.add_argument("--json", action="store_true", help="print one JSON object")

    ablation = commands.add_parser("ablation", help="the paper's Table I: train its five "
                                   "variants over seeds at one budget, write the table")
    ablation.add_argument("--out", type=Path, required=True, help="directory of the runs")
    ablation.add_argument("--total-steps", type=int, default=5_000_000,
                          help="env steps per run (default 5e6, the budget of the shipped model's "
                               "first stage)")
    ablation.add_argument("--seeds", type=_seed, nargs="+", default=[0, 1, 2],
                          help="training seeds, distinct (default 0 1 2)")
    ablation.add_argument("--variants", nargs="+", default=None,
                          help="default: all five, PPG shared first")
    ablation.add_argument("--set", action="append", default=[], metavar="FIELD=JSON",
                          help="a TrainConfig field for every run (repeatable)")
    ablation.add_argument("--episodes", type=int, default=EVAL_EPISODES,
                          help="hard cases evaluated")
    _add_ray(ablation, "train the runs as Ray tasks, as many at once as the cluster has CPUs "
                       "for (each holds its workers' CPUs; on several nodes --out must be a "
                       "path every node sees)")
    ablation.add_argument("--report-only", action="store_true",
                          help="train nothing; evaluate the runs there are")
    ablation.add_argument("--no-progress", action="store_true", help="print no progress lines")

    plot = commands.add_parser("plot", help="learning curves of run directories")
    plot.add_argument("runs", type=Path, nargs="+", help="run directories")
    plot.add_argument("--out", type=Path, required=True, help="PNG file")
    plot.add_argument("--figures", choices=["paper", "design-quality"], default="paper",
                      help="the paper's curves (success on hard cases, training success, "
                           "return) or the design-quality ones (flat success, minimal "
                           "material, robust rate, curriculum p)")

    bench = commands.add_parser("bench", help="benchmarks")
    bench_kind = bench.add_subparsers(dest="bench", required=True, parser_class=_Parser)
    bench_env = bench_kind.add_parser("env", help="environment throughput on every core")
    bench_env.add_argument("--seconds", type=float, default=None,
                           help="wall-clock seconds per workload")
    bench_env.add_argument("--workers", type=int, default=None, help="default: all cores")
    bench_env.add_argument("--json", action="store_true", help="print one JSON object")
    bench_train = bench_kind.add_parser("train", help="learner throughput")
    bench_train.add_argument("--no-end-to-end", action="store_true",
                             help="skip the full default iteration (about a minute)")
    bench_train.add_argument("--device", choices=DEVICES, default="auto",
                             help="where the update runs, as `train --device` (default auto: "
                                  "cuda where torch sees a device, else cpu)")
    _add_ray(bench_train, "also time collection with the workers as Ray actors, beside "
                          "ParallelEnvs, at 1, 2, 4 ... workers,")
    bench_train.add_argument("--json", action="store_true", help="print one JSON object")
    return parser


def _design(args) -> int:
    from bridgecraft.commands.designing import design
    from bridgecraft.design import DesignError

    scene = _blocks_scene(args)
    try:
        outcome = design(args.width, args.designer, args.checkpoint, args.stochastic,
                         center=args.center, seed=args.seed, image=args.image,
                         video=args.video, search=args.search, scene=scene,
                         lookahead=args.lookahead)
    except DesignError as error:  # a finding about the blocks, not bad input
        print(f"bridgecraft: {error}", file=sys.stderr)
        return EXIT_NO_DESIGN
    print(json.dumps(outcome.to_dict()) if args.json else _summary_line(outcome))
    return 0


def _build(args) -> int:
    from bridgecraft.commands.building import build

    result = build(args.width, args.center, args.designer, args.checkpoint, args.blueprint,
                   args.as_designed, args.seed, image=args.image, video=args.video,
                   scene=_blocks_scene(args), lookahead=args.lookahead)
    print(json.dumps(result.to_dict()) if args.json else _build_line(args.width, result.report))
    return 0 if result.success else 1


def _demo(args) -> int:
    from bridgecraft.commands.demo import DemoDesign, demo

    standing, built = {}, False
    for step in demo(args.out):
        files = ", ".join(str(path) for path in step.files)
        if isinstance(step, DemoDesign):
            line = f"{_summary_line(step.outcome)}  -> {files}"
            if step.instead_of_policy:
                line = f"  the policy's bridge does not stand; the oracle's: {line}"
            standing[step.outcome.width] = step.outcome.success
            print(line)
            continue
        if step.instead_of_policy:
            print("  the arm did not build the policy's design; the oracle's:")
        source = "" if step.choice.source == "own" else f", {step.choice.source}"
        print(f"{_build_line(step.choice.outcome.width, step.report)} "
              f"({step.choice.outcome.designer}'s design{source})  -> {files}")
        built = step.report.success
    return 0 if all(standing.values()) and built else 1


def _train(args) -> int:
    from bridgecraft.commands import training

    if args.resume and (args.config or args.set or args.branch_from):
        raise BadInput("--resume continues the saved configuration; drop "
                       "--config/--set/--branch-from")
    base = training.branch_base(args.branch_from) if args.branch_from else None
    config = None if args.resume else _train_config(args, base)
    summary = training.train(args.out, config, resume=args.resume, branch_from=args.branch_from,
                             max_iterations=args.max_iterations, progress=not args.no_progress,
                             device=args.device, ray=args.ray,
                             update_threads=args.update_threads)
    print(json.dumps(summary))
    return 0


def _train_config(args, base: dict | None = None):
    """Defaults (or `base`), then --config, then the flags, then --set."""
    from bridgecraft.commands.training import train_config

    flags = {"algo": args.algo, "arch": args.arch, "autoregressive": args.autoregressive,
             "curriculum": args.curriculum, "total_steps": args.total_steps,
             "workers": args.workers, "num_envs": args.num_envs, "seed": args.seed}
    return train_config(base, args.config, flags, _set_values(args.set))


def _set_values(items: list[str]) -> dict:
    values = {}
    for item in items:
        key, separator, text = item.partition("=")
        if not separator:
            raise BadInput(f"--set expects FIELD=VALUE, got {item!r}")
        try:
            values[key] = json.loads(text)
        except json.JSONDecodeError:
            values[key] = text  # a bare string
    return values


def _evaluate(args) -> int:
    from bridgecraft.commands.training import evaluate

    figures = evaluate(args.checkpoint, cases=args.cases, episodes=args.episodes,
                       seed=args.seed, stochastic=args.stochastic,
                       oracle_budget=args.oracle_budget, split=args.split,
                       blocks=args.blocks, block_sizes=args.block_sizes)
    _print_figures(figures, args.json)
    return 0


def _ablation(args) -> int:
    from bridgecraft.agents.ablation import format_table
    from bridgecraft.commands.training import ablation

    table = ablation(args.out, args.total_steps, args.seeds, args.variants,
                     _set_values(args.set), episodes=args.episodes,
                     report_only=args.report_only, progress=not args.no_progress,
                     ray=args.ray)
    print(format_table(table), end="")
    print(f"-> {args.out / 'table.md'}, {args.out / 'table.json'}, {args.out / 'curves.png'}")
    return 0


def _plot(args) -> int:
    from bridgecraft.commands.training import plot

    print(plot(args.runs, args.out, args.figures))
    return 0


def _bench(args) -> int:
    from bridgecraft.commands.bench import bench_env, bench_train

    if args.bench == "train":
        figures = bench_train(end_to_end=not args.no_end_to_end, device=args.device,
                              ray=args.ray)
    else:
        figures = bench_env(seconds=args.seconds, workers=args.workers)
    _print_figures(figures, args.json)
    return 0


def _summary_line(outcome) -> str:
    verdict = "built" if outcome.success else "FAILED"
    return (f"width {outcome.width:.3f} m  {outcome.designer}: {verdict} with "
            f"{outcome.blocks_used} blocks, {len(outcome.instructions)} instructions, "
            f"roughness {outcome.roughness_m * 1000:.2f} mm, return {outcome.reward:.3f}")


def _build_line(width: float, report) -> str:
    placed = sum(p.status.startswith("placed") for p in report.placements)
    error = report.placement_error_max_m
    return (f"width {width:.3f} m: {'BUILT' if report.success else 'NOT BUILT'} by the arm, "
            f"{placed}/{len(report.placements)} instructions placed, {report.blocks_used} "
            f"blocks in the valley, max placement error "
            f"{'-' if error is None else f'{error * 1000:.1f} mm'}, median planning time "
            f"{report.planning_time_median_s or 0:.3f} s")


def _print_figures(figures: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key:28s} {value}")


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        handler = {"design": _design, "demo": _demo, "bench": _bench, "train": _train,
                   "evaluate": _evaluate, "plot": _plot, "build": _build,
                   "ablation": _ablation}[args.command]
        return handler(args)
    except ValueError as error:  # BadInput, and the commands' refusals (DesignError too)
        print(f"bridgecraft: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
