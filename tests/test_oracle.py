"""The oracle designer: paper widths, and the sweep over the task space."""

import numpy as np
import pytest

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.design import DesignError, design, min_blocks
from bridgecraft.env import BridgeEnv


def build(env, gap, center):
    env.reset(seed=0, options={"gap": gap, "center": center})
    instructions = design(gap, center, env.scene, env.task)
    info = {}
    for instruction in instructions:
        info = env.step(env.encode(instruction))[4]
    return instructions, info


@pytest.mark.parametrize("width, blocks", [(0.10, 1), (0.22, 3), (0.32, 5), (0.40, 7)])
def test_paper_widths(width, blocks):
    env = BridgeEnv()
    instructions, info = build(env, width, 0.0)
    assert len(instructions) == blocks
    assert info["success"] and info["blocks_used"] == blocks


def test_design_shape():
    """T shape: one pillar then two decks abutting over it."""
    pillar, left_deck, right_deck = design(0.22, 0.0)
    assert pillar.angle == 90.0 and pillar.z == pytest.approx(0.06)
    assert left_deck.angle == right_deck.angle == 0.0
    assert right_deck.y - left_deck.y == pytest.approx(0.12)
    assert (left_deck.y + right_deck.y) / 2 == pytest.approx(pillar.y)


def test_material_grows_with_width():
    scene, task = SceneConfig(), TaskConfig()
    counts = [min_blocks(g, 0.0, scene, task) for g in np.linspace(0.06, 0.46, 81)]
    assert counts == sorted(counts)
    assert set(counts) == {1, 3, 5, 7}


def test_too_wide_is_a_design_error():
    with pytest.raises(DesignError, match="0.4790"):
        design(0.479, 0.0)


def sweep(count, seed):
    env = BridgeEnv()
    rng = np.random.default_rng(seed)
    failures = []
    for _ in range(count):
        gap = rng.uniform(0.06, 0.42)
        center = rng.uniform(-0.05, 0.05)
        _, info = build(env, gap, center)
        if not info["success"]:
            failures.append((gap, center))
    return failures


def test_oracle_sweep_fast_subset():
    assert sweep(60, seed=1) == []


@pytest.mark.slow
def test_oracle_sweep_500_widths():
    failures = sweep(500, seed=0)
    assert len(failures) <= 5, failures  # >= 99 % success


def test_oracle_is_minimal_among_flat_bridges_only():
    """A ramp passes the paper's success test too: on a 5-block gap, a T with one block tilted
    from each cliff onto the deck stands with 4 (docs/results/strategies.md,
    scripts/ramp_bridges.py)."""
    env = BridgeEnv()
    gap = 0.30
    assert min_blocks(gap, 0.0, env.scene, env.task) == 5
    env.reset(seed=0, options={"gap": gap, "center": 0.0})
    ramp_bridge = [Instruction(0, 0.0, 0.06, 90.0), Instruction(1, 0.0, 0.145, 0.0),
                   Instruction(2, -0.12, 0.16, 15.0), Instruction(3, 0.12, 0.16, -15.0)]
    for instruction in ramp_bridge:
        info = env.step(env.encode(instruction))[4]
    assert info["success"] and info["blocks_used"] == 4
    assert info["reward_terms"]["flatness"] == 0.0  # a ramp, not a flat deck
