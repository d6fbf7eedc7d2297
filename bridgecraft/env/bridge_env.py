"""BridgeEnv: the paper's blueprint-design MDP with the Gymnasium API.

- Observation: (N + 2, 14) float32 tokens, see `bridgecraft.env.observation`.
- Action: MultiDiscrete (block, y bin, z bin, angle bin) on the TaskConfig grids. A target
  whose footprint misses the valley is the reset action: the block returns to staging.
- Reward: the paper's four-part reward on the settled state after every step
  (`bridgecraft.env.reward`, with our training-only terms at weight 0 by default); `info`
  carries each term.
- Placement noise (ours, for training; off in the paper's MDP): with
  `TaskConfig.placement_noise_m` or `placement_noise_deg` > 0 each target is offset by
  Gaussian noise before the teleport, drawn from the env's stream; `info["placement_offset"]`
  holds the offset applied.
- Sealed deck (ours, for training; off in the paper's MDP): with `TaskConfig.sealed_deck`
  a step succeeds (R_succ, and the terms that need success) only if rays
  `SceneConfig.crack_width` apart pass too (`BridgeSim.is_sealed`: no crack in the deck
  wider than that); with `TaskConfig.support_margin_m` > 0, only if every lying block's
  centre of mass is that far inside what holds it up (`design.robustness.support_margins`).
  `info["success"]` is that success.
- Episodes last `TaskConfig.horizon` steps (truncation), as in the paper; set
  `terminate_on_success` to end them at the first success instead.
- Gap: a hard case with probability `hard_case_prob` (settable at run time by a curriculum,
  also through a vector env's `set_attr`), otherwise uniform on the task space.
- Block budget (ours, for training; off in the paper's MDP): with probability
  `TaskConfig.block_budget_prob`, or by `reset(options={"blocks_available": k})`, only
  blocks 0 .. k - 1 may be placed, k being the oracle's count for the gap; the others stay in
  staging, typed unavailable in the observation, and an action that picks one is refused.
  It applies to blocks of the paper's one length only (the oracle's blocks of a mix are not
  the first k).
- Block lengths (ours, beyond the paper): the scene's (`SceneConfig.block_lengths`), unless
  the task draws them for each episode (`TaskConfig.block_length_choices`), unless
  `reset(options={"block_lengths": [...]})` fixes them for one. The episode's blocks are
  `episode_scene`; a new mix compiles a new simulator. With `observe_sizes`
  (`bridgecraft/BridgeSizes-v0`, `bridgecraft.env.sized`) the observation carries every
  block's length.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from bridgecraft.blueprint import Instruction
from bridgecraft.config import (
    SceneConfig,
    TaskConfig,
    check_block_lengths,
    check_probability,
    is_real,
)
from bridgecraft.design import min_blocks_or_none
from bridgecraft.design.robustness import support_margins
from bridgecraft.env.actions import ActionCodec
from bridgecraft.env.observation import object_dim, observe
from bridgecraft.env.reward import reward_terms
from bridgecraft.env.tasks import Case, check_valley, sample_case
from bridgecraft.sim import BridgeSim, check_center, check_gap


class BridgeEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, scene: SceneConfig | None = None, task: TaskConfig | None = None,
                 render_mode: str | None = None, observe_sizes: bool = False):
        self.scene = scene if scene is not None else SceneConfig()
        self.task = task if task is not None else TaskConfig()
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.observe_sizes = observe_sizes
        self.hard_case_prob = self.task.hard_case_prob
        self.codec = ActionCodec(self.scene.num_blocks, self.task)
        self.action_space = gym.spaces.MultiDiscrete(self.codec.nvec)
        self.observation_space = gym.spaces.Box(
            -np.inf, np.inf, dtype=np.float32, shape=(
                self.scene.num_blocks + 2, object_dim(observe_sizes)))
        self.sim = BridgeSim(self.scene)
        self.case = Case(self.sim.gap, self.sim.center)
        self.step_count = 0
        self.blocks_available = self.scene.num_blocks
        self._renderer = None

    @property
    def hard_case_prob(self) -> float:
        return self._hard_case_prob

    @hard_case_prob.setter
    def hard_case_prob(self, value: float) -> None:
        self._hard_case_prob = check_probability(value)

    @property
    def episode_scene(self) -> SceneConfig:
        """The scene of this episode: `scene` with the episode's blocks."""
        return self.sim.config

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Options: `gap` and `center` fix the case (otherwise sampled; the valley must lie on
        the action grid's y range, `check_valley`); `hard_case_prob`;
        `blocks_available` fixes the block budget (otherwise drawn, see the module's doc);
        `block_lengths` fixes every block's length (otherwise the scene's or drawn)."""
        options = self._checked_options(options or {})  # a bad option changes nothing
        super().reset(seed=seed)
        if "hard_case_prob" in options:
            self.hard_case_prob = options["hard_case_prob"]
        case = sample_case(self.np_random, self.scene, self.task, self.hard_case_prob)
        self.case = case = Case(options.get("gap", case.gap), options.get("center", case.center),
                                options.get("block_lengths", case.lengths))
        if len({"gap", "center"} & options.keys()) == 1:  # the other was drawn just now
            check_valley(case.gap, case.center, self.task)
        self._use_blocks(case)
        # The simulator's seed draws per-block friction when SceneConfig.friction_noise > 0.
        self.sim.reset(case.gap, case.center, seed=int(self.np_random.integers(2**31)))
        self.step_count = 0
        self.blocks_available = self._block_budget(options.get("blocks_available"))
        return self.current_observation(), {"gap": case.gap, "center": case.center,
                                     "hard": case.is_hard(self.scene, self.task)}

    def step(self, action):
        instruction = self.codec.decode(action)
        if instruction.block >= self.blocks_available:
            raise ValueError(f"block {instruction.block} is not available in this episode: "
                             f"its budget is blocks 0 to {self.blocks_available - 1}")
        offset = self._placement_offset()
        result = self.sim.place(instruction.block, instruction.y + offset["y"],
                                instruction.z + offset["z"], instruction.angle + offset["angle"])
        self.step_count += 1
        heights, on_block = self.sim.skyline_caster.cast(self.sim.data)
        covered = self.sim.skyline_caster.covered(heights, on_block)
        buildable = not covered.all() or self._buildable()
        blocks_used = int(self.sim.active.sum())
        # The top of a flat deck lying on the cliff tops: R_level's target height.
        deck_height = self.scene.cliff_height + self.scene.block_thickness
        terms = reward_terms(covered, heights, blocks_used, self.scene.num_blocks, self.task,
                             on_block=on_block, deck_height=deck_height, buildable=buildable)
        success = bool(terms.success)
        info = {
            "success": success,
            "blocks_used": blocks_used,
            "reward_terms": terms.to_dict(),
            "settle_steps": result.settle_steps,
            "settle_cap_hit": result.cap_hit,
            "lifted": result.lifted,
            "peak_rise_speed": result.peak_rise_speed,
            "reset_action": result.reset_action,
            "reset_blocks": result.reset_blocks,
            "instruction": instruction.to_dict(),
            "placement_offset": offset,
        }
        terminated = success and self.task.terminate_on_success
        truncated = self.step_count >= self.task.horizon
        return self.current_observation(), terms.total, terminated, truncated, info

    def _buildable(self) -> bool:
        """The training-only tests of a bridge the rays pass (TaskConfig.sealed_deck,
        support_margin_m; both off: True). Run only then: the dense rays cost five times
        the paper's."""
        if self.task.sealed_deck and not self.sim.is_sealed():
            return False
        margin = self.task.support_margin_m
        return margin == 0 or all(inside >= margin
                                  for inside in support_margins(self.sim).values())

    def _placement_offset(self) -> dict[str, float]:
        """The teleport's error for this placement (TaskConfig.placement_noise_m and _deg):
        Gaussian offsets in y, z (metres) and angle (degrees) from the env's own stream, so a
        seeded episode repeats; nothing is drawn for a noise of 0, so that runs without it
        keep the paper's random stream. It applies to every target, a reset action's too."""
        offset = {"y": 0.0, "z": 0.0, "angle": 0.0}
        noise_m, noise_deg = self.task.placement_noise_m, self.task.placement_noise_deg
        if noise_m > 0:
            offset["y"], offset["z"] = (float(v) for v in self.np_random.normal(0.0, noise_m, 2))
        if noise_deg > 0:
            offset["angle"] = float(self.np_random.normal(0.0, noise_deg))
        return offset

    def _use_blocks(self, case: Case) -> None:
        """The simulator of the case's blocks: the current one if they are its blocks, else a
        new one (a model is compiled for its blocks' sizes)."""
        scene = case.scene_of(self.scene)
        if scene != self.sim.config:
            self.close()  # the renderer draws the old model
            self.sim = BridgeSim(scene, case.gap, case.center)

    def get_state(self) -> dict:
        """The episode in progress, for exact resumption (plain Python types)."""
        lengths = None if self.case.lengths is None else list(self.case.lengths)
        return {"sim": self.sim.get_state(), "step_count": self.step_count,
                "block_lengths": lengths,
                "hard_case_prob": self.hard_case_prob, "blocks_available": self.blocks_available,
                "rng": self.np_random.bit_generator.state}

    def set_state(self, state: dict) -> None:
        # States saved before blocks had lengths of their own had the scene's blocks.
        lengths = state.get("block_lengths")
        case = Case(state["sim"]["gap"], state["sim"]["center"],
                    None if lengths is None else tuple(lengths))
        self._use_blocks(case)
        self.sim.set_state(state["sim"])
        self.case = Case(self.sim.gap, self.sim.center, case.lengths)
        self.step_count = state["step_count"]
        self.hard_case_prob = state["hard_case_prob"]
        # States saved before the block budget existed had every block available.
        self.blocks_available = state.get("blocks_available", self.scene.num_blocks)
        self.np_random.bit_generator.state = state["rng"]

    def encode(self, instruction: Instruction) -> np.ndarray:
        """The action that performs `instruction` (its values must lie on the grids)."""
        return self.codec.encode(instruction)

    def decode(self, action) -> Instruction:
        return self.codec.decode(action)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from bridgecraft.sim.render import SceneRenderer
            self._renderer = SceneRenderer(self.sim.model)
        return self._renderer.frame(self.sim.data)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def current_observation(self) -> np.ndarray:
        return observe(self.sim, self.step_count, self.task.horizon, self.task.reset_token,
                       self.blocks_available, sizes=self.observe_sizes)

    def _checked_options(self, options: dict[str, Any]) -> dict[str, Any]:
        """`reset`'s options, each validated (its error names the value and the valid range)."""
        checks = {"gap": lambda gap: check_gap(self.scene, gap), "center": check_center,
                  "hard_case_prob": check_probability, "blocks_available": self._check_budget,
                  "block_lengths": lambda lengths: check_block_lengths(
                      lengths, self.scene.num_blocks, "reset option block_lengths")}
        unknown = sorted(set(options) - set(checks))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; valid: {list(checks)}")
        checked = {name: checks[name](value) for name, value in options.items()}
        if "gap" in checked and "center" in checked:
            check_valley(checked["gap"], checked["center"], self.task)
        return checked

    def _check_budget(self, requested) -> int:
        is_integer = is_real(requested) and float(requested).is_integer()
        if not (is_integer and 1 <= requested <= self.scene.num_blocks):
            raise ValueError(f"blocks_available must be an integer in [1, "
                             f"{self.scene.num_blocks}], got {requested!r}")
        return int(requested)

    def _block_budget(self, requested: int | None) -> int:
        """Blocks this episode may place: `requested`, else the oracle's count with
        probability block_budget_prob (drawn only when it is > 0, so that runs without a
        budget keep the paper's random stream), else all."""
        num_blocks = self.scene.num_blocks
        if requested is not None:
            return requested
        prob = self.task.block_budget_prob
        if prob == 0.0 or self.np_random.random() >= prob:
            return num_blocks
        if not self.episode_scene.unit_blocks:  # the oracle's blocks are not the first k
            return num_blocks
        least = min_blocks_or_none(self.case.gap, self.case.center, self.episode_scene,
                                   self.task)
        return num_blocks if least is None else least  # no oracle design: no budget
