"""Rollout search at design time: the policy's alternatives, judged by its own rollouts."""

import re

import numpy as np
import pytest
import torch

from bridgecraft.agents.policy import FactoredDistribution
from bridgecraft.cli import main
from bridgecraft.config import SceneConfig
from bridgecraft.designers.episode import run_design
from bridgecraft.designers.lookahead import VARIED_BINS, LookaheadDesigner, Reached, top_actions
from bridgecraft.designers.policy import PolicyDesigner
from bridgecraft.env import BridgeEnv
from bridgecraft.sim.replay import replay


def distribution(objects, ys, zs, angles):
    """A factored distribution over one observation with these probabilities, the bins the
    same for every block."""
    logits = [torch.log(torch.tensor(p, dtype=torch.float32)) for p in (objects, ys, zs, angles)]
    return FactoredDistribution(logits[0][None], [b[None, None] for b in logits[1:]])


def test_top_actions_are_the_most_probable_with_the_drop_height_the_policys():
    dist = distribution([0.7, 0.3], [0.5, 0.4, 0.1], [0.2, 0.8], [0.6, 0.4])
    actions = top_actions(dist, 4, VARIED_BINS)
    # z stays at its most probable bin (1); block, y and angle range.
    assert all(a[2] == 1 for a in actions)
    assert actions == [(0, 0, 1, 0), (0, 1, 1, 0), (0, 0, 1, 1), (0, 1, 1, 1)]
    probs = [0.7 * 0.5 * 0.6, 0.7 * 0.4 * 0.6, 0.7 * 0.5 * 0.4, 0.7 * 0.4 * 0.4]
    assert probs == sorted(probs, reverse=True)
    # Every factor varied, z too; the other block comes in where it is more probable.
    assert top_actions(dist, 2, (True, True, True)) == [(0, 0, 1, 0), (0, 1, 1, 0)]
    assert top_actions(dist, 5, VARIED_BINS)[4] == (1, 0, 1, 0)  # 0.3 * 0.5 * 0.6 = 0.09


def test_interchangeable_blocks_rank_as_one_by_their_summed_probability():
    # Three staged blocks of one length share 0.6; alone, each is below block 3's 0.4.
    dist = distribution([0.2, 0.2, 0.2, 0.4], [0.9, 0.1], [1.0], [1.0])
    assert top_actions(dist, 2, VARIED_BINS)[0][0] == 3
    grouped = top_actions(dist, 4, VARIED_BINS, [[0, 1, 2], [3]])
    # The group, played by its first member (the policy's argmax), then block 3, each at
    # its best y first: 0.6 * 0.9, 0.4 * 0.9, 0.6 * 0.1, 0.4 * 0.1.
    assert grouped == [(0, 0, 0, 0), (3, 0, 0, 0), (0, 1, 0, 0), (3, 1, 0, 0)]
    # Objects in no group (a cliff's token) are never proposed.
    assert {a[0] for a in top_actions(dist, 8, VARIED_BINS, [[1, 2]])} == {1}
    # A group is played by its most probable member, the first among equals.
    uneven = distribution([0.1, 0.3, 0.2, 0.4], [1.0], [1.0], [1.0])
    assert top_actions(uneven, 1, VARIED_BINS, [[0, 1, 2], [3]]) == [(1, 0, 0, 0)]


def test_the_width_counts_kinds_of_block_not_staged_copies():
    env = BridgeEnv()
    env.reset(seed=0, options={"gap": 0.30, "center": 0.0})
    search = LookaheadDesigner(PolicyDesigner(), width=8)
    search.policy.start(env)
    alternatives = search._alternatives(env, env.get_state(), None)
    # Seven staged blocks of one length are one kind: the 16 most probable actions differ in
    # where the block goes, not in which copy of it.
    assert len(alternatives) == 16 and {a[0] for a in alternatives} == {0}
    # The incumbent's next action is left out whichever staged copy it names.
    ahead = (3, *alternatives[0][1:])
    assert search._alternatives(env, env.get_state(), ahead) == alternatives[1:]
    env.close()


def test_each_step_rolls_out_width_alternatives_with_distinct_outcomes(monkeypatch):
    search = LookaheadDesigner(PolicyDesigner(), width=3, depth=1)
    first_actions = []
    rollout = LookaheadDesigner._rollout

    def counted(self, env, state, taken, steps, standing, count_start=False):
        if taken:  # an alternative's rollout (the first, of the policy's own design, has none)
            first_actions.append(taken[0])
        return rollout(self, env, state, taken, steps, standing, count_start)

    monkeypatch.setattr(LookaheadDesigner, "_rollout", counted)
    run_design(0.30, search)
    # One step deep: the policy's own design, then exactly `width` alternatives, each a
    # different first action.
    assert search.rollout_count == 1 + 3 and len(set(first_actions)) == 3


@pytest.mark.parametrize("gap", [0.10, 0.22])
def test_the_played_design_is_the_chosen_one_and_no_worse_than_the_policys(gap):
    alone = run_design(gap, PolicyDesigner())
    search = LookaheadDesigner(PolicyDesigner(), width=4, depth=6)
    outcome = run_design(gap, search)
    chosen = search.chosen
    decode = BridgeEnv().decode
    assert outcome.instructions == [decode(np.array(a)) for a in chosen.actions]
    assert outcome.success == chosen.success and outcome.blocks_used == chosen.blocks
    assert (outcome.success and outcome.roughness_m < 0.1) == chosen.flat
    assert chosen.sealed == (outcome.success and replay(outcome.instructions, SceneConfig(),
                                                        gap, 0.0).sim.is_sealed())
    flat = alone.success and alone.roughness_m < 0.1
    assert (outcome.success, chosen.flat) >= (alone.success, flat)
    if chosen.flat == flat:
        assert outcome.blocks_used <= alone.blocks_used
    assert search.rollout_count > 1


def test_a_sealed_deck_ranks_below_flatness_and_above_fewer_blocks():
    def reached(flat=True, sealed=True, blocks=5):
        return Reached(((0, 0, 0, 0),), True, flat, sealed, 1.0, blocks, 0.0)

    assert reached(sealed=True).score() > reached(sealed=False).score()
    assert reached(sealed=True, blocks=6).score() > reached(sealed=False, blocks=5).score()
    assert reached(flat=True, sealed=False).score() > reached(flat=False, sealed=True).score()


def test_the_policys_own_design_is_kept_where_only_it_passes_the_margin_check():
    probe = LookaheadDesigner(PolicyDesigner(), width=4, depth=6)
    run_design(0.26, probe)
    own = probe.own
    assert probe.chosen.actions != own.actions  # without the check, the search finds another
    decode = BridgeEnv().decode
    own_instructions = [decode(np.array(a)) for a in own.actions]

    def only_the_policys_own(instructions, scene, gap, center):
        return instructions == own_instructions

    search = LookaheadDesigner(PolicyDesigner(), width=4, depth=6, margin=only_the_policys_own)
    outcome = run_design(0.26, search)
    assert search.chosen == own and outcome.instructions == own_instructions


@pytest.mark.parametrize("kwargs, message", [
    ({"width": 0}, "lookahead width must be in [1, 16], got 0"),
    ({"depth": 31}, "lookahead depth must be in [1, 30], got 31"),
    ({"rollout_steps": 0}, "lookahead rollout steps must be in [1, 30], got 0"),
])
def test_bad_settings_are_refused_with_the_range(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        LookaheadDesigner(PolicyDesigner(), **kwargs)


@pytest.mark.parametrize("args, message", [
    (["--lookahead", "17"], "must be in [0, 16], got 17"),
    (["--lookahead", "2", "--designer", "oracle"], "--lookahead applies to the deterministic"),
    (["--lookahead", "2", "--search", "2"], "--search and --lookahead are two searches"),
])
def test_bad_lookahead_is_one_line(args, message, capsys):
    assert main(["design", "--width", "0.22", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("command", ["design", "build"])
def test_the_help_states_the_widths_range(command):
    import argparse

    from bridgecraft.cli import build_parser
    from bridgecraft.designers.lookahead import MAX_WIDTH

    commands = next(a for a in build_parser()._actions
                    if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in commands.choices[command]._actions}
    assert f"W in [0, {MAX_WIDTH}]" in helps["lookahead"]
