"""The design episode: a designer in the environment for one gap, and what it built."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from bridgecraft.blueprint import Blueprint, Instruction
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.designers.protocol import Designer
from bridgecraft.env import BridgeEnv
from bridgecraft.env.tasks import Case


@dataclass
class DesignOutcome:
    width: float
    center: float
    designer: str
    success: bool
    blocks_used: int
    flatness: float  # R_flat of the final state: d - total height variation, 0 if not built
    roughness_m: float  # total height variation of the skyline over the gap
    reward: float  # the episode's return
    final_step_reward: float  # the last step's reward: what each further step would earn
    instructions: list[Instruction]
    settle_steps: int
    frames: list[np.ndarray] = field(default_factory=list, repr=False)
    # Every block's length where they are not all the unit length (the paper's): None there.
    block_lengths: tuple[float, ...] | None = None

    @property
    def blueprint(self) -> Blueprint:
        """The instructions, with their blocks' lengths where those differ from the paper's."""
        lengths = self.block_lengths
        return Blueprint(self.instructions,
                         None if lengths is None else dict(enumerate(lengths)))

    def to_dict(self) -> dict:
        return {
            "width": self.width, "center": self.center, "designer": self.designer,
            "success": self.success, "blocks_used": self.blocks_used,
            "flatness": self.flatness, "roughness_m": self.roughness_m, "reward": self.reward,
            "final_step_reward": self.final_step_reward, "steps": len(self.instructions),
            "settle_steps": self.settle_steps,
            "block_lengths": None if self.block_lengths is None else list(self.block_lengths),
            "instructions": self.blueprint.to_list(),
        }


def run_design(width: float, designer: Designer, center: float = 0.0, seed: int = 0,
               record: bool = False, scene: SceneConfig | None = None,
               task: TaskConfig | None = None,
               block_lengths: tuple[float, ...] | None = None) -> DesignOutcome:
    """One episode on a gap of `width` metres; `record` keeps a frame per instruction;
    `block_lengths` fixes the episode's blocks (else the scene's, or the task's draw).
    The environment's reset refuses (ValueError) a valley off the action grid's y range before
    the designer starts, so that every designer refuses the same cases in the same words.
    Where the blocks are not all the paper's, the outcome holds their lengths, and its
    blueprint says how long each block is (`bridgecraft.blueprint`), so that a builder can
    match it to its blocks."""
    # A policy that sees block lengths plays an env that shows them (its own tokens).
    env = BridgeEnv(scene, task, render_mode="rgb_array" if record else None,
                    observe_sizes=getattr(designer, "observes_sizes", False))
    options = {"gap": width, "center": center}
    if block_lengths is not None:
        options["block_lengths"] = block_lengths
    try:
        observation, _ = env.reset(seed=seed, options=options)
        designer.start(env)
        frames = [env.render()] if record else []
        instructions, total_reward, settle_steps = [], 0.0, 0
        info = {"success": False, "blocks_used": 0,
                "reward_terms": {"flatness": 0.0, "total": 0.0}}
        for _ in range(env.task.horizon):
            action = designer.act(observation)
            if action is None:
                break
            observation, reward, terminated, truncated, info = env.step(action)
            instructions.append(env.decode(action))
            total_reward += reward
            settle_steps += info["settle_steps"]
            if record:
                frames.append(env.render())
            if terminated or truncated:
                break
        blocks = env.episode_scene
        return DesignOutcome(
            width=width, center=center, designer=designer.name,
            success=bool(env.sim.is_success()), blocks_used=int(env.sim.active.sum()),
            flatness=float(info["reward_terms"]["flatness"]), roughness_m=env.sim.roughness(),
            reward=float(total_reward),
            final_step_reward=float(info["reward_terms"]["total"]),
            instructions=instructions, settle_steps=settle_steps,
            frames=frames, block_lengths=None if blocks.unit_blocks else blocks.lengths)
    finally:
        env.close()


def standing_designs(designer: Designer, cases: Iterable[Case]) -> Iterator[tuple[Case,
                                                                                DesignOutcome]]:
    """Each case designed by `designer` (its gap and centre), with its outcome, where the
    design stands: what the benchmarks that judge designs (margin, noise, cracks) judge."""
    for case in cases:
        outcome = run_design(case.gap, designer, center=case.center)
        if outcome.success:
            yield case, outcome
