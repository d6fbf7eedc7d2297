"""The structure a blueprint leaves standing: what the arm builds."""

import pytest

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig
from bridgecraft.design import design
from bridgecraft.design.structure import angle_about_x, final_structure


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
