"""Leaning blocks' holds on the corners they rest on, widened before the arm builds them."""

import pytest

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig
from bridgecraft.design import design
from bridgecraft.design.structure import final_structure
from bridgecraft.robot.margins import (
    CORNER_OVERLAP,
    buildable_structure,
    corner_holds,
    widen_corner_holds,
)
from bridgecraft.sim import BridgeSim

SCENE = SceneConfig()
# The shipped policy's 0.396 m design, as it stands (`final_structure`): two pillars, a deck
# on the left one, a block leaning from the left cliff, and two leaning at -25 degrees. The
# first of those rests on the deck's right corner, reaching 3.9 mm past it; the arm set it
# down 1 mm and 1.3 degrees off and it slid off that corner (traced).
GAP, CENTER = 0.39625566574424986, -0.014220480329092976
STRUCTURE = [
    Instruction(0, -0.07098, 0.05982, 90.0),
    Instruction(1, 0.10124, 0.05986, 90.0),
    Instruction(2, -0.07032, 0.14459, 0.0),
    Instruction(5, -0.18255, 0.17014, 28.017),
    Instruction(3, 0.05101, 0.16790, -25.384),
    Instruction(4, 0.17171, 0.16727, -24.154),
]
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
