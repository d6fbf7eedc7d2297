"""Blocks of several lengths (issue 49): the configuration, the simulator, the environments,
the oracle for mixes, blueprints that carry lengths, and the command-line flags."""

import hashlib
import json
import re
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bridgecraft
from bridgecraft.bench.env_speed import random_action
from bridgecraft.blueprint import Blueprint, Instruction, match_blocks, read_blueprint
from bridgecraft.cli import build_parser, main
from bridgecraft.config import MIXED_LENGTHS, SceneConfig, TaskConfig
from bridgecraft.design import DesignError, design, min_blocks
from bridgecraft.env import BridgeEnv, case_set
from bridgecraft.env.observation import LENGTH_COLUMN, OBJECT_DIM, SIZED_OBJECT_DIM
from bridgecraft.registration import SIZES_ENV_ID
from bridgecraft.sim import BridgeSim

RANGE_MESSAGE = "must be a multiple of 0.01 m in [0.06, 0.3] m"
MIX = (0.08, 0.08, 0.08, 0.12, 0.12, 0.12, 0.16, 0.16, 0.16)


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "bridgecraft.cli", *args], capture_output=True,
                          text=True, timeout=300)


# ---------------------------------------------------------------------- configuration
@pytest.mark.parametrize("lengths, shown", [
    ((0.08, 0.12, 0.5), "got 0.5"), ((0.08, 0.12, 0.05), "got 0.05"),
    ((0.08, 0.12, 0.085), "got 0.085"), ((0.08, 0.12, float("nan")), "got nan"),
    ((0.08, 0.12, "long"), "got 'long'"),
])
def test_bad_lengths_are_refused_with_the_valid_range(lengths, shown):
    with pytest.raises(ValueError, match=r"SceneConfig.block_lengths must be a multiple of "
                       r"0.01 m in \[0.06, 0.3\] m") as error:
        SceneConfig(num_blocks=3, block_lengths=lengths)
    assert shown in str(error.value) and "\n" not in str(error.value)


def test_one_length_per_block():
    with pytest.raises(ValueError, match="one length per block: 3, got 2"):
        SceneConfig(num_blocks=3, block_lengths=(0.08, 0.12))
    with pytest.raises(ValueError,
                       match=re.escape("TaskConfig.block_length_choices " + RANGE_MESSAGE)):
        TaskConfig(block_length_choices=(0.12, 0.4))


def test_lengths_are_normalised_and_the_unit_stays():
    scene = SceneConfig(num_blocks=3, block_lengths=[0.08, 0.12000000001, 0.16])
    assert scene.block_lengths == (0.08, 0.12, 0.16) and hash(scene)  # a tuple, hashable
    assert scene.block_length == 0.12 and scene.cliff_height == 0.12  # l and the cliff stay
    assert not scene.unit_blocks and SceneConfig(num_blocks=9).unit_blocks
    assert SceneConfig().with_lengths((0.12,) * 4).unit_blocks
    assert scene.max_span() == pytest.approx(0.36)  # a bound: all laid end to end
    assert SceneConfig().max_span() == pytest.approx(0.48)  # the paper's, as it was


# ---------------------------------------------------------------------- the paper, unchanged
def oracle_digest(num_blocks):
    scene, task = SceneConfig(num_blocks=num_blocks), TaskConfig()
    hasher = hashlib.sha256()
    for gap in np.round(np.arange(0.02, scene.max_span() + 1e-9, 0.0025), 6):
        for center in np.round(np.linspace(-0.05, 0.05, 21), 6):
            try:
                plan = design(float(gap), float(center), scene, task)
            except DesignError:
                plan = []
            hasher.update(repr([(i.block, i.y, i.z, i.angle) for i in plan]).encode())
    return hasher.hexdigest()


@pytest.mark.parametrize("num_blocks, expected", [
    (7, "1809e12c6a1772a1ee4bc0039246c5762f487186957e2f9e6e057f2aa4beb162"),
    (9, "b9403bea553bffe704d24de8d494a377ba908ccc31f935911bd932649fc524bc"),
    (12, "92a868e56fde9abcdb7714658303794ea1395725da8987e35af297700a3ae748"),
])
def test_the_oracle_of_one_length_is_the_one_from_before_mixes(num_blocks, expected):
    """Digests of its designs over a scan of widths and centres, recorded on the code before
    blocks had lengths of their own."""
    assert oracle_digest(num_blocks) == expected


def test_bridge_v0_keeps_its_tokens_and_is_not_out_of_date():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Gymnasium warns where a newer version of an id exists
        env = gym.make(bridgecraft.ENV_ID)
    assert env.observation_space.shape == (9, OBJECT_DIM)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (9, 14)


def test_explicit_unit_lengths_replay_the_paper_bit_for_bit():
    runs = []
    for scene in (SceneConfig(), SceneConfig().with_lengths((0.12,) * 7)):
        env, rng, states = BridgeEnv(scene), np.random.default_rng(5), []
        env.reset(seed=3, options={"hard_case_prob": 0.5})
        for _ in range(12):
            obs, reward, *_ = env.step(random_action(env, rng))
            states.append((env.sim.data.qpos.copy(), obs, reward))
        runs.append(states)
    for (qpos_a, obs_a, reward_a), (qpos_b, obs_b, reward_b) in zip(*runs):
        assert np.array_equal(qpos_a, qpos_b) and np.array_equal(obs_a, obs_b)
        assert reward_a == reward_b


# ---------------------------------------------------------------------- the simulator
def test_each_block_is_compiled_with_its_length():
    scene = SceneConfig().with_lengths((0.08, 0.12, 0.16, 0.30))
    sim = BridgeSim(scene)
    np.testing.assert_allclose(sim.model.geom_size[sim.ids.block_geoms, 1],
                               [0.04, 0.06, 0.08, 0.15])
    ys = [sim.block_poses()[block, 1] for block in range(4)]
    assert min(np.diff(ys)) >= 0.30 + 0.03 - 1e-9  # staging slots hold the longest block


def test_a_long_block_spans_what_a_unit_block_cannot():
    gap, deck_z = 0.145, 0.145
    long_deck = BridgeSim(SceneConfig().with_lengths((0.16,)), gap=gap)
    long_deck.place(0, 0.0, deck_z, 0.0)
    assert long_deck.is_success()
    unit_deck = BridgeSim(SceneConfig(num_blocks=3), gap=gap)
    unit_deck.place(0, 0.0, deck_z, 0.0)
    assert not unit_deck.is_success()


def test_the_reset_rule_uses_each_blocks_own_footprint():
    """A target 0.10 m outside the valley's edge: a 0.16 m block reaches into the valley
    from there (0.08 m half length), a 0.08 m one does not and is sent back."""
    sim = BridgeSim(SceneConfig().with_lengths((0.08, 0.30)), gap=0.2)
    right = sim.valley[1]
    short = sim.place(0, right + 0.05, 0.2, 0.0)
    assert short.reset_action and not sim.active[0]
    long = sim.place(1, right + 0.05, 0.2, 0.0)
    assert not long.reset_action and sim.active[1]


# ---------------------------------------------------------------------- the environments
def test_sizes_env_is_registered_and_passes_check_env():
    env = gym.make(SIZES_ENV_ID, num_blocks=9)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (11, SIZED_OBJECT_DIM)


def test_size_tokens_show_every_blocks_length_in_staging_too():
    lengths = (0.08, 0.12, 0.16, 0.16)
    sized = gym.make(SIZES_ENV_ID, num_blocks=4, block_sizes=lengths).unwrapped
    obs, _ = sized.reset(seed=0, options={"gap": 0.2, "center": 0.0})
    np.testing.assert_allclose(obs[:4, LENGTH_COLUMN], lengths)
    assert (obs[4:, LENGTH_COLUMN] == 0.0).all() and (obs[:4, :12] == -1.0).all()
    plain = BridgeEnv(SceneConfig().with_lengths(lengths))
    plain_obs, _ = plain.reset(seed=0, options={"gap": 0.2, "center": 0.0})
    action = sized.encode(Instruction(2, 0.0, 0.145, 0.0))
    after, *_ = sized.step(action)
    plain_after, *_ = plain.step(action)
    np.testing.assert_array_equal(after[:, :OBJECT_DIM], plain_after)  # the rest is Bridge-v0's
    assert after[2, LENGTH_COLUMN] == pytest.approx(0.16)


def test_mixed_episodes_draw_lengths_from_the_seed_and_keep_the_papers_gaps():
    env = gym.make(SIZES_ENV_ID).unwrapped
    paper = BridgeEnv()
    draws = []
    for seed in range(6):
        obs, info = env.reset(seed=seed)
        _, paper_info = paper.reset(seed=seed)
        assert info["gap"] == paper_info["gap"] and info["center"] == paper_info["center"]
        lengths = env.episode_scene.lengths
        assert set(lengths) <= set(MIXED_LENGTHS)
        np.testing.assert_allclose(obs[:7, LENGTH_COLUMN], lengths)
        draws.append(lengths)
    assert len(set(draws)) > 1  # they differ between episodes
    env.reset(seed=2)
    assert env.episode_scene.lengths == draws[2]  # and repeat with the seed


def test_a_reset_option_fixes_the_lengths_and_bad_ones_change_nothing():
    env = BridgeEnv()
    env.reset(seed=0, options={"gap": 0.14, "center": 0.0, "block_lengths": (0.16,) * 7})
    assert env.episode_scene.lengths == (0.16,) * 7
    before = env.get_state()
    with pytest.raises(ValueError, match=re.escape("reset option block_lengths " + RANGE_MESSAGE)):
        env.reset(seed=1, options={"block_lengths": (0.16,) * 6 + (0.31,)})
    assert env.get_state() == before
    env.reset(seed=0, options={"gap": 0.14, "center": 0.0})
    assert env.episode_scene == SceneConfig()  # back to the scene's blocks


def test_state_of_a_mixed_episode_resumes_bit_exactly():
    env = gym.make(SIZES_ENV_ID).unwrapped
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(3):
        env.step(random_action(env, rng))
    state = env.get_state()
    action = random_action(env, rng)
    expected = env.step(action)[0]
    other = gym.make(SIZES_ENV_ID).unwrapped
    other.reset(seed=9)
    other.set_state(json.loads(json.dumps(state)))  # through JSON, as a checkpoint keeps it
    assert other.episode_scene.lengths == env.episode_scene.lengths
    np.testing.assert_array_equal(other.step(action)[0], expected)


def test_mixed_case_sets_carry_their_lengths_and_their_oracle_counts():
    import torch

    from bridgecraft.agents.evaluate import run_episodes
    from bridgecraft.agents.policy import BlueprintPolicy, PolicyConfig

    scene, task = SceneConfig(), TaskConfig(horizon=3, block_length_choices=MIXED_LENGTHS)
    cases = case_set(4, 0, scene, task, "all")
    assert all(len(case.lengths) == 7 for case in cases)
    assert [c.gap for c in cases] == [c.gap for c in case_set(4, 0, scene, TaskConfig(),
                                                               "all")]
    torch.manual_seed(0)
    records = run_episodes(BlueprintPolicy(PolicyConfig(141, 61, 13)), cases, scene, task)
    for case, record in zip(cases, records):
        assert record["lengths"] == case.lengths
        try:
            least = min_blocks(case.gap, case.center, case.scene_of(scene), task)
        except DesignError:
            least = None
        assert record["min_blocks"] == least


# ---------------------------------------------------------------------- the oracle for mixes
def lengths_of(plan, scene):
    return [scene.length_of(i.block) for i in plan]


def test_the_fewest_blocks_then_the_least_length():
    scene = SceneConfig().with_lengths((0.16, 0.16, 0.12, 0.12, 0.08))
    assert lengths_of(design(0.06, 0.0, scene), scene) == [0.08]
    assert lengths_of(design(0.10, 0.0, scene), scene) == [0.12]  # 0.08 is too short
    assert lengths_of(design(0.14, 0.0, scene), scene) == [0.16]
    # Two decks on one pillar; of the pairs that span 0.18 m, 0.12 + 0.08 is the shortest.
    pillar, *decks = design(0.18, 0.0, scene)
    assert (pillar.block, pillar.angle, pillar.z) == (2, 90.0, 0.06)  # the first 0.12 block
    assert sorted(i.block for i in decks) == [3, 4]
    # Two pillars need both 0.12 blocks: the three decks are the 0.16s and the 0.08.
    assert sorted(lengths_of(design(0.36, 0.0, scene), scene)) == [0.08, 0.12, 0.12, 0.16,
                                                                    0.16]


def test_pillars_are_only_blocks_flush_with_the_cliff():
    scene = SceneConfig().with_lengths((0.08,) * 4 + (0.16,) * 3)
    assert len(design(0.15, 0.0, scene)) == 1
    with pytest.raises(DesignError, match="^no design with these blocks: .*4 x 0.08, 3 x 0.16 m "
                       r"\(pillars only of 0.12 m blocks"):
        design(0.3, 0.0, scene)


def test_a_mix_has_fewer_blocks_where_long_decks_save_pillars():
    mix, unit = SceneConfig().with_lengths(MIX), SceneConfig(num_blocks=9)
    assert min_blocks(0.14, 0.0, mix, TaskConfig()) == 1 < min_blocks(0.14, 0.0, unit,
                                                                       TaskConfig())
    assert min_blocks(0.30, 0.0, mix, TaskConfig()) == 3 < min_blocks(0.30, 0.0, unit,
                                                                      TaskConfig())


def test_mixed_designs_stand_flat_in_the_environment():
    rng = np.random.default_rng(7)
    built = 0
    for _ in range(40):
        lengths = tuple(rng.choice(MIXED_LENGTHS, int(rng.integers(3, 13))).tolist())
        scene = SceneConfig().with_lengths(lengths)
        gap, center = float(rng.uniform(0.06, 0.54)), float(rng.uniform(-0.05, 0.05))
        try:
            plan = design(gap, center, scene)
        except DesignError:
            continue
        env = BridgeEnv(scene)
        env.reset(seed=0, options={"gap": gap, "center": center})
        for instruction in plan:
            info = env.step(env.encode(instruction))[4]
        assert info["success"] and env.sim.roughness() < 0.01, (lengths, gap, center)
        built += 1
    assert built >= 20


# ---------------------------------------------------------------------- blueprints
def test_a_blueprint_with_lengths_round_trips_and_old_ones_still_load(tmp_path):
    instructions = [Instruction(0, 0.0, 0.06, 90.0), Instruction(2, 0.08, 0.145, 0.0)]
    path = tmp_path / "b.json"
    path.write_text(json.dumps(Blueprint(instructions, {0: 0.12, 2: 0.16}).to_list()))
    loaded = read_blueprint(path)
    assert loaded.instructions == instructions and loaded.lengths == {0: 0.12, 2: 0.16}
    path.write_text(json.dumps([i.to_dict() for i in instructions]))
    assert read_blueprint(path) == Blueprint(instructions)  # the paper's: no lengths
    path.write_text(json.dumps({"designer": "oracle", "instructions": [
        {**instructions[0].to_dict(), "length": 0.12}, instructions[1].to_dict()]}))
    with pytest.raises(ValueError, match="all give their block's length or none"):
        read_blueprint(path)


def test_blueprint_blocks_are_matched_to_real_blocks_of_their_length():
    blueprint = Blueprint([Instruction(0, 0.0, 0.06, 90.0), Instruction(1, -0.08, 0.145, 0.0),
                           Instruction(2, 0.08, 0.145, 0.0)], {0: 0.12, 1: 0.16, 2: 0.16})
    # Block 0 is 0.12 m in both: kept; the 0.16 m labels take the real 0.16 m blocks 3 and 4.
    real = match_blocks(blueprint, (0.12, 0.08, 0.08, 0.16, 0.16))
    assert [i.block for i in real] == [0, 3, 4]
    assert [i.y for i in real] == [0.0, -0.08, 0.08]
    with pytest.raises(ValueError, match=r"needs 2 block\(s\) of 0.16 m; the blocks offered "
                       r"have 1"):
        match_blocks(blueprint, (0.12, 0.16, 0.08))
    # A label keeps its own number where that block has its length (then nothing is moved).
    twelves = Blueprint([Instruction(0, -0.06, 0.145, 0.0), Instruction(2, 0.06, 0.145, 0.0)],
                        {0: 0.12, 2: 0.12})
    assert [i.block for i in match_blocks(twelves, (0.12,) * 3)] == [0, 2]
    plain = Blueprint(blueprint.instructions)
    assert match_blocks(plain, (0.12,) * 3) == blueprint.instructions  # numbers are blocks
    with pytest.raises(ValueError, match="names block 2; valid blocks are 0..1"):
        match_blocks(plain, (0.12,) * 2)


# ---------------------------------------------------------------------- the command line
def test_design_of_mixed_blocks_defaults_to_the_oracle_and_gives_lengths(capsys):
    assert main(["design", "--width", "0.3", "--block-sizes", "0.12,0.16,0.16", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["designer"] == "oracle" and out["success"] and out["blocks_used"] == 3
    assert out["block_lengths"] == [0.12, 0.16, 0.16]
    assert [i["length"] for i in out["instructions"]] == [0.12, 0.16, 0.16]


def test_design_of_mixed_blocks_draws_them_from_the_seed(capsys):
    lengths = []
    for seed in ("0", "0", "1"):
        assert main(["design", "--width", "0.1", "--block-sizes", "mixed", "--blocks", "9",
                     "--seed", seed, "--json"]) == 0
        lengths.append(json.loads(capsys.readouterr().out)["block_lengths"])
    assert lengths[0] == lengths[1] != lengths[2] and len(lengths[0]) == 9
    assert set(lengths[0]) <= set(MIXED_LENGTHS)


def test_more_unit_blocks_are_the_shipped_policys(capsys):
    assert main(["design", "--width", "0.5", "--blocks", "9", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["designer"] == "policy" and out["block_lengths"] is None


@pytest.mark.parametrize("args, code, message", [
    (["design", "--width", "0.3", "--block-sizes", "0.16,0.16", "--designer", "policy"], 2,
     "no shipped model handles blocks of several lengths yet"),
    (["design", "--width", "0.3", "--block-sizes", "0.16,0.16", "--search", "2"], 2,
     "no shipped model handles blocks of several lengths yet"),
    (["design", "--width", "0.3", "--block-sizes", "0.08,0.08,0.08,0.08,0.08"], 1,
     "no design with these blocks"),
    (["design", "--width", "0.3", "--blocks", "65"], 2, "--blocks: must be in [1, 64], got 65"),
    (["design", "--width", "0.3", "--block-sizes", "0.12,0.05"], 2, RANGE_MESSAGE),
    (["design", "--width", "0.3", "--block-sizes", "0.12,big"], 2,
     "--block-sizes must be 'mixed' or a comma list of lengths in metres, got 'big'"),
    (["design", "--width", "0.3", "--blocks", "3", "--block-sizes", "0.12,0.12"], 2,
     "--block-sizes lists 2 lengths but --blocks is 3"),
    (["design", "--width", "0.6", "--blocks", "7"], 2, "must be in (0, 0.48] m"),
    (["design", "--width", "0.71", "--blocks", "12"], 2,
     "must be in (0, 0.70] m (the widest valley the action grid's y range holds)"),
    (["build", "--width", "0.3", "--block-sizes", "mixed", "--designer", "policy"], 2,
     "no shipped model handles blocks of several lengths yet"),
    (["evaluate", "--block-sizes", "mixed"], 2,
     "no shipped model handles blocks of several lengths yet"),
    (["evaluate", "--block-sizes", "0.16,0.12", "--checkpoint", "models/ppg_shared.pt"], 2,
     "its policy sees no block sizes"),
])
def test_bad_blocks_are_one_line(args, code, message):
    result = run_cli(*args)
    assert result.returncode == code and result.stdout == "", result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in result.stderr, lines


def test_a_blueprint_is_matched_to_the_blocks_before_the_arm_starts(tmp_path, capsys):
    path = tmp_path / "b.json"
    path.write_text(json.dumps(Blueprint([Instruction(0, 0.0, 0.145, 0.0)], {0: 0.16})
                               .to_list()))
    assert main(["build", "--width", "0.14", "--blueprint", str(path)]) == 2
    assert "needs 1 block(s) of 0.16 m; the blocks offered have 0" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["design", "build", "evaluate"])
def test_the_help_states_the_valid_ranges(command):
    sub = dict(_subparsers(build_parser()))[command]
    helps = {a.dest: a.help for a in sub._actions}
    assert "[1, 64]" in helps["blocks"]
    assert "0.01 in [0.06, 0.3]" in helps["block_sizes"] and "'mixed'" in helps["block_sizes"]


def _subparsers(parser):
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.items()


def test_evaluate_offers_more_blocks(capsys):
    assert main(["evaluate", "--blocks", "9", "--episodes", "2", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["blocks"] == 9 and figures["block_sizes"] is None


def test_blocks_that_cannot_span_the_default_gap_still_design_a_narrow_one(capsys):
    # A new sim's placeholder cliffs are 0.30 m apart only where the blocks span that.
    scene = SceneConfig(num_blocks=2, block_lengths=(0.16, 0.12))
    assert scene.max_span() < 0.30
    assert BridgeSim(scene).gap == pytest.approx(scene.max_span())
    assert main(["design", "--width", "0.1", "--block-sizes", "0.16,0.12"]) == 0
    assert "built with 1 blocks" in capsys.readouterr().out
