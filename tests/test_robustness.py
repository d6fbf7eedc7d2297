"""The margin check: a structure still succeeds when each block is set down a little off and
the blocks after it are placed as the arm places them (design/robustness.py)."""

import math

import numpy as np
import pytest
from policy_designs import LEANING_CENTER, LEANING_GAP, LEANING_STRUCTURE

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig
from bridgecraft.design import robustness
from bridgecraft.design.margins import buildable_structure, widen_corner_holds
from bridgecraft.design.robustness import (
    SUPPORT_MARGIN,
    MarginFailure,
    arm_like_replay,
    first_failure,
    robust,
    robust_margin,
    structure_is_robust,
    support_margins,
)
from bridgecraft.design.tolerance import tolerates_placement_errors
from bridgecraft.designers import OracleDesigner, run_design, standing_designs
from bridgecraft.env.tasks import Case

SCENE = SceneConfig()
GAP = 0.107  # the cliffs' edges at +-0.0535 m; a deck (0.12 m) spans it with 13 mm to spare
DECK_Z = SCENE.cliff_height + SCENE.block_thickness / 2  # a deck lying on the cliff tops
CENTERED = [Instruction(0, 0.0, DECK_Z, 0.0)]  # 6.5 mm on each cliff
ON_THE_EDGE = [Instruction(0, -0.005, DECK_Z, 0.0)]  # 1.5 mm on the right cliff
# The shipped policy's two-deck design of a 0.108 m gap (robot benchmark, seed 1): the right
# deck's centre of mass is 1 mm inside its cliff's edge, its other end against the left
# deck's. The design simulator keeps it; the arm's build did not stand.
BALANCED_GAP, BALANCED_CENTER = 0.1082550110089793, -0.009688701355287078
BALANCED = [Instruction(1, -0.07500959182409395, 0.14491232705461882, 0.0),
            Instruction(0, 0.04499731675944167, 0.14484159065554472, 0.0)]


def oracle_instructions(width: float) -> list[Instruction]:
    return run_design(width, OracleDesigner(), scene=SCENE).instructions


@pytest.mark.parametrize("width", [0.10, 0.22, 0.32])
def test_the_oracles_paper_designs_are_robust(width):
    assert robust(oracle_instructions(width), SCENE, width, 0.0)


def test_a_deck_a_millimetre_or_two_on_a_cliff_is_not_robust():
    assert structure_is_robust(CENTERED, SCENE, GAP)  # 6.5 mm survive 3 mm
    assert not structure_is_robust(ON_THE_EDGE, SCENE, GAP)
    # Graded: 6.5 mm survive twice the errors (6 mm), 1.5 mm not even half of them.
    assert robust_margin(CENTERED, SCENE, GAP) == 2.0
    assert robust_margin(ON_THE_EDGE, SCENE, GAP) == 0.0


def test_a_leaning_block_on_millimetres_of_a_corner_is_not_robust():
    """The policy's 0.396 m structure: its leaning block reaches 3.9 mm past a deck's corner
    and slid off it when the arm let go; with the hold widened (what the arm built) it
    stood, and the check passes it."""
    assert not structure_is_robust(LEANING_STRUCTURE, SCENE, LEANING_GAP, LEANING_CENTER)
    widened = widen_corner_holds(LEANING_STRUCTURE, SCENE, LEANING_GAP, LEANING_CENTER)
    assert structure_is_robust(widened, SCENE, LEANING_GAP, LEANING_CENTER)


def test_a_deck_balanced_on_its_cliffs_edge_is_not_robust():
    sim = arm_like_replay(BALANCED, SCENE, BALANCED_GAP, BALANCED_CENTER)
    assert sim.is_success()  # the ray test alone passes it
    assert min(support_margins(sim).values()) < SUPPORT_MARGIN
    assert not structure_is_robust(BALANCED, SCENE, BALANCED_GAP, BALANCED_CENTER)


def test_first_failure_names_the_replay_and_the_test_that_fail():
    assert first_failure(CENTERED, SCENE, GAP) is None
    # Set down 3 mm towards the left, the deck held by 1.5 mm slides off the right cliff.
    assert first_failure(ON_THE_EDGE, SCENE, GAP) == MarginFailure(0, (-0.003, 0.0, 0.0),
                                                                   "ray test")
    # Built with no error, the balanced deck stands with its centre over its cliff's edge.
    assert first_failure(BALANCED, SCENE, BALANCED_GAP, BALANCED_CENTER) == MarginFailure(
        None, (0.0, 0.0, 0.0), "support")
    failure = first_failure(LEANING_STRUCTURE, SCENE, LEANING_GAP, LEANING_CENTER)
    assert failure is not None and failure.reason == "leaning hold"
    for structure, gap, center in ((CENTERED, GAP, 0.0), (ON_THE_EDGE, GAP, 0.0),
                                   (LEANING_STRUCTURE, LEANING_GAP, LEANING_CENTER)):
        assert ((first_failure(structure, SCENE, gap, center) is None)
                == structure_is_robust(structure, SCENE, gap, center))


def test_the_oracles_t_is_robust_only_with_later_decks_placed_against_earlier_ones(
        monkeypatch):
    """The T of 0.22 m: two decks meeting over one pillar. A deck set down 3 mm off opens a
    crack at the joint, or the next deck, put where it was designed, is lifted onto it; the
    old check fails the T for that. Aimed at its neighbour and pushed shut, as the arm does,
    it stands."""
    structure = buildable_structure(oracle_instructions(0.22), SCENE, 0.22)
    assert not tolerates_placement_errors(structure, SCENE, 0.22)
    assert structure_is_robust(structure, SCENE, 0.22)
    # No deck end counts as a neighbour: later decks go to their designed poses, no crack
    # is pushed shut.
    monkeypatch.setattr(robustness, "ABUT_RANGE", 0.0)
    assert not structure_is_robust(structure, SCENE, 0.22)


def test_a_later_deck_is_aimed_at_the_deck_as_placed():
    """The T's first deck set down 3 mm to the left: the second deck is aimed to touch it
    (ABUT_CLEARANCE apart), not where the blueprint put it."""
    structure = buildable_structure(oracle_instructions(0.22), SCENE, 0.22)
    first = next(k for k, i in enumerate(structure) if i.kind == "deck")
    left, right = structure[first], structure[first + 1]
    sim = arm_like_replay(structure, SCENE, 0.22, errors={first: (-0.003, 0.0, 0.0)})
    poses = sim.block_poses()
    joint = (poses[right.block, 1] - poses[left.block, 1]) - SCENE.block_length
    assert poses[left.block, 1] == pytest.approx(left.y - 0.003, abs=0.0005)
    assert joint == pytest.approx(robustness.ABUT_CLEARANCE, abs=0.0005)
    assert sim.is_success()


def test_the_arms_distances_mirrored_by_the_check_are_the_arms():
    """The design layer does not import the robot, so it keeps its own copies: they must
    stay equal to the arm's build parameters."""
    from bridgecraft.design import robustness
    from bridgecraft.robot.params import BUILD_PARAMS

    mirrors = {"ABUT_RANGE": "abut_range", "ABUT_CLEARANCE": "abut_clearance",
               "CRACK_LIMIT": "crack_limit", "CRACK_MERGE": "crack_gap_tolerance",
               "PUSH_ROOM": "push_room", "SEEN_TOP_BAND": "top_band",
               "PUSH_TIP_ABOVE_BOTTOM": "push_tip_above_bottom"}
    for copy, field in mirrors.items():
        assert getattr(robustness, copy) == getattr(BUILD_PARAMS, field), copy


# The sealed-deck policy's 0.32 m design (robot benchmark, seed 0): two Ts, a block leaning
# from each cliff's edge on the end face of the deck beside it. Built, the arm pushed the
# right deck shut from that end after the last block, knocking the leaning block and the
# deck into the valley.
LEANING_ENDS_GAP = 0.32
LEANING_ENDS = [Instruction(0, -0.10102542802947993, 0.05983289659423125, 90.0),
                Instruction(1, 0.030034137749632914, 0.05983156190609079, 90.0),
                Instruction(3, -0.09005116225652302, 0.14467652415380966, 0.0),
                Instruction(5, -0.20899998268616996, 0.1685549691316569, 25.88956867804957),
                Instruction(2, 0.03011790287013374, 0.14464028050820887, 0.0),
                Instruction(4, 0.14906028214231937, 0.16859406295171192, -25.929973244867483)]


def test_a_deck_end_a_block_leans_on_is_not_pushed():
    replay = robustness._ArmLikeReplay(LEANING_ENDS, SCENE, LEANING_ENDS_GAP, 0.0)
    sim = replay.build({})
    assert sim.is_success()
    surfaces = replay._deck_tops(sim, merge=robustness.CRACK_MERGE)
    (surface,) = surfaces  # the two decks touch: one seen surface
    # Both of its ends have a leaning block on them: neither may be pushed.
    assert not replay._far_end_free(sim, surfaces, surface, surface.end, 1.0)
    assert not replay._far_end_free(sim, surfaces, surface, surface.start, -1.0)
    sim.place(4, 1.0, 0.5, 0.0)  # the right leaning block put outside the valley: to staging
    assert replay._far_end_free(sim, surfaces, surface, surface.end, 1.0)


def test_highest_over_is_a_blocks_top_over_a_stretch():
    lying = np.array([0.0, 0.0, 0.145, 1.0, 0.0, 0.0, 0.0])  # x, y, z, quaternion
    assert robustness._highest_over(lying, 0.06, 0.025, 0.05, 0.07) == pytest.approx(0.17)
    assert robustness._highest_over(lying, 0.06, 0.025, 0.07, 0.1) is None
    # Turned 90 degrees (upright), 0.05 m wide and 0.12 m tall around y = 0.
    turned = np.array([0.0, 0.0, 0.06, math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0])
    assert robustness._highest_over(turned, 0.06, 0.025, 0.02, 0.05) == pytest.approx(0.12)


def test_standing_designs_keeps_the_cases_whose_design_stands():
    class Nothing:
        """Places no block: no design stands."""

        name = "nothing"

        def start(self, env):
            pass

        def act(self, observation):
            return None

    cases = [Case(0.10, 0.0), Case(0.22, 0.01)]
    kept = list(standing_designs(OracleDesigner(), cases))
    assert [case for case, _ in kept] == cases and all(o.success for _, o in kept)
    assert list(standing_designs(Nothing(), cases)) == []
