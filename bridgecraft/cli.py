"""Command line: `bridgecraft design | build | demo | train | evaluate | ablation | plot | bench`.

Bad input ends with one line on stderr that names the value and the valid range, and exit
status 2; nothing is written before the input has been checked.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bridgecraft.config import SceneConfig
from bridgecraft.env.tasks import EVAL_EPISODES

DEMO_WIDTHS = (0.10, 0.22, 0.32)  # the paper's real-robot cliff distances
# The demo's arm builds the 10 cm bridge, the quickest of the three to build. The shipped
# policy's 10 cm design passes the placement-error check but the arm does not build it, so
# the demo then builds the oracle's (docs/RESULTS.md).
DEMO_BUILD_WIDTH = 0.10
BUILD_VIDEO_STRIDE, BUILD_VIDEO_FPS = 3, 10  # frames are captured every 0.1 s of sim time
EXIT_BAD_INPUT = 2


class BadInput(ValueError):
    """User input the command refuses: reported as one line, no traceback."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own usage errors: one line too
        raise BadInput(message)


def _width(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in metres, got {text!r}") from None
    max_span = SceneConfig().max_span()
    if not 0 < value <= max_span:
        raise argparse.ArgumentTypeError(
            f"must be in (0, {max_span:.2f}] m (what {SceneConfig().num_blocks} blocks of "
            f"{SceneConfig().block_length} m can span), got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="bridgecraft", description="Design and build bridges with no "
                     "blueprint.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    design = commands.add_parser("design", help="design a bridge for one cliff distance")
    design.add_argument("--width", type=_width, required=True, help="gap in metres")
    design.add_argument("--designer", default="policy",
                        help="policy (default: the shipped trained model) or oracle")
    design.add_argument("--checkpoint", type=Path,
                        help="model or checkpoint of the policy (default: models/ppg_shared.pt)")
    design.add_argument("--stochastic", action="store_true", help="sample the policy")
    design.add_argument("--center", type=float, default=0.0, help="y of the gap's middle")
    design.add_argument("--seed", type=int, default=0)
    design.add_argument("--image", type=Path, help="PNG of the final scene")
    design.add_argument("--video", type=Path, help="GIF or MP4, one frame per instruction")
    design.add_argument("--json", action="store_true", help="print one JSON object")

    demo = commands.add_parser("demo", help="the main job: design the paper's three bridges "
                               "and write a picture of each")
    demo.add_argument("--out", type=Path, default=Path("out"))

    build = commands.add_parser("build", help="design (or load) a blueprint and build it with "
                                "the simulated Jaco arm")
    build.add_argument("--width", type=_width, required=True, help="gap in metres")
    build.add_argument("--designer", default="policy",
                       help="policy (default: the shipped trained model) or oracle")
    build.add_argument("--checkpoint", type=Path,
                       help="model or checkpoint of the policy (default: models/ppg_shared.pt)")
    build.add_argument("--blueprint", type=Path, help="JSON list of {block, y, z, angle}")
    build.add_argument("--as-designed", action="store_true",
                       help="build the policy's own design even where it does not tolerate "
                            "the arm's placement errors (default: a sampled one that does, or "
                            "the oracle's)")
    build.add_argument("--center", type=float, default=0.0)
    build.add_argument("--seed", type=int, default=0)
    build.add_argument("--image", type=Path, help="PNG of the built bridge")
    build.add_argument("--video", type=Path, help="GIF or MP4 of the construction")
    build.add_argument("--json", action="store_true")

    train = commands.add_parser("train", help="train a blueprint policy (PPG or PPO)")
    train.add_argument("--algo", choices=["ppg", "ppo"])
    train.add_argument("--arch", choices=["shared", "dual"])
    train.add_argument("--autoregressive", action="store_true", default=None,
                       help="condition the target bins on the chosen block")
    train.add_argument("--no-curriculum", dest="curriculum", action="store_false", default=None,
                       help="hard cases with fixed probability 0.91")
    train.add_argument("--total-steps", type=int)
    train.add_argument("--workers", type=int, help="rollout processes (default: one per core)")
    train.add_argument("--num-envs", type=int, help="parallel environments (default 32)")
    train.add_argument("--seed", type=int)
    train.add_argument("--config", type=Path, help="JSON file of TrainConfig fields")
    train.add_argument("--set", action="append", default=[], metavar="FIELD=JSON",
                       help="override any TrainConfig field, e.g. --set n_epochs=4")
    train.add_argument("--out", type=Path, required=True, help="run directory")
    train.add_argument("--resume", action="store_true", help="continue the run in --out")
    train.add_argument("--branch-from", type=Path, metavar="SNAPSHOT",
                       help="start --out from a run's snapshots/checkpoint_NNNN.pt, with that "
                       "run's configuration changed by --config/--set")
    train.add_argument("--max-iterations", type=int, help="stop after this many iterations")
    train.add_argument("--no-progress", action="store_true")

    evaluate = commands.add_parser("evaluate", help="evaluate a policy on fixed cases")
    evaluate.add_argument("--checkpoint", type=Path, required=True)
    evaluate.add_argument("--cases", choices=["hard", "all"], default="hard")
    evaluate.add_argument("--episodes", type=int, default=EVAL_EPISODES)
    evaluate.add_argument("--seed", type=int, default=0)
    evaluate.add_argument("--stochastic", action="store_true")
    evaluate.add_argument("--oracle-budget", action="store_true",
                          help="offer each case only the oracle's number of blocks (a "
                          "diagnostic of material, not the paper's test)")
    evaluate.add_argument("--json", action="store_true")

    ablation = commands.add_parser("ablation", help="the paper's Table I: train its five "
                                   "variants over seeds at one budget, write the table")
    ablation.add_argument("--out", type=Path, required=True, help="directory of the runs")
    ablation.add_argument("--total-steps", type=int, default=5_000_000,
                          help="env steps per run (default 5e6, the budget of the shipped model's "
                               "first stage)")
    ablation.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ablation.add_argument("--variants", nargs="+", default=None,
                          help="default: all five, PPG shared first")
    ablation.add_argument("--set", action="append", default=[], metavar="FIELD=JSON",
                          help="a TrainConfig field for every run (repeatable)")
    ablation.add_argument("--episodes", type=int, default=EVAL_EPISODES,
                          help="hard cases evaluated")
    ablation.add_argument("--report-only", action="store_true",
                          help="train nothing; evaluate the runs there are")
    ablation.add_argument("--no-progress", action="store_true")

    plot = commands.add_parser("plot", help="learning curves of run directories")
    plot.add_argument("runs", type=Path, nargs="+")
    plot.add_argument("--out", type=Path, required=True, help="PNG file")

    bench = commands.add_parser("bench", help="benchmarks")
    bench_kind = bench.add_subparsers(dest="bench", required=True, parser_class=_Parser)
    bench_env = bench_kind.add_parser("env", help="environment throughput on every core")
    bench_env.add_argument("--seconds", type=float, default=None,
                           help="wall-clock seconds per workload")
    bench_env.add_argument("--workers", type=int, default=None, help="default: all cores")
    bench_env.add_argument("--json", action="store_true")
    bench_train = bench_kind.add_parser("train", help="learner throughput")
    bench_train.add_argument("--no-end-to-end", action="store_true",
                             help="skip the full default iteration (about a minute)")
    bench_train.add_argument("--json", action="store_true")
    return parser


def _check_paths(*paths_and_suffixes) -> None:
    from bridgecraft.sim.render import check_output_path
    for path, suffixes in paths_and_suffixes:
        if path is not None:
            try:
                check_output_path(path, suffixes)
            except ValueError as error:
                raise BadInput(str(error)) from None


def _design(args) -> int:
    from bridgecraft.design.episode import make_designer, run_design
    from bridgecraft.design.oracle import DesignError
    from bridgecraft.sim.render import IMAGE_SUFFIXES, VIDEO_SUFFIXES, save_image, save_video

    _check_paths((args.image, IMAGE_SUFFIXES), (args.video, VIDEO_SUFFIXES))
    try:
        if args.designer == "policy":
            designer = _policy_designer(args.checkpoint, args.stochastic, args.seed)
        else:
            designer = make_designer(args.designer)
        outcome = run_design(args.width, designer, center=args.center, seed=args.seed,
                             record=bool(args.image or args.video))
    except (DesignError, ValueError) as error:
        raise BadInput(str(error)) from None
    if args.image:
        save_image(args.image, outcome.frames[-1])
    if args.video:
        save_video(args.video, outcome.frames)
    if args.json:
        print(json.dumps(outcome.to_dict()))
    else:
        print(_summary_line(outcome))
    return 0


def _build(args) -> int:
    from bridgecraft.blueprint import load_blueprint
    from bridgecraft.design.oracle import DesignError
    from bridgecraft.robot.executor import Builder
    from bridgecraft.robot.margins import buildable_structure
    from bridgecraft.sim.render import IMAGE_SUFFIXES, VIDEO_SUFFIXES

    _check_paths((args.image, IMAGE_SUFFIXES), (args.video, VIDEO_SUFFIXES))
    if args.as_designed and (args.blueprint is not None or args.designer != "policy"):
        given = ("--blueprint" if args.blueprint is not None
                 else f"--designer {args.designer}")
        raise BadInput(f"--as-designed applies to --designer policy only, got {given}")
    scene = SceneConfig()
    try:
        choice = None
        if args.blueprint is not None:
            instructions, designed = load_blueprint(args.blueprint), None
            # The arm builds what the blueprint leaves standing (a policy's moves and
            # removals of blocks already placed are design steps, not construction steps).
            structure = buildable_structure(instructions, scene, args.width, args.center)
        else:
            choice = _choose_design(args.width, args.center, args.designer, args.checkpoint,
                                    args.as_designed, args.seed)
            designed, structure = choice.outcome, choice.structure
            instructions = designed.instructions
        builder = Builder(scene, args.width, args.center, seed=args.seed,
                          record=bool(args.image or args.video))
        report = builder.build(structure)
    except (DesignError, ValueError) as error:
        raise BadInput(str(error)) from None
    _save_build(report, args.image, args.video)
    result = {"width": args.width, "designer": None if designed is None else designed.designer,
              "design_success": None if designed is None else designed.success,
              "choice": None if choice is None else choice.to_dict(),
              "blueprint_instructions": len(instructions),
              "structure": [i.to_dict() for i in structure],
              **report.to_dict()}
    print(json.dumps(result) if args.json else _build_line(args.width, report))
    return 0 if report.success else 1


def _choose_design(width: float, center: float, designer: str, checkpoint: Path | None = None,
                   as_designed: bool = False, seed: int = 0):
    """The design the arm builds: the policy's own unless it does not tolerate the arm's
    placement errors (robot/design_choice.py); other designers' as designed."""
    from bridgecraft.design.episode import make_designer
    from bridgecraft.robot.design_choice import choose_design, choose_policy_design

    if designer != "policy":
        return choose_design(width, center, make_designer(designer), samples=0, seed=seed)
    checkpoint = _policy_designer(checkpoint, False, seed).checkpoint  # checked to exist
    return choose_policy_design(width, center, checkpoint, as_designed, seed)


def _save_build(report, image: Path | None, video: Path | None) -> None:
    from bridgecraft.sim.render import save_image, save_video

    if image:
        save_image(image, report.frames[-1])
    if video:
        save_video(video, report.frames[::BUILD_VIDEO_STRIDE], fps=BUILD_VIDEO_FPS)


def _build_line(width: float, report) -> str:
    placed = sum(p.status.startswith("placed") for p in report.placements)
    error = report.placement_error_max_m
    return (f"width {width:.3f} m: {'BUILT' if report.success else 'NOT BUILT'} by the arm, "
            f"{placed}/{len(report.placements)} instructions placed, {report.blocks_used} "
            f"blocks in the valley, max placement error "
            f"{'-' if error is None else f'{error * 1000:.1f} mm'}, median planning time "
            f"{report.planning_time_median_s or 0:.3f} s")


def _policy_designer(checkpoint: Path | None, stochastic: bool, seed: int):
    from bridgecraft.agents.designer import SHIPPED_MODEL, PolicyDesigner

    if checkpoint is None:
        if not SHIPPED_MODEL.is_file():
            raise BadInput(f"the shipped model {SHIPPED_MODEL} is missing; pass --checkpoint "
                           f"PATH or --designer oracle")
        checkpoint = SHIPPED_MODEL
    if not checkpoint.is_file():
        raise BadInput(f"--checkpoint {checkpoint} does not exist")
    return PolicyDesigner(checkpoint, stochastic=stochastic, seed=seed)


def _summary_line(outcome) -> str:
    verdict = "built" if outcome.success else "FAILED"
    return (f"width {outcome.width:.3f} m  {outcome.designer}: {verdict} with "
            f"{outcome.blocks_used} blocks, {len(outcome.instructions)} instructions, "
            f"roughness {outcome.roughness_m * 1000:.2f} mm, return {outcome.reward:.3f}")


def _demo(args) -> int:
    from bridgecraft.design.episode import make_designer, run_design

    if args.out.exists() and not args.out.is_dir():
        raise BadInput(f"--out {args.out} exists and is not a directory")
    policy = _policy_designer(None, stochastic=False, seed=0)
    standing = {}
    for width in DEMO_WIDTHS:
        stem = args.out / f"bridge_{round(width * 100)}cm"
        outcome = run_design(width, policy, record=True)
        print(f"{_summary_line(outcome)}  -> {_save_design(outcome, stem)}")
        if not outcome.success:  # shown as it is, then the oracle's design beside it
            outcome = run_design(width, make_designer("oracle"), record=True)
            print(f"  the policy's bridge does not stand; the oracle's: {_summary_line(outcome)}"
                  f"  -> {_save_design(outcome, stem.with_name(stem.name + '_oracle'))}")
        standing[width] = outcome
    width = DEMO_BUILD_WIDTH
    stem = args.out / f"robot_build_{round(width * 100)}cm"
    choice = _choose_design(width, 0.0, "policy")  # as `bridgecraft build` chooses
    built = _demo_build(choice, stem)
    if not built and choice.outcome.designer != "oracle":  # then the oracle's design too
        print("  the arm did not build the policy's design; the oracle's:")
        built = _demo_build(_choose_design(width, 0.0, "oracle"),
                            stem.with_name(stem.name + "_oracle"))
    all_stand = all(outcome.success for outcome in standing.values())
    return 0 if all_stand and built else 1


def _demo_build(choice, stem: Path) -> bool:
    from bridgecraft.robot.executor import Builder

    width = choice.outcome.width
    report = Builder(SceneConfig(), width, record=True).build(choice.structure)
    image, video = stem.with_suffix(".png"), stem.with_suffix(".gif")
    _save_build(report, image, video)
    source = "" if choice.source == "own" else f", {choice.source}"
    print(f"{_build_line(width, report)} ({choice.outcome.designer}'s design{source})  -> "
          f"{image}, {video}")
    return report.success


def _save_design(outcome, stem: Path) -> str:
    from bridgecraft.sim.render import save_image, save_video

    image, video = stem.with_suffix(".png"), stem.with_suffix(".gif")
    save_image(image, outcome.frames[-1])
    save_video(video, outcome.frames)
    return f"{image}, {video}"


def _train_config(args, base: dict | None = None):
    """Defaults (or `base`), then --config, then the flags, then --set."""
    from bridgecraft.agents.train_config import TrainConfig

    values = dict(base or {})
    if args.config:
        # Only the fields the file names: over a branch's base, the rest stay the source's.
        loaded = TrainConfig.load(args.config).to_dict()  # a clear error if it is bad
        named = json.loads(args.config.read_text())
        values.update({name: loaded[name] for name in named} if base else loaded)
    flags = {"algo": args.algo, "arch": args.arch, "autoregressive": args.autoregressive,
             "curriculum": args.curriculum, "total_steps": args.total_steps,
             "workers": args.workers, "num_envs": args.num_envs, "seed": args.seed}
    values.update({k: v for k, v in flags.items() if v is not None})
    values.update(_set_values(args.set))
    return TrainConfig.from_dict(values)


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


def _ablation(args) -> int:
    from bridgecraft.agents.ablation import VARIANTS, format_table, run_ablation, write_report
    from bridgecraft.agents.train_config import TrainConfig

    variants = args.variants if args.variants is not None else list(VARIANTS)
    if args.episodes < 1:
        raise BadInput(f"--episodes must be >= 1, got {args.episodes}")
    if len(set(args.seeds)) != len(args.seeds):
        raise BadInput(f"--seeds must be distinct, got {args.seeds}")
    try:
        base = TrainConfig.from_dict({**_set_values(args.set), "total_steps": args.total_steps})
        if not args.report_only:
            run_ablation(base, args.out, variants, args.seeds, progress=not args.no_progress)
        elif not args.out.is_dir():
            raise ValueError(f"--report-only: {args.out} is not a directory of runs")
        table = write_report(args.out, variants, args.seeds, episodes=args.episodes)
    except ValueError as error:
        raise BadInput(str(error)) from None
    print(format_table(table), end="")
    print(f"-> {args.out / 'table.md'}, {args.out / 'table.json'}, {args.out / 'curves.png'}")
    return 0


def _train(args) -> int:
    from bridgecraft.agents.train import train

    try:
        if args.resume and (args.config or args.set or args.branch_from):
            raise ValueError("--resume continues the saved configuration; drop "
                             "--config/--set/--branch-from")
        base = None
        if args.branch_from:
            from bridgecraft.agents.checkpoint import load

            base = load(args.branch_from)["train_config"]
        config = None if args.resume else _train_config(args, base)
        if args.max_iterations is not None and args.max_iterations < 1:
            raise ValueError(f"--max-iterations must be >= 1, got {args.max_iterations}")
        summary = train(config, args.out, resume=args.resume, progress=not args.no_progress,
                        max_iterations=args.max_iterations, branch_from=args.branch_from)
    except ValueError as error:
        raise BadInput(str(error)) from None
    print(json.dumps(summary))
    return 0


def _evaluate(args) -> int:
    from bridgecraft.agents.checkpoint import load_policy_and_tasks
    from bridgecraft.agents.evaluate import evaluate

    if args.episodes < 1:
        raise BadInput(f"--episodes must be >= 1, got {args.episodes}")
    try:
        policy, scene, task = load_policy_and_tasks(args.checkpoint)
        figures = evaluate(policy, scene, task, cases=args.cases, episodes=args.episodes,
                           seed=args.seed, deterministic=not args.stochastic,
                           oracle_budget=args.oracle_budget)
    except ValueError as error:
        raise BadInput(str(error)) from None
    figures["checkpoint"] = str(args.checkpoint)
    _print_figures(figures, args.json)
    return 0


def _print_figures(figures: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key:28s} {value}")


def _plot(args) -> int:
    from bridgecraft.agents.plot import plot_runs

    _check_paths((args.out, (".png",)))
    try:
        path = plot_runs(args.runs, args.out)
    except (ValueError, OSError, KeyError) as error:
        raise BadInput(str(error)) from None
    print(path)
    return 0


def _bench(args) -> int:
    if args.bench == "train":
        from bridgecraft.bench import train_speed

        _print_figures(train_speed.run(end_to_end=not args.no_end_to_end), args.json)
        return 0
    from bridgecraft.bench import env_speed

    if args.seconds is not None and not args.seconds > 0:
        raise BadInput(f"--seconds must be > 0, got {args.seconds}")
    if args.workers is not None and args.workers < 1:
        raise BadInput(f"--workers must be >= 1, got {args.workers}")
    figures = env_speed.run(seconds=args.seconds or env_speed.DEFAULT_SECONDS,
                            workers=args.workers)
    _print_figures(figures, args.json)
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        handler = {"design": _design, "demo": _demo, "bench": _bench, "train": _train,
                   "evaluate": _evaluate, "plot": _plot, "build": _build,
                   "ablation": _ablation}[args.command]
        return handler(args)
    except BadInput as error:
        print(f"bridgecraft: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
