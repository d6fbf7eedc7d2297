"""`bridgecraft train | evaluate | ablation | plot`: training runs and their figures."""

from __future__ import annotations

import json
import os
from pathlib import Path

from bridgecraft.agents.train_config import TrainConfig
from bridgecraft.commands.designing import policy_checkpoint
from bridgecraft.env.tasks import EVAL_EPISODES, split_seed


def train_config(base: dict | None = None, config_file: Path | None = None,
                 flags: dict | None = None, sets: dict | None = None) -> TrainConfig:
    """Defaults (or `base`), then `config_file`, then the flags that are not None, then the
    --set values."""
    values = dict(base or {})
    if config_file:
        # Only the fields the file names: over a branch's base, the rest stay the source's.
        loaded = TrainConfig.load(config_file).to_dict()  # a clear error if it is bad
        named = json.loads(config_file.read_text())
        values.update({name: loaded[name] for name in named} if base else loaded)
    values.update({k: v for k, v in (flags or {}).items() if v is not None})
    values.update(sets or {})
    config = TrainConfig.from_dict(values)
    # 0 is meaningful (ParallelEnvs steps every environment in this process); refuse the
    # rest here, before the run directory is written.
    if config.workers is not None and not 0 <= config.workers <= config.num_envs:
        raise ValueError(f"--workers must be in [0, {config.num_envs}] (0: in this process; "
                         f"at most --num-envs), got {config.workers}")
    return config


def train(out: Path, config: TrainConfig | None, resume: bool = False,
          branch_from: Path | None = None, max_iterations: int | None = None,
          progress: bool = True, device: str = "auto", ray: str | None = None,
          update_threads: int | None = None) -> dict:
    """Train into the run directory `out` (`config` None: resume its saved configuration),
    the update on `device` (auto: CUDA where there is a device, else the CPU) with
    `update_threads` torch threads (None: every core), the rollout workers Ray actors on the
    cluster `ray` (None: processes here; see `agents.distributed.connect`)."""
    from bridgecraft.agents.train import train as run_training

    if max_iterations is not None and max_iterations < 1:
        raise ValueError(f"--max-iterations must be >= 1, got {max_iterations}")
    cores = os.cpu_count() or 1
    if update_threads is not None and not 1 <= update_threads <= cores:
        raise ValueError(f"--update-threads must be in [1, {cores}], got {update_threads}")
    if ray is not None:  # a missing Ray, a bad address or worker count: refused before a write
        from bridgecraft.agents.distributed import check_actors, connect

        cluster = connect(ray)
        if config is not None:
            workers = config.workers if config.workers is not None else min(
                os.cpu_count() or 1, config.num_envs)  # train's default
            check_actors(cluster, workers, config.num_envs)
    return run_training(config, out, resume=resume, progress=progress,
                        max_iterations=max_iterations, branch_from=branch_from, device=device,
                        ray_address=ray, update_threads=update_threads)


def branch_base(snapshot: Path) -> dict:
    """The training configuration of the run that saved `snapshot`, with the values its
    version ran with where it predates a field (a branch of an older run evaluates on the
    test split, as its copied rows did, unless --set eval_split=val)."""
    from bridgecraft.agents.checkpoint import load

    return TrainConfig.from_saved(load(snapshot)["train_config"]).to_dict()


def evaluate(checkpoint: Path | None = None, cases: str = "hard", episodes: int = EVAL_EPISODES,
             seed: int = 0, stochastic: bool = False, oracle_budget: bool = False,
             split: str = "test", blocks: int | None = None, block_sizes=None) -> dict:
    """The policy of `checkpoint` (default: the shipped model, the designer `bridgecraft
    design` uses) on the fixed case set `seed` of `split` (test or val), with the blocks of
    `blocks` and `block_sizes` where given (`commands/blocks.py`; a policy is refused for
    blocks it cannot design for, `designers/models.py`)."""
    from bridgecraft.agents.checkpoint import load_policy_and_tasks
    from bridgecraft.agents.evaluate import evaluate as evaluate_policy
    from bridgecraft.commands.blocks import block_spec, evaluation_blocks
    from bridgecraft.designers.models import check_policy_fits

    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    split_seed(seed, split)  # a bad --seed or --split is refused before the model loads
    spec = block_spec(blocks, block_sizes)
    check_policy_fits(spec.unit_blocks, checkpoint)
    checkpoint = policy_checkpoint(checkpoint)
    policy, scene, task = load_policy_and_tasks(checkpoint)
    if blocks is not None or block_sizes is not None:
        scene, task = evaluation_blocks(spec, scene, task)
    figures = evaluate_policy(policy, scene, task, cases=cases, episodes=episodes, seed=seed,
                              deterministic=not stochastic, oracle_budget=oracle_budget,
                              split=split)
    sizes = "mixed" if spec.mixed else (None if scene.block_lengths is None
                                        else list(scene.block_lengths))
    return {**figures, "checkpoint": str(checkpoint), "blocks": scene.num_blocks,
            "block_sizes": sizes}


def ablation(out: Path, total_steps: int, seeds: list[int], variants: list[str] | None = None,
             sets: dict | None = None, episodes: int = EVAL_EPISODES, report_only: bool = False,
             progress: bool = True, ray: str | None = None) -> dict:
    """Train the Table I variants over `seeds` (unless `report_only`; with `ray`, as tasks on
    that Ray cluster) and write the table; returns it."""
    from bridgecraft.agents.ablation import VARIANTS, run_ablation, write_report

    variants = variants if variants is not None else list(VARIANTS)
    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds must be distinct, got {seeds}")
    base = TrainConfig.from_dict({**(sets or {}), "total_steps": total_steps})
    if not report_only:
        run_ablation(base, out, variants, seeds, progress=progress, ray_address=ray)
    elif not out.is_dir():
        raise ValueError(f"--report-only: {out} is not a directory of runs")
    return write_report(out, variants, seeds, episodes=episodes)


def plot(runs: list[Path], out: Path, figures: str = "paper") -> Path:
    """Learning curves of the run directories `runs`, as the PNG `out`: the figure set
    `figures` of `bridgecraft.agents.plot.FIGURE_SETS`."""
    from bridgecraft.agents.plot import plot_runs
    from bridgecraft.sim.render import check_output_path

    check_output_path(out, (".png",))
    try:
        return plot_runs(runs, out, figures=figures)
    except (OSError, KeyError) as error:  # a run directory without its files
        raise ValueError(str(error)) from None
