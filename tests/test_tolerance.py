"""The check that a structure stands when one block is set down a little off, and the choice
of the design the arm builds by it."""

import numpy as np
import pytest

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig
from bridgecraft.design.tolerance import placement_tolerance, tolerates_placement_errors
from bridgecraft.designers.choice import choose_design

SCENE = SceneConfig()
GAP = 0.107  # the cliffs' edges at +-0.0535 m; a deck (0.12 m) spans it with 13 mm to spare
DECK_Z = SCENE.cliff_height + SCENE.block_thickness / 2  # a deck lying on the cliff tops
CENTERED = [Instruction(0, 0.0, DECK_Z, 0.0)]  # 6.5 mm on each cliff
# 11.5 mm on the left cliff and 1.5 mm on the right: set 3 mm to the left, it falls in.
ON_THE_EDGE = [Instruction(0, -0.005, DECK_Z, 0.0)]
ON_A_DECK = [CENTERED[0], Instruction(1, 0.0, DECK_Z + SCENE.block_thickness, 0.0)]


def test_a_deck_with_millimetres_on_a_cliff_does_not_tolerate_the_arms_errors(monkeypatch):
    assert tolerates_placement_errors(CENTERED, SCENE, GAP)
    assert placement_tolerance(CENTERED, SCENE, GAP) == [1.0]
    assert not tolerates_placement_errors(ON_THE_EDGE, SCENE, GAP)
    assert placement_tolerance(ON_THE_EDGE, SCENE, GAP)[0] < 1.0
    # Which way matters: 3 mm to the left takes it off the right cliff, to the right does not.
    monkeypatch.setattr("bridgecraft.design.tolerance.PLACEMENT_ERRORS", ((-0.003, 0.0, 0.0),))
    assert placement_tolerance(ON_THE_EDGE, SCENE, GAP) == [0.0]
    monkeypatch.setattr("bridgecraft.design.tolerance.PLACEMENT_ERRORS", ((0.003, 0.0, 0.0),))
    assert tolerates_placement_errors(ON_THE_EDGE, SCENE, GAP)


class Scripted:
    """A designer that places `instructions` (on the action grid) and stops."""

    name = "scripted"

    def __init__(self, instructions):
        self.instructions = instructions

    def start(self, env):
        self.actions = [env.encode(instruction) for instruction in self.instructions]

    def act(self, observation: np.ndarray):
        return self.actions.pop(0) if self.actions else None


def test_a_tolerant_design_is_built_as_designed():
    chosen = choose_design(GAP, 0.0, Scripted(CENTERED), sampler=lambda seed: Scripted(CENTERED))
    assert (chosen.source, chosen.tolerant, chosen.tried) == ("own", True, 1)
    assert [i.block for i in chosen.structure] == [0]


def test_a_structure_that_needs_a_temporary_support_is_not_tolerant(monkeypatch):
    monkeypatch.setattr("bridgecraft.design.tolerance.first_unsupported_block",
                        lambda *args: 0)  # as if its first block did not stay on its own
    assert not tolerates_placement_errors(CENTERED, SCENE, GAP)


def test_a_fragile_design_is_replaced_by_the_cheapest_tolerant_sample():
    assert tolerates_placement_errors(ON_A_DECK, SCENE, GAP)  # so that cheapest is tested
    samples = {1: ON_THE_EDGE, 2: ON_A_DECK, 3: CENTERED, 4: CENTERED}
    chosen = choose_design(GAP, 0.0, Scripted(ON_THE_EDGE), samples=4,
                           sampler=lambda seed: Scripted(samples[seed]))
    # Samples 3 and 4 are tolerant with one block, sample 2 with two: the first of 3 and 4.
    assert (chosen.source, chosen.tolerant, chosen.tried) == ("sample 3", True, 5)
    assert chosen.outcome.blocks_used == 1


def test_without_a_tolerant_sample_the_fallback_is_built_unchecked():
    chosen = choose_design(GAP, 0.0, Scripted(ON_THE_EDGE), samples=2,
                           sampler=lambda seed: Scripted(ON_THE_EDGE), fallback=Scripted(CENTERED))
    assert (chosen.source, chosen.tolerant, chosen.tried) == ("fallback", None, 4)
    # With no fallback either, the designer's own design is built after all.
    chosen = choose_design(GAP, 0.0, Scripted(ON_THE_EDGE), samples=2,
                           sampler=lambda seed: Scripted(ON_THE_EDGE))
    assert (chosen.source, chosen.tolerant, chosen.tried) == ("own", False, 3)
    assert chosen.to_dict() == {"designer": "scripted", "source": "own", "tolerant": False,
                                "designs_tried": 3, "design_blocks": 1}


def test_a_negative_sample_count_is_refused():
    with pytest.raises(ValueError, match="samples must be >= 0, got -1"):
        choose_design(GAP, 0.0, Scripted(CENTERED), samples=-1)


def test_with_nothing_to_choose_from_the_design_is_not_checked():
    chosen = choose_design(GAP, 0.0, Scripted(ON_THE_EDGE), samples=0,
                           sampler=lambda seed: Scripted(CENTERED))
    assert (chosen.source, chosen.tolerant, chosen.tried) == ("own", None, 1)
