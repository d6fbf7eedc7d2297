"""The structure a blueprint leaves standing: what the arm builds."""

import math
from dataclasses import astuple

import numpy as np
import pytest

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig
from bridgecraft.design import design
from bridgecraft.design.structure import (
    ORDER_TOLERANCE,
    _buildable_order,
    angle_about_x,
    final_structure,
    first_unsupported_block,
)
from bridgecraft.sim import BridgeSim


def test_oracle_structure_is_its_blueprint_settled_and_bottom_up():
    scene, gap = SceneConfig(), 0.40
    blueprint = design(gap, 0.0)
    structure = final_structure(blueprint, scene, gap)
    assert sorted(i.block for i in structure) == sorted(i.block for i in blueprint)
    by_block = {i.block: i for i in blueprint}
    for placed in structure:
        assert placed.angle == by_block[placed.block].angle  # snapped onto the grid
        assert placed.y == pytest.approx(by_block[placed.block].y, abs=1e-3)
    assert [i.angle for i in structure] == [90.0] * 3 + [0.0] * 4  # pillars, then decks
    decks = [i.y for i in structure if i.angle == 0.0]
    assert decks == sorted(decks)  # laid left to right


def test_moved_and_removed_blocks_appear_once_where_they_ended():
    scene, gap = SceneConfig(), 0.10
    blueprint = [Instruction(0, 0.0, 0.145, 0.0), Instruction(1, 0.0, 0.3, 0.0),
                 Instruction(1, -0.35, 0.3, 0.0),  # block 1 sent back to staging
                 Instruction(0, 0.005, 0.145, 0.0)]  # block 0 moved again
    structure = final_structure(blueprint, scene, gap)
    assert [i.block for i in structure] == [0]
    assert structure[0].y == pytest.approx(0.005, abs=1e-3)


def test_angles_fold_onto_half_a_turn():
    assert angle_about_x([0.0, 1.0, 0.0, 0.0]) == pytest.approx(0.0, abs=1e-9)  # 180 deg
    assert angle_about_x([2 ** -0.5, -(2 ** -0.5), 0.0, 0.0]) == 90.0  # -90 is 90


def test_missing_block_is_refused():
    with pytest.raises(ValueError, match="names block 9; valid blocks are 0..6"):
        final_structure([Instruction(9, 0.0, 0.145, 0.0)], SceneConfig(), 0.1)


def test_a_leaning_block_comes_after_the_deck_it_leans_on():
    # The shape of the shipped policy's 0.32 m design: a block on the left cliff leaning at
    # 39 degrees on a deck that lies on a pillar. The leaning block's lowest point is below
    # the deck's, so bottom-up it would come first, and alone it slides off.
    scene, gap = SceneConfig(), 0.32
    pillar, deck, leaning = (Instruction(0, -0.072, 0.06, 90.0),
                             Instruction(1, -0.071, 0.145, 0.0),
                             Instruction(2, -0.161, 0.177, 39.0))
    structure = final_structure([pillar, deck, leaning], scene, gap)
    assert [i.block for i in structure] == [0, 1, 2]
    alone = BridgeSim(scene, gap=gap)
    alone.place(*astuple(structure[0]))
    alone.place(*astuple(structure[2]))
    y, z = alone.block_poses()[2, 1:3]
    assert math.hypot(y - structure[2].y, z - structure[2].z) > 10 * ORDER_TOLERANCE


class _RuleSim:
    """A stand-in for the design simulator: block 0 settles 4 mm off its aim, block 1 stays
    only on block 0, block 2 only once block 1 is there (else it slides 45 mm)."""

    def __init__(self):
        self.placed: dict[int, tuple[float, float, float]] = {}

    def get_state(self):
        return dict(self.placed)

    def set_state(self, state):
        self.placed = dict(state)

    def place(self, block, y, z, angle):
        slip = {0: 0.004, 1: 0.0 if 0 in self.placed else 0.05,
                2: 0.0 if 1 in self.placed else 0.045}[block]
        self.placed[block] = (y + slip, z, angle)

    def block_poses(self):
        poses = np.zeros((3, 7))
        poses[:, 3] = 1.0
        for block, (y, z, angle) in self.placed.items():
            half = math.radians(angle) / 2
            poses[block] = [0.0, y, z, math.cos(half), math.sin(half), 0.0, 0.0]
        return poses


def test_a_block_that_settles_off_its_aim_does_not_undo_the_order_after_it():
    layered = [Instruction(0, -0.07, 0.06, 90.0), Instruction(2, -0.16, 0.18, 39.0),
               Instruction(1, -0.07, 0.145, 0.0)]
    order = _buildable_order(layered, _RuleSim())
    assert [i.block for i in order] == [0, 1, 2]


def test_a_block_that_needs_support_is_reported():
    scene, gap = SceneConfig(), 0.30
    structure = final_structure(design(gap, 0.0), scene, gap)
    assert first_unsupported_block(structure, scene, gap) is None  # the oracle's Π
    # A deck laid from the left cliff with its centre over the gap tips in; the pillars
    # after it are not judged.
    overhang = Instruction(5, -gap / 2 + scene.block_length / 4,
                           scene.cliff_height + scene.block_thickness / 2, 0.0)
    assert first_unsupported_block([overhang] + structure[:2], scene, gap) == 5
