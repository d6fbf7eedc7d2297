"""Search at design time: the best of the proposer's designs is the one played."""

import pytest

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.design import oracle
from bridgecraft.designers.episode import run_design
from bridgecraft.designers.search import SearchDesigner

SCENE, TASK = SceneConfig(), TaskConfig()
GAP = 0.22
DECK_Z = SCENE.cliff_height + SCENE.block_thickness / 2


class Scripted:
    """Plays a fixed list of instructions (a stand-in for one of the policy's designs)."""

    name = "scripted"

    def __init__(self, instructions):
        self.instructions = instructions

    def start(self, env):
        self._actions = [env.encode(i) for i in self.instructions]

    def act(self, observation):
        return self._actions.pop(0) if self._actions else None


ORACLE_T = oracle.design(GAP, 0.0, SCENE, TASK)  # a pillar and two decks: 3 blocks, flat
FALLS = [Instruction(0, 0.0, DECK_Z, 0.0)]  # one deck cannot span 0.22 m
# The T with a fourth block laid on top: it stands, but with more blocks and not flat.
T_AND_ONE_MORE = [*ORACLE_T, Instruction(3, 0.0, DECK_Z + SCENE.block_thickness, 0.0)]


def proposals(*designs):
    return lambda k: Scripted(designs[k])


def test_the_standing_flat_minimal_design_is_chosen_and_played():
    search = SearchDesigner(proposals(FALLS, T_AND_ONE_MORE, ORACLE_T), candidates=3)
    outcome = run_design(GAP, search, scene=SCENE, task=TASK)
    assert [c.outcome.success for c in search.considered] == [False, True, True]
    assert search.chosen.proposal == 2
    assert outcome.success and outcome.blocks_used == 3  # the played episode ends as it did
    assert outcome.instructions == search.chosen.outcome.instructions
    assert outcome.roughness_m == search.chosen.outcome.roughness_m


def test_the_margin_check_outranks_material():
    def robust_only_with_four(instructions, scene, gap, center):
        return len(instructions) == 4

    search = SearchDesigner(proposals(ORACLE_T, T_AND_ONE_MORE), candidates=2,
                            margin=robust_only_with_four)
    run_design(GAP, search, scene=SCENE, task=TASK)
    assert search.chosen.proposal == 1 and search.chosen.margin


def test_equal_designs_keep_the_deterministic_one():
    search = SearchDesigner(proposals(ORACLE_T, ORACLE_T), candidates=2)
    run_design(GAP, search, scene=SCENE, task=TASK)
    assert search.chosen.proposal == 0


@pytest.mark.parametrize("candidates", [0, 65])
def test_candidate_count_out_of_range_is_refused(candidates):
    with pytest.raises(ValueError, match=r"search candidates must be in \[1, 64\], got"):
        SearchDesigner(proposals(ORACLE_T), candidates=candidates)
