"""Training-only signals (issue 47): the deck-level term, the shaped flatness term, the
placement noise, the sealed deck and the support margin, all off by default and reset by
`paper_mdp`."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bridgecraft.agents.train_config import TrainConfig
from bridgecraft.blueprint import Instruction
from bridgecraft.config import TRAINING_ONLY_FIELDS, TaskConfig, paper_mdp
from bridgecraft.design.oracle import design
from bridgecraft.design.robustness import support_margins
from bridgecraft.env import BridgeEnv
from bridgecraft.sim import BridgeSim

PRESET = Path(__file__).resolve().parents[1] / "configs" / "design_quality.json"
SIGNALS = {"c_level": 0.5, "level_tolerance": 0.02, "c_flat_shaped": 0.2,
           "flat_shaped_scale": 0.2}
NOISE = {"placement_noise_m": 0.003, "placement_noise_deg": 2.0}
# The 4-block T with a ramp tilted from each cliff onto its deck, on a 5-block gap
# (tests/test_oracle.py, scripts/ramp_bridges.py): it passes the paper's ray test.
RAMP_GAP = 0.30
RAMP_BRIDGE = [Instruction(0, 0.0, 0.06, 90.0), Instruction(1, 0.0, 0.145, 0.0),
               Instruction(2, -0.12, 0.16, 15.0), Instruction(3, 0.12, 0.16, -15.0)]
STAGING = Instruction(0, -0.35, 0.2, 0.0)  # a reset action for every gap the tests use
# Two decks on a pillar across a 0.20 m gap centred at -2.5 mm, the second deck laid
# `crack` past the first. A 5 mm crack lies between two of the paper's rays, which fall
# every centimetre from the left edge (-0.1025 m): at -2.5 mm on the first deck (it ends at
# 0), at +7.5 mm on the second (it starts at +5 mm).
CRACK_GAP, CRACK_CENTER = 0.20, -0.0025


# Two decks end to end on a 0.13 m gap: the right one's centre of mass is 5 mm short of
# its cliff's edge, and the teleport keeps it, held by the left deck's end face.
HANGING_GAP = 0.13
HANGING = [Instruction(0, -0.07, 0.15, 0.0), Instruction(1, 0.05, 0.15, 0.0)]


def cracked_deck(crack: float) -> list[Instruction]:
    return [Instruction(0, 0.0, 0.06, 90.0), Instruction(1, -0.06, 0.15, 0.0),
            Instruction(2, 0.06 + crack, 0.15, 0.0)]


def run(env: BridgeEnv, gap: float, instructions: list[Instruction], seed: int = 0):
    """The env's (reward, info) of every step of `instructions` on a gap centred at 0."""
    env.reset(seed=seed, options={"gap": gap, "center": 0.0})
    steps = []
    for instruction in instructions:
        _, reward, _, _, info = env.step(env.encode(instruction))
        steps.append((reward, info))
    return steps


def paper_total(terms: dict, task: TaskConfig) -> float:
    return (task.c_cons * terms["construction"] + task.c_succ * terms["success"]
            + task.c_flat * terms["flatness"] + task.c_mat * terms["material"])


@pytest.mark.parametrize("gap", [0.22, 0.32])
def test_level_is_one_for_the_oracles_flat_deck(gap):
    env = BridgeEnv(task=TaskConfig(**SIGNALS))
    _, info = run(env, gap, design(gap, 0.0, env.scene, env.task))[-1]
    terms = info["reward_terms"]
    assert info["success"] and terms["level"] == 1.0
    assert terms["flatness_shaped"] > 0.98  # a settled deck varies by a fraction of a mm


def test_a_ramp_is_less_level_and_less_flat_than_a_flat_deck():
    env = BridgeEnv(task=TaskConfig(**SIGNALS))
    _, ramp = run(env, RAMP_GAP, RAMP_BRIDGE)[-1]
    _, flat = run(env, RAMP_GAP, design(RAMP_GAP, 0.0, env.scene, env.task))[-1]
    assert ramp["success"] and flat["success"]  # both pass the paper's test ...
    assert ramp["reward_terms"]["flatness"] == 0.0  # ... and R_flat tells the ramp nothing
    assert ramp["reward_terms"]["level"] < 0.6 < flat["reward_terms"]["level"] == 1.0
    assert ramp["reward_terms"]["flatness_shaped"] < 0.5 * flat["reward_terms"]["flatness_shaped"]


def test_level_is_zero_with_no_block_and_partial_before_success():
    env = BridgeEnv(task=TaskConfig(**SIGNALS))
    _, empty = run(env, 0.22, [STAGING])[-1]
    assert empty["reward_terms"]["level"] == 0.0 and empty["reward_terms"]["construction"] == 0
    # Half the oracle's deck: a gradient before the bridge succeeds.
    _, half = run(env, 0.22, design(0.22, 0.0, env.scene, env.task)[:2])[-1]
    assert not half["success"] and 0.3 < half["reward_terms"]["level"] < 0.7
    assert half["reward_terms"]["flatness_shaped"] == 0.0  # gated on success, like R_flat


def test_weights_zero_leave_the_papers_reward_unchanged():
    gap = 0.32
    paper, zero_weights = TaskConfig(), TaskConfig(c_level=0.0, level_tolerance=0.05,
                                                   c_flat_shaped=0.0, flat_shaped_scale=0.3)
    plan = design(gap, 0.0)
    for (reward, info), (zero_reward, zero_info) in zip(run(BridgeEnv(task=paper), gap, plan),
                                                        run(BridgeEnv(task=zero_weights), gap,
                                                            plan)):
        assert zero_reward == reward == paper_total(info["reward_terms"], paper)  # bit for bit
        assert zero_info["reward_terms"]["total"] == reward
    # Weighted, each term adds its weight times its value.
    shaped = TaskConfig(**SIGNALS)
    for reward, info in run(BridgeEnv(task=shaped), gap, plan):
        terms = info["reward_terms"]
        assert reward == pytest.approx(paper_total(terms, shaped) + 0.5 * terms["level"]
                                       + 0.2 * terms["flatness_shaped"])


def test_placement_noise_is_reproducible_from_the_seed_and_off_by_default():
    noisy = TaskConfig(**NOISE)
    plan = design(0.32, 0.0)
    first = run(BridgeEnv(task=noisy), 0.32, plan, seed=3)
    again = run(BridgeEnv(task=noisy), 0.32, plan, seed=3)
    other = run(BridgeEnv(task=noisy), 0.32, plan, seed=4)
    offsets = [info["placement_offset"] for _, info in first]
    assert offsets == [info["placement_offset"] for _, info in again]
    assert [r for r, _ in first] == [r for r, _ in again]
    assert offsets != [info["placement_offset"] for _, info in other]
    assert all(offset["y"] and offset["z"] and offset["angle"] for offset in offsets)
    # Off: a zero offset, and nothing drawn from the env's stream (the paper's episodes).
    for task in (TaskConfig(), paper_mdp(noisy)):
        env = BridgeEnv(task=task)
        env.reset(seed=3, options={"gap": 0.32, "center": 0.0})
        before = env.np_random.bit_generator.state
        _, _, _, _, info = env.step(env.encode(plan[0]))
        assert info["placement_offset"] == {"y": 0.0, "z": 0.0, "angle": 0.0}
        assert env.np_random.bit_generator.state == before


def test_placement_noise_has_the_configured_spread():
    env = BridgeEnv(task=TaskConfig(**NOISE))
    env.reset(seed=0, options={"gap": 0.22, "center": 0.0})
    # A reset action of a block in staging moves nothing: many draws, no physics.
    offsets = [env.step(env.encode(STAGING))[4]["placement_offset"] for _ in range(29)]
    for _ in range(13):
        env.reset()
        offsets += [env.step(env.encode(STAGING))[4]["placement_offset"] for _ in range(29)]
    spread = {axis: np.std([offset[axis] for offset in offsets]) for axis in ("y", "z", "angle")}
    assert spread["y"] == pytest.approx(0.003, rel=0.15)
    assert spread["z"] == pytest.approx(0.003, rel=0.15)
    assert spread["angle"] == pytest.approx(2.0, rel=0.15)


def test_placement_noise_moves_the_placed_block_by_its_offset():
    """A deck dropped flat onto the valley floor settles where it was put: with noise, its y
    differs from the noise-free one by the offset drawn (the floor takes z and the angle)."""
    deck = Instruction(0, 0.0, 0.03, 0.0)
    exact_y = placed_y(BridgeEnv(), deck, seed=0)[0]
    drawn = []
    for seed in range(4):
        y, offset = placed_y(BridgeEnv(task=TaskConfig(placement_noise_m=0.003)), deck, seed)
        assert y - exact_y == pytest.approx(offset["y"], abs=5e-4)
        drawn.append(offset["y"])
    assert max(map(abs, drawn)) > 5e-4  # the check is not vacuous


def placed_y(env: BridgeEnv, instruction: Instruction, seed: int) -> tuple[float, dict]:
    """y of the placed block once settled, and the placement's offset."""
    env.reset(seed=seed, options={"gap": 0.30, "center": 0.0})
    obs, _, _, _, info = env.step(env.encode(instruction))
    return float(obs[instruction.block, 1]), info["placement_offset"]


def test_the_papers_rays_pass_a_crack_that_the_sealed_test_finds():
    sim = BridgeSim(gap=CRACK_GAP, center=CRACK_CENTER)
    for instruction in cracked_deck(0.005):
        sim.place(instruction.block, instruction.y, instruction.z, instruction.angle)
    assert sim.is_success() and not sim.is_sealed()
    sim.reset()
    for instruction in cracked_deck(0.0):
        sim.place(instruction.block, instruction.y, instruction.z, instruction.angle)
    assert sim.is_success() and sim.is_sealed()


def test_the_sealed_rays_follow_the_gap_and_are_crack_width_apart():
    sim = BridgeSim(gap=CRACK_GAP, center=CRACK_CENTER)
    first = sim.sealed_caster
    sim.reset(0.30, 0.01)
    ys = sim.sealed_caster.ys
    assert sim.sealed_caster is not first
    assert ys[0] == pytest.approx(0.01 - 0.15) and ys[-1] == pytest.approx(0.01 + 0.15)
    assert np.diff(ys).max() <= sim.config.crack_width + 1e-12


@pytest.mark.parametrize("crack", [0.0, 0.005])
def test_a_sealed_deck_is_what_training_success_needs(crack):
    steps = {}
    for sealed in (False, True):
        env = BridgeEnv(task=TaskConfig(sealed_deck=sealed))
        env.reset(seed=0, options={"gap": CRACK_GAP, "center": CRACK_CENTER})
        for instruction in cracked_deck(crack):
            _, reward, _, _, info = env.step(env.encode(instruction))
        steps[sealed] = reward, info
    (paper_reward, paper), (sealed_reward, sealed) = steps[False], steps[True]
    assert paper["success"]
    assert sealed["success"] == (crack == 0.0)
    # A crack fails success and every term that needs it, not the rays' coverage.
    assert sealed["reward_terms"]["construction"] == paper["reward_terms"]["construction"]
    assert (sealed_reward == paper_reward) == (crack == 0.0)
    if crack:
        assert sealed["reward_terms"]["material"] == sealed["reward_terms"]["flatness"] == 0.0


def test_a_supported_deck_is_what_training_success_needs_with_a_support_margin():
    paper = run(BridgeEnv(), HANGING_GAP, HANGING)[-1][1]
    env = BridgeEnv(task=TaskConfig(support_margin_m=0.005))
    supported = run(env, HANGING_GAP, HANGING)[-1][1]
    margins = support_margins(env.sim)
    assert paper["success"] and env.sim.is_success() and not supported["success"]
    assert margins[1] < 0 < 0.005 < margins[0]  # the right deck hangs; the left is held
    # The oracle's T has its decks on the pillar and the cliffs, centimetres inside.
    flat = design(0.22, 0.0, env.scene, env.task)
    assert run(BridgeEnv(task=TaskConfig(support_margin_m=0.01)), 0.22, flat)[-1][1]["success"]


def test_paper_mdp_resets_every_training_signal():
    trained = TaskConfig(**SIGNALS, **NOISE, c_mat=1.0, horizon=20, sealed_deck=True,
                         support_margin_m=0.008)
    assert paper_mdp(trained) == TaskConfig(horizon=20)
    assert {*SIGNALS, *NOISE, "sealed_deck", "support_margin_m"} <= set(TRAINING_ONLY_FIELDS)


@pytest.mark.parametrize(("field", "value", "message"), [
    ("c_level", -0.1, r"TaskConfig.c_level must be a finite number >= 0.0, got -0.1"),
    ("c_level", math.nan, r"TaskConfig.c_level must be a finite number >= 0.0, got nan"),
    ("level_tolerance", 0.0, r"TaskConfig.level_tolerance must be a finite number in "
                             r"\(0.0, 0.1\], got 0.0"),
    ("c_flat_shaped", "1", r"TaskConfig.c_flat_shaped must be a finite number >= 0.0, got '1'"),
    ("flat_shaped_scale", -1.0, r"TaskConfig.flat_shaped_scale must be a finite number in "
                                r"\(0.0, 1.0\], got -1.0"),
    ("placement_noise_m", 0.1, r"TaskConfig.placement_noise_m must be a finite number in "
                               r"\[0.0, 0.05\], got 0.1"),
    ("placement_noise_deg", -2.0, r"TaskConfig.placement_noise_deg must be a finite number in "
                                  r"\[0.0, 15.0\], got -2.0"),
    ("sealed_deck", 1, r"TaskConfig.sealed_deck must be true or false, got 1"),
    ("support_margin_m", 0.1, r"TaskConfig.support_margin_m must be a finite number in "
                              r"\[0.0, 0.06\], got 0.1"),
])
def test_bad_values_are_refused_with_the_field_and_its_range(field, value, message):
    with pytest.raises(ValueError, match=message):
        TaskConfig(**{field: value})


def test_the_design_quality_preset_loads_and_evaluates_in_the_papers_mdp():
    config = TrainConfig.load(PRESET)
    task = config.task_config()
    assert task.c_level > 0 and task.c_flat_shaped > 0
    assert task.placement_noise_m == 0.0 and task.placement_noise_deg == 0.0  # docs/TRAINING.md
    assert config.total_steps == 10_000_000  # the budget
    assert config.length_scale == 20 and task.c_mat == 1.0
    assert paper_mdp(task) == TaskConfig()


@pytest.mark.parametrize("name, change", [
    ("design_quality_memory.json", {"memory_reset_prob": 0.5, "memory_capacity": 64,
                                    "memory_keep": 4}),
    ("design_quality_noise.json", {"task.placement_noise_m": 0.002,
                                   "task.placement_noise_deg": 1.0}),
    ("design_quality_sealed.json", {"task.sealed_deck": True}),
    ("design_quality_support.json", {"task.support_margin_m": 0.008}),
    ("design_quality_staged.json", {"stages": [{"from_steps": 3_276_800,
                                                "task": {"sealed_deck": True}}]}),
])
def test_each_ablation_config_is_the_preset_with_its_one_change(name, change):
    preset = TrainConfig.load(PRESET).to_dict()
    config = TrainConfig.load(PRESET.parent / name)
    changed = config.to_dict()
    for key, value in change.items():
        section, _, field = key.rpartition(".")
        target = changed[section] if section else changed
        assert target.pop(field) == value
        (preset[section] if section else preset).pop(field, None)
    assert changed == preset  # nothing else differs
    assert paper_mdp(config.task_config()) == TaskConfig()  # evaluated in the paper's MDP
