"""Checkpoints that load with `torch.load(..., weights_only=True)`.

A training checkpoint holds the policy, the optimisers, the curriculum, every environment's
episode in progress and the RNG states: `--resume` continues bit-exactly. A model file
(`save_model`) holds only what inference needs: the policy config and weights, plus a
description. Every tensor is saved on the CPU and loaded onto it, whatever device trained
it: a checkpoint written during a CUDA run resumes, or loads for inference, on a machine
without CUDA, and the learner moves what it loads to its own device.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from bridgecraft.agents.device import cpu_tensors
from bridgecraft.agents.policy import BlueprintPolicy, PolicyConfig
from bridgecraft.config import SceneConfig, TaskConfig, paper_mdp
from bridgecraft.env.observation import OBJECT_DIM, SIZED_OBJECT_DIM

FORMAT_VERSION = 1


def atomic_save(payload: dict, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(path.suffix + ".tmp")
    torch.save(cpu_tensors(payload), temporary)
    os.replace(temporary, path)


def load(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"checkpoint {path} does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises several types for corrupt or foreign files
        raise ValueError(f"{path} is not a bridgecraft checkpoint: {error}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT_VERSION:
        raise ValueError(f"{path} is not a bridgecraft checkpoint (format "
                         f"{FORMAT_VERSION} expected)")
    return payload


def file_sees_sizes(path: str | Path) -> bool:
    """Whether the model file's or checkpoint's policy has tokens with block lengths."""
    config = load(path)["policy_config"]
    return config.get("object_dim", OBJECT_DIM) == SIZED_OBJECT_DIM


def save_model(policy: BlueprintPolicy, path: Path, info: dict | None = None) -> None:
    atomic_save({"format": FORMAT_VERSION, "policy_config": policy.config.to_dict(),
                 "policy": policy.state_dict(), "info": info or {}}, path)


def load_policy(path: str | Path, num_y: int | None = None, num_z: int | None = None,
                num_angle: int | None = None) -> BlueprintPolicy:
    """The policy of a model file or a training checkpoint, checked against the env's sizes."""
    return _policy_from(load(path), path, num_y, num_z, num_angle)


def load_policy_and_tasks(path: str | Path) -> tuple[BlueprintPolicy, SceneConfig, TaskConfig]:
    """The policy and the scene and task it was trained on (defaults if the file does not
    say), the task with the paper's reward: a policy trained on a shaped reward is judged by
    the paper's."""
    return policy_and_tasks(load(path), path)


def policy_and_tasks(payload: dict, path) -> tuple[BlueprintPolicy, SceneConfig, TaskConfig]:
    """`load_policy_and_tasks` of a payload already loaded from `path`."""
    from bridgecraft.agents.train_config import TrainConfig

    saved = run_facts(payload)["train_config"]
    config = TrainConfig.from_dict(saved) if saved else TrainConfig()
    return (_policy_from(payload, path), config.scene_config(),
            paper_mdp(config.task_config()))


RUN_FACTS = ("train_config", "iteration", "env_steps", "wall_clock_s")


def run_facts(payload: dict) -> dict:
    """The training run's configuration and progress, from a training checkpoint (top
    level) or a model file (its `info`); None for what the file does not say."""
    info = payload.get("info", {})
    return {key: payload.get(key, info.get(key)) for key in RUN_FACTS}


def run_finished(facts: dict) -> bool:
    """Whether the run reached its budget, by its steps (not by the files present: a
    finished run keeps its model.pt in git but not its checkpoint.pt)."""
    steps, budget = facts.get("env_steps"), (facts.get("train_config") or {}).get("total_steps")
    return steps is not None and budget is not None and steps >= budget


def _policy_from(payload: dict, path, num_y=None, num_z=None, num_angle=None):
    config = PolicyConfig(**payload["policy_config"])
    if config.object_dim not in (OBJECT_DIM, SIZED_OBJECT_DIM):
        raise ValueError(f"checkpoint {path} was trained on {config.object_dim}-D object "
                         f"tokens; the envs have {OBJECT_DIM} (the paper's) or "
                         f"{SIZED_OBJECT_DIM} (with block lengths)")
    expected = {"num_y": num_y, "num_z": num_z, "num_angle": num_angle}
    for name, value in expected.items():
        if value is not None and getattr(config, name) != value:
            raise ValueError(f"checkpoint {path} has {getattr(config, name)} {name[4:]} bins; "
                             f"this environment has {value}")
    policy = BlueprintPolicy(config)
    policy.load_state_dict(payload["policy"])
    policy.eval()
    return policy
