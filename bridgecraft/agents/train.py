"""The training loop: collect, update (PPO or PPG), curriculum, log, checkpoint, resume.

A run directory holds `config.json`, `progress.csv` (one row per iteration), TensorBoard
events under `tb/`, `checkpoint.pt` (the latest, every `checkpoint_every` iterations and at
the end) and `model.pt` (the final policy alone). `resume=True` restores everything from
`checkpoint.pt` — policy, optimisers, curriculum, RNGs and every environment's episode in
progress — and continues as if never stopped; rows logged after that checkpoint are dropped.
Every `snapshot_every` iterations the checkpoint is also kept under `snapshots/`; a new run
started with `branch_from=` one of them takes its whole state and its progress rows up to
there, and goes on with its own configuration (which keeps `BRANCH_FIXED`): a run that
differs from another only after some iteration need not repeat the iterations before.
A configuration's `stages` do the same within one run: at each stage's first iteration the
environments restart, holding their episodes, with that stage's training task.
Every `eval_every` iterations the policy is also evaluated deterministically on the fixed
hard cases of the `eval_split` split (`eval_*` columns; val for new runs, so that the test
cases stay out of every choice made from the curves); that touches no training state, so
it changes nothing else.
The update runs on `device` (`agents/device.py`); collection and evaluation run on a CPU
policy, the learner itself on the CPU, else a copy synced after every update.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import torch

from bridgecraft.agents import checkpoint as ckpt
from bridgecraft.agents.curriculum import NO_CURRICULUM_P, AdaptiveCurriculum, CurriculumConfig
from bridgecraft.agents.device import CollectionPolicy, resolve_device
from bridgecraft.agents.evaluate import evaluate
from bridgecraft.agents.policy import BlueprintPolicy, PolicyConfig
from bridgecraft.agents.ppg import PPG
from bridgecraft.agents.ppo import PPO
from bridgecraft.agents.rollout import (
    collect_recovering,
    compute_gae,
    make_envs,
    remember_recovering,
)
from bridgecraft.agents.train_config import TrainConfig
from bridgecraft.env.observation import object_dim, sizes_observed

CHECKPOINT, MODEL, CONFIG, PROGRESS = "checkpoint.pt", "model.pt", "config.json", "progress.csv"
SNAPSHOTS = "snapshots"
BRANCH = "branched_from.json"  # where a branched run came from, with that run's config


def make_policy(config: TrainConfig) -> BlueprintPolicy:
    task = config.task_config()
    return BlueprintPolicy(PolicyConfig(
        num_y=task.y_grid.count, num_z=task.z_grid.count, num_angle=task.angle_grid.count,
        arch=config.arch, feature_dim=config.feature_dim, n_attention=config.n_attention,
        autoregressive=config.autoregressive, length_scale=config.length_scale,
        object_dim=object_dim(sizes_observed(config.scene_config(), task))))


def make_curriculum(config: TrainConfig) -> AdaptiveCurriculum:
    fixed = None if config.curriculum else NO_CURRICULUM_P
    return AdaptiveCurriculum(CurriculumConfig(maximum=config.curriculum_max, fixed=fixed))


EPISODE_KEYS = ("success", "return", "length", "blocks_used", "final_construction",
                "final_success", "final_flatness", "final_material", "final_level",
                "final_flatness_shaped")


def _episode_stats(episodes: list[dict]) -> dict:
    """Means over the episodes that ended in this iteration ("" where there are none)."""
    def mean(key, subset):
        return float(np.mean([e[key] for e in subset])) if subset else ""

    hard = [e for e in episodes if e["hard"]]
    stats = {"episodes": len(episodes), "hard_success_rate": mean("success", hard)}
    stats.update({f"episode_{key}": mean(key, episodes) for key in EPISODE_KEYS})
    return stats


class _Logger:
    """progress.csv plus TensorBoard; on resume, drops rows after the resumed iteration."""

    def __init__(self, run_dir: Path, resume_iteration: int | None):
        self.path = run_dir / PROGRESS
        self.rows: list[dict] = []
        if resume_iteration is not None and self.path.exists():
            with self.path.open() as handle:
                self.rows = [r for r in csv.DictReader(handle)
                             if int(r["iteration"]) <= resume_iteration]
        self.fieldnames: list[str] | None = list(self.rows[0]) if self.rows else None
        self._rewrite()
        from torch.utils.tensorboard import SummaryWriter
        self.writer = SummaryWriter(str(run_dir / "tb"), purge_step=(resume_iteration or 0) + 1)

    def _rewrite(self) -> None:
        with self.path.open("w", newline="") as handle:
            if self.fieldnames:
                writer = csv.DictWriter(handle, self.fieldnames, restval="")
                writer.writeheader()
                writer.writerows(self.rows)

    def log(self, row: dict) -> None:
        self.rows.append(row)
        new_columns = [key for key in row if key not in (self.fieldnames or [])]
        if new_columns:  # the first row, or a run resumed from an older version's log
            self.fieldnames = (self.fieldnames or []) + new_columns
            self._rewrite()
        else:
            with self.path.open("a", newline="") as handle:
                csv.DictWriter(handle, self.fieldnames, restval="").writerow(row)
        for key, value in row.items():
            if isinstance(value, (int, float)) and key not in ("iteration", "env_steps"):
                self.writer.add_scalar(key, value, row["env_steps"])
        self.writer.flush()

    def close(self) -> None:
        self.writer.close()


def train(config: TrainConfig | None, run_dir: str | Path, resume: bool = False,
          progress: bool = True, max_iterations: int | None = None,
          branch_from: str | Path | None = None, device: str | torch.device = "cpu",
          ray_address: str | None = None, cpus: int | None = None,
          update_threads: int | None = None) -> dict:
    """Train until config.total_steps, or until `max_iterations` iterations in all. With
    `resume`, `config` is ignored: the run continues with the configuration it was saved with.
    With `branch_from` (a snapshot), a new run starts from that snapshot's state. `device`
    (auto, cpu, cuda) is where the update runs. With `ray_address` the rollout workers are
    Ray actors on that cluster (`agents/distributed.py`). `cpus` are the cores the run may use
    (default: this machine's; an ablation's Ray task passes the CPUs it holds): the rollout
    workers unless `config.workers` says, and the update's threads unless `update_threads`
    says (fewer threads than cores keep the update fast beside other jobs: TRAINING.md)."""
    if update_threads is not None and update_threads < 1:
        raise ValueError(f"update_threads must be >= 1, got {update_threads}")
    run_dir = Path(run_dir)
    # Where a run computes is not what it is: not a TrainConfig field, so a run may resume or
    # branch on another device (CPU and CUDA differ in rounding, so only a CPU run is bit-exact).
    device = resolve_device(device)
    if resume and branch_from is not None:
        raise ValueError("resume continues a run; branch_from starts a new one: not both")
    if not resume and config is None:
        raise ValueError("a new run needs its configuration")
    if resume:
        if not (run_dir / CHECKPOINT).is_file():
            raise ValueError(f"--resume: no {CHECKPOINT} in {run_dir}")
        saved = ckpt.load(run_dir / CHECKPOINT)
        config = TrainConfig.from_saved(saved["train_config"])
    else:
        if (run_dir / CHECKPOINT).exists():
            raise ValueError(f"{run_dir} already holds a run; pass --resume to continue it or "
                             f"choose another --out")
        saved = None if branch_from is None else _branch_source(config, Path(branch_from))
        run_dir.mkdir(parents=True, exist_ok=True)
        config.save(run_dir / CONFIG)
        (run_dir / BRANCH).unlink(missing_ok=True)  # left by an attempt that never saved
        if saved is not None:
            write_branch_record(run_dir, Path(branch_from), saved)
            source = _run_of(Path(branch_from))
            if (source / PROGRESS).is_file():  # rows after the snapshot are dropped below
                shutil.copyfile(source / PROGRESS, run_dir / PROGRESS)
    torch.manual_seed(config.seed)
    policy = make_policy(config).to(device)  # initialised on the CPU's RNG, then moved
    collector = CollectionPolicy(policy)
    algorithm = (PPG if config.algo == "ppg" else PPO)(config, policy)
    curriculum = make_curriculum(config)
    cpus = cpus or os.cpu_count() or 1
    workers = config.workers if config.workers is not None else min(cpus, config.num_envs)
    memory = config.memory_config()
    iteration, env_steps, wall_clock = ((saved["iteration"], saved["env_steps"],
                                         saved["wall_clock_s"]) if saved is not None
                                        else (0, 0, 0.0))

    def stage_envs():  # the environments of the stage that the next iteration trains in
        return make_envs(config.num_envs, workers, config.scene_config(),
                         config.task_config_at(env_steps), ray_address, memory)

    stage = config.stage_at(env_steps)
    envs = stage_envs()
    update_threads = update_threads or cpus
    try:
        if saved is not None:
            policy.load_state_dict(saved["policy"])
            algorithm.load_state_dict(saved["algorithm"])
            curriculum.load_state_dict(saved["curriculum"])
            torch.set_rng_state(saved["torch_rng"])
            envs.set_state(saved["envs"])
            env_states = saved["envs"]
            obs = envs.observe()
            collector.sync()
        else:
            obs = envs.reset(config.seed)
            env_states = envs.get_state()  # where a lost worker's first iteration restarts
        envs.set_hard_case_prob(curriculum.p)
        logger = _Logger(run_dir, iteration if saved is not None else None)
        bar = _progress_bar(config.total_steps, env_steps, progress)
        while env_steps < config.total_steps and (max_iterations is None or
                                                  iteration < max_iterations):
            if config.stage_at(env_steps) != stage:
                # The next stage's environments, holding the episodes in progress: the same
                # path as a branch's restart from a checkpoint, without leaving the run.
                stage = config.stage_at(env_steps)
                envs.close()
                envs = stage_envs()
                envs.set_state(env_states)
                obs = envs.observe()
                envs.set_hard_case_prob(curriculum.p)
            start = time.perf_counter()
            torch.set_num_threads(1)  # the workers have the cores while collecting
            rollout, obs, episodes, last_values, env_states = collect_recovering(
                envs, collector.policy, obs, config.n_steps, config.gamma, env_states)
            torch.set_num_threads(update_threads)
            collected = time.perf_counter()
            rollout.advantages, rollout.returns = compute_gae(
                rollout.rewards, rollout.values, rollout.dones, last_values, config.gamma,
                config.gae_lambda)
            if memory is not None:
                # Kept where the value estimate was most wrong; read again so that a
                # checkpoint or a lost worker's recovery holds the memory as it is now.
                env_states = remember_recovering(envs, rollout.advantages.abs().numpy(),
                                                 env_states)
            losses = algorithm.update(rollout)
            collector.sync()
            updated = time.perf_counter()
            restarted = sum(bool(e.get("from_memory")) for e in episodes)
            # The curriculum and the logged figures are about fresh episodes only.
            episodes = [e for e in episodes if not e.get("from_memory")]
            curriculum.record(e["success"] for e in episodes)
            p_used = curriculum.p
            envs.set_hard_case_prob(curriculum.update())
            iteration += 1
            env_steps += config.batch_size
            wall_clock += updated - start
            row = {"iteration": iteration, "env_steps": env_steps,
                   "wall_clock_s": round(wall_clock, 2), "hard_case_prob": p_used,
                   "recent_success_rate": curriculum.success_rate or 0.0,
                   **_episode_stats(episodes), **losses,
                   "collect_env_steps_per_s": config.batch_size / (collected - start),
                   "update_samples_per_s": losses["samples_trained"] / (updated - collected),
                   "train_env_steps_per_s": config.batch_size / (updated - start),
                   "device": device.type}
            if memory is not None:
                row["memory_restarted_episodes"] = restarted
            if config.stages:
                row["stage"] = stage
            last = env_steps >= config.total_steps or iteration == max_iterations
            if config.eval_every and (iteration % config.eval_every == 0 or last):
                row.update(_evaluate_hard(collector.policy, config, update_threads))
            logger.log(row)
            bar.update(config.batch_size)
            bar.set_postfix(p=f"{p_used:.2f}", success=row["episode_success"],
                            hard=row["hard_success_rate"])
            snapshot = config.snapshot_every and iteration % config.snapshot_every == 0
            if iteration % config.checkpoint_every == 0 or last or snapshot:
                _save_checkpoint(run_dir, config, policy, algorithm, curriculum, env_states,
                                 iteration, env_steps, wall_clock)
            if snapshot:
                (run_dir / SNAPSHOTS).mkdir(exist_ok=True)
                shutil.copyfile(run_dir / CHECKPOINT,
                                run_dir / SNAPSHOTS / f"checkpoint_{iteration:04d}.pt")
        bar.close()
        logger.close()
        ckpt.save_model(collector.policy, run_dir / MODEL,
                        {"train_config": config.to_dict(), "iteration": iteration,
                         "env_steps": env_steps, "wall_clock_s": wall_clock})
    finally:
        envs.close()
    return {"iteration": iteration, "env_steps": env_steps, "wall_clock_s": wall_clock,
            "run_dir": str(run_dir)}


def write_branch_record(run_dir: Path, snapshot: Path, saved: dict) -> None:
    """The branch's history: its steps up to the snapshot ran under the source's
    configuration (and, where the source was a branch too, under its source's before)."""
    record = {"snapshot": _portable(snapshot), "iteration": saved["iteration"],
              "env_steps": saved["env_steps"], "wall_clock_s": saved["wall_clock_s"],
              "train_config": saved["train_config"]}
    source = _run_of(snapshot) / BRANCH
    if source.is_file():
        record["branched_from"] = json.loads(source.read_text())
    (run_dir / BRANCH).write_text(json.dumps(record, indent=2) + "\n")


def _portable(path: Path) -> str:
    """The path relative to the working directory where it lies under it (training runs from
    the repository root, so a committed record names the same file in every clone), else
    absolute."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path.resolve())


def _run_of(snapshot: Path) -> Path:
    """The run directory of a snapshot, or of the run whose checkpoint.pt it is."""
    source = snapshot.parent
    return source.parent if source.name == SNAPSHOTS else source


def _branch_source(config: TrainConfig, snapshot: Path) -> dict:
    saved = ckpt.load(snapshot)
    source = TrainConfig.from_saved(saved["train_config"])
    config.check_branch_of(source)
    config.check_task_change_applies(source, saved["env_steps"])
    return saved


def _evaluate_hard(policy: BlueprintPolicy, config: TrainConfig, threads: int) -> dict:
    """Deterministic success and return (under the paper's reward, whatever the run's) on the
    fixed hard cases of `config.eval_split`, in their own environments and under a forked
    torch RNG: the training run goes on exactly as without it. The row names its split, so
    a log that changed split (a branch) says where."""
    start = time.perf_counter()
    with torch.random.fork_rng():
        torch.set_num_threads(threads)
        figures = evaluate(policy, config.scene_config(), config.task_config(), cases="hard",
                           episodes=config.eval_episodes, split=config.eval_split)
    return {"eval_split": figures["split"],
            "eval_hard_success": figures["success_rate"],
            "eval_mean_return": figures["mean_return"],
            "eval_mean_blocks_used": figures["mean_blocks_used"],
            "eval_minimal_material_rate": figures["minimal_material_rate"],
            "eval_flat_deck_rate": figures["flat_deck_rate"],
            "eval_flat_success_rate": figures["flat_success_rate"],
            "eval_sealed_success_rate": figures["sealed_success_rate"],
            "eval_robust_rate": figures["robust_rate"],
            "eval_s": round(time.perf_counter() - start, 2)}


def _save_checkpoint(run_dir, config, policy, algorithm, curriculum, env_states, iteration,
                     env_steps, wall_clock) -> None:
    ckpt.atomic_save({
        "format": ckpt.FORMAT_VERSION, "train_config": config.to_dict(),
        "policy_config": policy.config.to_dict(), "policy": policy.state_dict(),
        "algorithm": algorithm.state_dict(), "curriculum": curriculum.state_dict(),
        "torch_rng": torch.get_rng_state(), "envs": env_states,
        "iteration": iteration, "env_steps": env_steps, "wall_clock_s": wall_clock,
    }, run_dir / CHECKPOINT)


def _progress_bar(total: int, done: int, enabled: bool):
    from tqdm import tqdm
    return tqdm(total=total, initial=done, unit="step", unit_scale=True, disable=not enabled,
                dynamic_ncols=True)
