"""Rollout search at design time: the policy's alternatives, judged by its own rollouts."""

import re

import numpy as np
import pytest
import torch

from bridgecraft.agents.policy import FactoredDistribution
from bridgecraft.cli import main
from bridgecraft.designers.episode import run_design
from bridgecraft.designers.lookahead import VARIED_BINS, LookaheadDesigner, top_actions
from bridgecraft.designers.policy import PolicyDesigner
from bridgecraft.env import BridgeEnv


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
    flat = alone.success and alone.roughness_m < 0.1
    assert (outcome.success, chosen.flat) >= (alone.success, flat)
    if chosen.flat == flat:
        assert outcome.blocks_used <= alone.blocks_used
    assert search.rollout_count > 1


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
