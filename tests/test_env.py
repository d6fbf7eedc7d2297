"""The MDP: spaces, observation tokens, reward, horizon, sampling, determinism, fuzz."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bridgecraft
from bridgecraft.bench.env_speed import random_action
from bridgecraft.blueprint import Instruction
from bridgecraft.config import ActionGrid, SceneConfig, TaskConfig, paper_mdp
from bridgecraft.design import design, min_blocks
from bridgecraft.env import BridgeEnv, case_set
from bridgecraft.env.observation import (
    BLOCK_TYPE,
    CLIFF_TYPE,
    OBJECT_DIM,
    UNAVAILABLE_TYPE,
    quat_to_euler,
)
from bridgecraft.env.reward import reward_terms


def build(env, gap, center=0.0):
    env.reset(seed=0, options={"gap": gap, "center": center})
    for instruction in design(gap, center, env.scene, env.task):
        out = env.step(env.encode(instruction))
    return out


def test_registered_and_passes_check_env():
    env = gym.make(bridgecraft.ENV_ID)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (9, OBJECT_DIM)
    np.testing.assert_array_equal(env.action_space.nvec, [7, 141, 61, 13])


def test_default_grids_hold_the_minimal_designs_exactly():
    task = TaskConfig()
    assert {0.0, 90.0, -90.0} <= set(task.angle_grid.values())
    scene = SceneConfig()
    for z in (scene.block_length / 2, scene.cliff_height + scene.block_thickness / 2):
        assert task.z_grid.value(task.z_grid.index_of(z)) == pytest.approx(z, abs=1e-12)
    ratio = scene.block_length / task.y_grid.step
    assert ratio == pytest.approx(round(ratio))  # decks laid 12 bins apart abut


def test_initial_observation_is_all_reset_tokens():
    env = BridgeEnv()
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32
    assert (obs[:7, :12] == -1.0).all()
    assert (obs[:7, 12] == 0.0).all() and (obs[7:, 12] == CLIFF_TYPE).all()
    assert (obs[:, 13] == 0.0).all()
    # Cliff tokens: centres at +-(gap / 2 + cliff_width / 2) around the gap centre.
    half = info["gap"] / 2 + env.scene.cliff_width / 2
    np.testing.assert_allclose(obs[7:, 1], [info["center"] - half, info["center"] + half],
                               atol=1e-6)


def test_observation_of_a_placed_block():
    env = BridgeEnv()
    env.reset(seed=0, options={"gap": 0.20, "center": 0.0})
    obs, *_ = env.step(env.encode(Instruction(2, 0.0, 0.06, 90.0)))
    token = obs[2]
    np.testing.assert_allclose(token[0:3], [0.0, 0.0, 0.06], atol=1e-3)
    np.testing.assert_allclose(token[3:6], [np.pi / 2, 0, 0], atol=1e-2)
    assert np.abs(token[6:12]).max() < 0.05  # settled
    assert token[13] == pytest.approx(1 / 30)
    assert (obs[[0, 1, 3, 4, 5, 6], :12] == -1.0).all()


def test_custom_reset_token():
    env = BridgeEnv(task=TaskConfig(reset_token=0.0))
    obs, _ = env.reset(seed=0)
    assert (obs[:7, :12] == 0.0).all()


def test_quat_to_euler_roll():
    angle = 0.7
    quat = np.array([[np.cos(angle / 2), np.sin(angle / 2), 0, 0]])
    np.testing.assert_allclose(quat_to_euler(quat), [[angle, 0, 0]], atol=1e-12)


def test_reward_hand_computed():
    task = TaskConfig()
    heights = np.array([0.17, 0.17, 0.17, 0.18])
    covered = np.ones(4, dtype=bool)
    terms = reward_terms(covered, heights, blocks_in_valley=3, num_blocks=7, task=task)
    # R_flat = 0.1 - 0.01; R_mat = 1 - 3/7
    expected = 0.05 * 1 + 0.1 * 1 + 1.5 * 0.09 + 0.1 * (4 / 7)
    assert terms.total == pytest.approx(expected)
    assert terms.flatness == pytest.approx(0.09)
    partial = reward_terms(np.array([True, True, False, False]), heights, 3, 7, task)
    assert partial.total == pytest.approx(0.05 * 0.5)
    assert partial.flatness == 0 and partial.material == 0 and partial.success == 0
    rough = reward_terms(covered, np.array([0.17, 0.3, 0.17, 0.3]), 3, 7, task)
    assert rough.flatness == 0.0  # variation 0.39 > d
    # A shaped task tolerates more; paper_mdp puts the paper's weights back.
    shaped = TaskConfig(flat_tolerance=0.5, c_mat=1.0, horizon=20)
    assert reward_terms(covered, np.array([0.17, 0.3, 0.17, 0.3]), 3, 7,
                        shaped).flatness == pytest.approx(0.11)
    assert paper_mdp(shaped) == TaskConfig(horizon=20)


def test_block_budget():
    env = BridgeEnv()
    obs, _ = env.reset(seed=0, options={"gap": 0.30, "blocks_available": 5})
    assert env.blocks_available == 5
    assert (obs[:5, 12] == BLOCK_TYPE).all() and (obs[5:7, 12] == UNAVAILABLE_TYPE).all()
    assert (obs[7:, 12] == CLIFF_TYPE).all()
    with pytest.raises(ValueError, match="block 5 is not available in this episode: its "
                                         "budget is blocks 0 to 4"):
        env.step(env.encode(Instruction(5, 0.0, 0.2, 0.0)))
    with pytest.raises(ValueError, match=r"blocks_available must be an integer in \[1, 7\], got 0"):
        env.reset(options={"blocks_available": 0})
    state = env.get_state()  # the budget is part of the episode's state
    fresh = BridgeEnv()
    fresh.set_state(state)
    assert fresh.blocks_available == 5
    np.testing.assert_array_equal(fresh.current_observation(), obs)
    del state["blocks_available"]  # a state saved before budgets existed: all blocks
    fresh.set_state(state)
    assert fresh.blocks_available == 7
    # Drawn: always the oracle's count at probability 1, never at the paper's 0.
    always = BridgeEnv(task=TaskConfig(block_budget_prob=1.0))
    for seed in range(5):
        always.reset(seed=seed)
        case = always.case
        assert always.blocks_available == min_blocks(case.gap, case.center, always.scene,
                                                     always.task)
    never = BridgeEnv()
    for seed in range(5):
        never.reset(seed=seed)
        assert never.blocks_available == 7
    with pytest.raises(ValueError, match=r"block_budget_prob must be in \[0, 1\], got 1.5"):
        TaskConfig(block_budget_prob=1.5)
    assert paper_mdp(TaskConfig(block_budget_prob=0.5)) == TaskConfig()


def test_step_reward_matches_info_terms_for_a_built_bridge():
    env = BridgeEnv()
    _, reward, terminated, truncated, info = build(env, 0.22)
    assert info["success"] and info["blocks_used"] == 3
    t = info["reward_terms"]
    assert reward == pytest.approx(0.05 * t["construction"] + 0.1 * t["success"]
                                   + 1.5 * t["flatness"] + 0.1 * t["material"])
    assert t["material"] == pytest.approx(1 - 3 / 7)
    assert t["flatness"] > 0.099
    assert not terminated and not truncated


def test_terminate_on_success_option():
    env = BridgeEnv(task=TaskConfig(terminate_on_success=True))
    _, _, terminated, _, info = build(env, 0.10)
    assert terminated and info["success"]


def test_truncation_at_horizon():
    env = BridgeEnv()
    env.reset(seed=0)
    staging_noop = env.encode(Instruction(0, -0.35, 0.2, 0.0))  # a reset action
    for t in range(1, 31):
        _, _, terminated, truncated, info = env.step(staging_noop)
        assert info["reset_action"]
        assert truncated == (t == 30) and not terminated


def test_reset_action_exists_for_every_valley():
    """The y grid reaches past the widest shifted valley, so every case has a reset action."""
    task, scene = TaskConfig(), SceneConfig()
    widest = task.max_gap * scene.block_length / 2 + task.center_shift
    assert task.y_grid.high - scene.block_length / 2 > widest
    assert task.y_grid.low + scene.block_length / 2 < -widest


def test_hard_case_probability():
    env = BridgeEnv()
    hard = [env.reset(seed=s, options={"hard_case_prob": 1.0})[1]["gap"] for s in range(50)]
    assert min(hard) > 2.5 * 0.12
    env.hard_case_prob = 0.0
    gaps = np.array([env.reset(seed=s)[1]["gap"] for s in range(300)])
    assert gaps.min() >= 0.06 and gaps.max() <= 0.42
    assert (gaps > 0.30).mean() == pytest.approx(1 / 3, abs=0.08)  # uniform on [0.5l, 3.5l]
    with pytest.raises(ValueError, match=r"probability must be in \[0, 1\], got 1.5"):
        env.hard_case_prob = 1.5


@pytest.mark.parametrize("options, message", [
    ({"gap": 0.9}, r"gap must be in \(0, 0.480\] m .* got 0.9"),
    ({"gap": "wide"}, r"gap must be in .* got wide"),
    ({"center": float("nan")}, r"center must be a finite number \(metres\), got nan"),
    ({"center": "0.1"}, r"center must be a finite number \(metres\), got '0.1'"),
    ({"hard_case_prob": -0.1}, r"probability must be in \[0, 1\], got -0.1"),
    ({"blocks_available": 2.5}, r"blocks_available must be an integer in \[1, 7\], got 2.5"),
    ({"gap": 0.2, "gapp": 0.3}, r"unknown reset option\(s\) \['gapp'\]; valid: \['gap', "),
])
def test_bad_reset_option_changes_nothing(options, message):
    env = BridgeEnv()
    env.reset(seed=3, options={"gap": 0.25, "hard_case_prob": 0.3})
    env.step(env.encode(Instruction(0, 0.0, 0.2, 0.0)))
    before = env.get_state()
    with pytest.raises(ValueError, match=message):
        env.reset(seed=11, options=options)
    assert env.get_state() == before  # the random stream, the sim, the step count, p


def test_hard_case_prob_settable_through_vector_env():
    envs = gym.vector.SyncVectorEnv([lambda: BridgeEnv() for _ in range(2)])
    envs.set_attr("hard_case_prob", 1.0)
    _, infos = envs.reset(seed=0)
    assert (infos["gap"] > 0.30).all()
    envs.close()


def test_same_seed_same_episode():
    def rollout(seed):
        env = BridgeEnv()
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        trace = [obs]
        for _ in range(10):
            obs, reward, *_ = env.step(env.action_space.sample())
            trace.extend([obs, np.array([reward])])
        return np.concatenate([t.ravel() for t in trace])

    np.testing.assert_array_equal(rollout(5), rollout(5))
    assert not np.array_equal(rollout(5), rollout(6))


def test_case_set_is_fixed_and_hard():
    scene, task = SceneConfig(), TaskConfig()
    a = case_set(20, 0, scene, task, "hard")
    assert a == case_set(20, 0, scene, task, "hard")
    assert all(c.is_hard(scene, task) for c in a)
    with pytest.raises(ValueError, match="case kind"):
        case_set(5, 0, scene, task, "easy")


def test_bad_action_names_the_range():
    env = BridgeEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"y bin must be in \[0, 140\], got 141"):
        env.step(np.array([0, 141, 0, 0]))
    with pytest.raises(ValueError, match="4 integers"):
        env.step(np.array([0, 1]))


def test_off_grid_instruction_is_refused():
    env = BridgeEnv()
    with pytest.raises(ValueError, match="outside the grid"):
        env.encode(Instruction(0, 0.0, 2.0, 0.0))
    grid = ActionGrid(0.0, 0.5, 3)
    assert grid.index_of(0.5) == 1 and grid.high == 1.0


@pytest.mark.parametrize("in_valley", [False, True])
def test_fuzz_random_actions_stay_sane(in_valley):
    """Many random actions (any bin, or only targets in the valley): no NaN, no exception,
    no block flung away, settling never capped."""
    env = BridgeEnv()
    env.action_space.seed(0)
    rng = np.random.default_rng(0)
    for episode in range(15):
        env.reset(seed=episode, options={"hard_case_prob": 0.5})
        left, right = env.sim.valley
        for _ in range(30):
            action = random_action(env, rng) if in_valley else env.action_space.sample()
            obs, reward, _, _, info = env.step(action)
            assert np.isfinite(obs).all() and np.isfinite(reward)
            poses = env.sim.block_poses()[env.sim.active]
            # In-valley blocks lie within one block length of the valley, below 0.5 m.
            assert (poses[:, 1] > left - 0.12).all() and (poses[:, 1] < right + 0.12).all()
            assert (poses[:, 2] > 0).all() and (poses[:, 2] < 0.5).all()
            assert not info["settle_cap_hit"]


def test_render_rgb_array():
    env = BridgeEnv(render_mode="rgb_array")
    build(env, 0.22)
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    assert frame.reshape(-1, 3).std(axis=0).min() > 5  # not a blank image
    env.close()
