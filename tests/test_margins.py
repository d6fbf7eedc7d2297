"""Leaning blocks' holds on the corners they rest on, widened before the arm builds them."""

import pytest
from policy_designs import LEANING_CENTER, LEANING_GAP, LEANING_STRUCTURE

from bridgecraft.config import SceneConfig
from bridgecraft.design import design
from bridgecraft.design.margins import (
    CORNER_OVERLAP,
    buildable_structure,
    corner_holds,
    widen_corner_holds,
)
from bridgecraft.design.structure import final_structure
from bridgecraft.sim import BridgeSim

SCENE = SceneConfig()
GAP, CENTER, STRUCTURE = LEANING_GAP, LEANING_CENTER, LEANING_STRUCTURE
ON_THE_CORNER = 4  # index of the block leaning on the deck's corner


def test_corner_hold_of_a_block_leaning_on_a_decks_end():
    holds = corner_holds(STRUCTURE[ON_THE_CORNER], STRUCTURE[:ON_THE_CORNER], SCENE)
    assert len(holds) == 1
    hold, end = holds[0]
    assert hold == pytest.approx(0.0039, abs=0.0003) and end == -1.0  # its upper, left end


def test_a_short_hold_on_a_corner_is_widened_where_the_design_still_stands():
    refined = widen_corner_holds(STRUCTURE, SCENE, GAP, CENTER)
    [(hold, _)] = corner_holds(refined[ON_THE_CORNER], refined[:ON_THE_CORNER], SCENE)
    assert hold > CORNER_OVERLAP - 0.0005
    assert [i for k, i in enumerate(refined) if k != ON_THE_CORNER] == \
        [i for k, i in enumerate(STRUCTURE) if k != ON_THE_CORNER]
    sim = BridgeSim(SCENE, gap=GAP, center=CENTER)  # replayed on its own, it stands
    for instruction in refined:
        sim.place(instruction.block, instruction.y, instruction.z, instruction.angle)
    assert sim.is_success()


def test_a_structure_without_leaning_blocks_is_left_as_it_is():
    gap = 0.32
    blueprint = design(gap, 0.0, SCENE)
    assert buildable_structure(blueprint, SCENE, gap) == final_structure(blueprint, SCENE, gap)
