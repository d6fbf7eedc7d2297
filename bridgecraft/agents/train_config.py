"""Training hyperparameters: the paper's appendix where it gives them, documented otherwise.

A TrainConfig is plain data: it round-trips through JSON (`--config FILE` on the CLI, and
`config.json` in every run directory), and any field can be overridden from the CLI.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Literal

from bridgecraft.agents.curriculum import CurriculumConfig
from bridgecraft.agents.memory_resets import MemoryResetConfig
from bridgecraft.config import TRAINING_ONLY_FIELDS, SceneConfig, TaskConfig, override
from bridgecraft.env.tasks import EVAL_EPISODES, check_split

# What a branched run may not change (`TrainConfig.check_branch_of`): the networks, the
# algorithm's state and the environments' are restored as they were.
# lr and adam_eps are restored with the optimisers' state, so they stay too. Of `task`, the
# reward's weights and the block budget (TRAINING_ONLY_FIELDS) may change.
BRANCH_FIXED = ("algo", "arch", "autoregressive", "feature_dim", "n_attention", "num_envs",
                "n_steps", "length_scale", "lr", "adam_eps", "seed", "scene", "task")
# Fields added after runs were saved, with the value that reproduces those runs: a saved
# configuration without one (`TrainConfig.from_saved`) resumes as it ran.
SAVED_BEFORE = {"eval_split": "test"}  # runs before the val split evaluated on the test cases


def describe_stages(stages: list) -> str:
    """A schedule of `TrainConfig.stages` in words, for labels: "" without stages."""
    return "".join(
        f" then {' '.join(f'{k}={v}' for k, v in sorted(stage['task'].items()))} from "
        f"{stage['from_steps']:.3g} steps".replace("e+0", "e") for stage in stages)


@dataclass(frozen=True)
class TrainConfig:
    algo: Literal["ppg", "ppo"] = "ppg"
    arch: Literal["shared", "dual"] = "shared"
    autoregressive: bool = False  # target bins conditioned on the chosen block
    length_scale: float = 1.0  # policy input lengths x this; 1: the paper's metres (PolicyConfig)
    curriculum: bool = True  # False: hard cases with fixed probability 0.91
    # The highest hard-case probability the curriculum reaches. At 1.0 the last stretch of a
    # run sees hard cases only and forgets the narrow gaps (docs/results/policy.md); 0.91 is where
    # the paper's +0.1 steps from 0.01 stop below 1, and its fixed-p ablation's value.
    curriculum_max: float = 1.0
    total_steps: int = 20_000_000  # the paper's budget
    seed: int = 0

    # Appendix table.
    num_envs: int = 32  # the paper's "#workers": parallel environments
    n_steps: int = 1024  # per environment and iteration
    n_minibatches: int = 32
    n_epochs: int = 10
    entropy_coef: float = 0.01
    gae_lambda: float = 0.95
    clip: float = 0.2
    lr: float = 2.5e-4
    beta_clone: float = 3.0
    gamma: float = 0.97
    feature_dim: int = 64
    n_attention: int = 3

    # Not in the appendix: the original code's values (Adam eps, gradient clip, value
    # coefficient, one policy iteration per auxiliary phase) and PPG's paper (6 aux epochs).
    adam_eps: float = 1e-5
    max_grad_norm: float = 0.5
    vf_coef: float = 0.5
    ppg_policy_iterations: int = 1  # N_pi: policy iterations between auxiliary phases
    ppg_aux_epochs: int = 6

    # Memory resets (ours, after Li et al., ICRA 2022; agents/memory_resets.py): the share of
    # training episodes restarted from a stored state of an earlier one (0: none, the
    # paper's), the states each environment keeps, and how many it adds per iteration.
    memory_reset_prob: float = 0.0
    memory_capacity: int = 64
    memory_keep: int = 4

    # Machinery.
    workers: int | None = None  # rollout processes; None: one per core
    checkpoint_every: int = 5  # iterations
    # Every `snapshot_every` iterations the checkpoint is also kept as
    # snapshots/checkpoint_NNNN.pt, to branch a run from (`train(branch_from=...)`); 0: never.
    snapshot_every: int = 25
    # Deterministic evaluation on the fixed hard cases of `bridgecraft evaluate --split
    # eval_split` (seed 0) every `eval_every` iterations and at the end, for the learning
    # curves and every choice made from them; 0: never. Val, so that the test cases stay
    # unseen by those choices.
    eval_every: int = 5
    eval_episodes: int = EVAL_EPISODES
    eval_split: str = "val"
    scene: dict = field(default_factory=dict)  # SceneConfig overrides
    task: dict = field(default_factory=dict)  # TaskConfig overrides
    # A multi-stage schedule in one run: each stage {"from_steps": N, "task": {...}} changes
    # training-only TaskConfig fields (over `task`) from the first iteration that starts at
    # or after N env steps, in order; a schedule that one `bridgecraft train` command runs
    # whole, where a branch would be a second hand-started run.
    stages: list = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.algo not in ("ppg", "ppo"):
            raise ValueError(f"algo must be 'ppg' or 'ppo', got {self.algo!r}")
        if self.arch not in ("shared", "dual"):
            raise ValueError(f"arch must be 'shared' or 'dual', got {self.arch!r}")
        positive = ("total_steps", "num_envs", "n_steps", "n_minibatches", "n_epochs",
                    "feature_dim", "n_attention", "ppg_policy_iterations", "ppg_aux_epochs",
                    "checkpoint_every")
        for name in positive:
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.snapshot_every < 0:
            raise ValueError(f"snapshot_every must be >= 0, got {self.snapshot_every}")
        if self.seed < 0:  # numpy's and Gymnasium's seeds are non-negative
            raise ValueError(f"seed must be >= 0, got {self.seed}")
        if self.eval_every < 0 or self.eval_episodes < 1:
            raise ValueError(f"eval_every must be >= 0 and eval_episodes >= 1, got "
                             f"{self.eval_every}, {self.eval_episodes}")
        check_split(self.eval_split, "eval_split")
        if not self.length_scale > 0:
            raise ValueError(f"length_scale must be > 0, got {self.length_scale}")
        lowest = CurriculumConfig.minimum
        if not lowest <= self.curriculum_max <= 1:
            raise ValueError(f"curriculum_max must be in [{lowest}, 1], got {self.curriculum_max}")
        if self.batch_size % self.n_minibatches:
            raise ValueError(f"num_envs * n_steps ({self.batch_size}) must be divisible by "
                             f"n_minibatches ({self.n_minibatches})")
        if not 0 < self.gamma <= 1 or not 0 <= self.gae_lambda <= 1:
            raise ValueError(f"gamma must be in (0, 1] and gae_lambda in [0, 1], got "
                             f"{self.gamma}, {self.gae_lambda}")
        if self.memory_capacity < 1 or self.memory_keep < 1:  # checked even while unused
            raise ValueError(f"memory_capacity and memory_keep must be >= 1, got "
                             f"{self.memory_capacity}, {self.memory_keep}")
        self.memory_config()
        self.scene_config()  # unknown or invalid overrides fail here, not mid-run
        self.task_config()
        self._check_stages()

    def _check_stages(self) -> None:
        shape = 'a list of {"from_steps": N, "task": {...}}'
        if not isinstance(self.stages, list):
            raise ValueError(f"stages must be {shape}, got {self.stages!r}")
        previous = 0
        for number, stage in enumerate(self.stages, 1):
            if not isinstance(stage, dict) or set(stage) != {"from_steps", "task"}:
                raise ValueError(f"stage {number} must be {{'from_steps': N, 'task': {{...}}}}, "
                                 f"got {stage!r}")
            start, changes = stage["from_steps"], stage["task"]
            # Stages begin at iteration starts, so a step between two would never be the
            # stage's own start.
            if (type(start) is not int or not previous < start < self.total_steps
                    or start % self.batch_size):
                raise ValueError(f"stage {number}: from_steps must be a multiple of num_envs * "
                                 f"n_steps ({self.batch_size}) in ({previous}, "
                                 f"{self.total_steps}) (after the stage before, before "
                                 f"total_steps), got {start!r}")
            if not isinstance(changes, dict):
                raise ValueError(f"stage {number}: task must be a dict of TaskConfig fields, "
                                 f"got {changes!r}")
            outside = sorted(set(changes) - set(TRAINING_ONLY_FIELDS))
            if outside:
                raise ValueError(f"stage {number} may change only training-only task fields "
                                 f"{list(TRAINING_ONLY_FIELDS)}; got {outside}")
            previous = start
            try:
                self.task_config_at(start)  # an invalid value fails here, not mid-run
            except ValueError as error:
                raise ValueError(f"stage {number}: {error}") from None

    def check_branch_of(self, source: TrainConfig) -> None:
        """A run branched from `source`'s snapshot takes its whole state, so the fields
        that shape that state must stay as they were."""
        def fixed(config: TrainConfig, name: str):
            value = getattr(config, name)
            if name == "task":
                value = {k: v for k, v in value.items() if k not in TRAINING_ONLY_FIELDS}
            return value

        changed = [f"{name}: {fixed(source, name)!r} -> {fixed(self, name)!r}"
                   for name in BRANCH_FIXED if fixed(self, name) != fixed(source, name)]
        if changed:
            raise ValueError(f"a branch keeps {', '.join(BRANCH_FIXED)} (of task, all but "
                             f"{', '.join(TRAINING_ONLY_FIELDS)}) of the run it branches from; "
                             f"changed: {'; '.join(changed)}")

    def check_task_change_applies(self, source: TrainConfig, env_steps: int) -> None:
        """A branch at `env_steps` that changes a `task` field which one of its own stages,
        begun by then, sets again would never train with the change: refused."""
        begun = enumerate(self.stages[:self.stage_at(env_steps)], 1)
        retouched = [f"{name} (stage {number})" for number, stage in begun
                     for name in sorted(stage["task"])
                     if self.task.get(name) != source.task.get(name)]
        if retouched:
            raise ValueError(f"the branch changes task field(s) that a stage begun by "
                             f"{env_steps} steps sets again, so the change would never apply: "
                             f"{', '.join(retouched)}; change the stage instead")

    @property
    def batch_size(self) -> int:
        return self.num_envs * self.n_steps

    def memory_config(self) -> MemoryResetConfig | None:
        """The memory resets of training, None where there are none."""
        if self.memory_reset_prob == 0:
            return None
        return MemoryResetConfig(self.memory_reset_prob, self.memory_capacity, self.memory_keep)

    def scene_config(self) -> SceneConfig:
        return override(SceneConfig(), **self.scene)

    def task_config(self) -> TaskConfig:
        return override(TaskConfig(), **self.task)

    def stage_at(self, env_steps: int) -> int:
        """The stage an iteration starting at `env_steps` trains in: 0 before the first
        of `stages`, else its number."""
        return sum(stage["from_steps"] <= env_steps for stage in self.stages)

    def task_config_at(self, env_steps: int) -> TaskConfig:
        """The training task of the iteration that starts at `env_steps`: `task`, then the
        changes of every stage begun by then."""
        changes = dict(self.task)
        for stage in self.stages[:self.stage_at(env_steps)]:
            changes.update(stage["task"])
        return override(TaskConfig(), **changes)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> TrainConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown training option(s) {unknown}; valid: {sorted(known)}")
        return cls(**values)

    @classmethod
    def from_saved(cls, values: dict) -> TrainConfig:
        """A run's saved configuration, from whichever version saved it (SAVED_BEFORE)."""
        return cls.from_dict({**SAVED_BEFORE, **values})

    def save(self, path: Path) -> None:
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path: Path) -> TrainConfig:
        try:
            values = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as error:
            raise ValueError(f"cannot read training config {path}: {error}") from error
        return cls.from_dict(values)
