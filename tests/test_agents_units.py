"""Unit tests with numbers: GAE, clipped loss, KL/clone loss, masks, factored log-probs,
architectures, curriculum."""

import itertools
import math

import numpy as np
import pytest
import torch

from bridgecraft.agents.curriculum import AdaptiveCurriculum, CurriculumConfig
from bridgecraft.agents.policy import BlueprintPolicy, FactoredDistribution, PolicyConfig
from bridgecraft.agents.ppg import clone_loss
from bridgecraft.agents.ppo import clipped_surrogate_loss
from bridgecraft.agents.rollout import compute_gae
from bridgecraft.env import BridgeEnv

SMALL = PolicyConfig(num_y=3, num_z=2, num_angle=2)


def env_obs(batch=4, seed=0):
    env = BridgeEnv()
    return torch.from_numpy(np.stack([env.reset(seed=seed + i)[0] for i in range(batch)]))


def test_gae_hand_computed():
    # One env, three steps, the episode ends after step 1 (index 1).
    rewards = torch.tensor([[1.0], [0.0], [2.0]])
    values = torch.tensor([[0.5], [1.0], [0.2]])
    dones = torch.tensor([[0.0], [1.0], [0.0]])
    last = torch.tensor([0.4])
    gamma, lam = 0.9, 0.8
    advantages, returns = compute_gae(rewards, values, dones, last, gamma, lam)
    d2 = 2.0 + 0.9 * 0.4 - 0.2  # 2.16
    d1 = 0.0 - 1.0  # episode ends: no bootstrap
    d0 = 1.0 + 0.9 * 1.0 - 0.5  # 1.4
    a2, a1 = d2, d1
    a0 = d0 + gamma * lam * a1  # 1.4 - 0.72 = 0.68
    torch.testing.assert_close(advantages[:, 0], torch.tensor([a0, a1, a2]))
    torch.testing.assert_close(returns, advantages + values)


def test_clipped_loss_numbers():
    old = torch.zeros(3)
    new = torch.log(torch.tensor([1.5, 0.5, 1.1]))
    adv = torch.tensor([1.0, 1.0, -2.0])
    loss, clip_fraction = clipped_surrogate_loss(new, old, adv, clip=0.2)
    # min(1.5, 1.2) = 1.2; min(0.5, 0.8) = 0.5; min(-2.2, -2.2) = -2.2
    assert loss.item() == pytest.approx(-(1.2 + 0.5 - 2.2) / 3)
    assert clip_fraction.item() == pytest.approx(2 / 3)


def brute_force_joint(dist: FactoredDistribution, row: int) -> dict:
    """Enumerate every (object, y, z, angle) and its probability."""
    m = dist.object_log_probs.shape[1]
    sizes = [b.shape[-1] for b in dist.bin_log_probs]
    joint = {}
    for combo in itertools.product(range(m), *(range(s) for s in sizes)):
        action = torch.tensor([combo])
        joint[combo] = dist_row(dist, row).log_prob(action).exp().item()
    return joint


def dist_row(dist, row):
    return FactoredDistribution(dist.object_log_probs[row:row + 1],
                                [b[row:row + 1] for b in dist.bin_log_probs])


@pytest.mark.parametrize("autoregressive", [False, True])
def test_factored_log_prob_entropy_and_kl_are_exact(autoregressive):
    torch.manual_seed(0)
    m = 4
    bins = [3, 2, 2]
    width = m if autoregressive else 1

    def random_dist():
        return FactoredDistribution(torch.randn(1, m) * 2,
                                    [torch.randn(1, width, n) * 2 for n in bins])

    p, q = random_dist(), random_dist()
    joint_p, joint_q = brute_force_joint(p, 0), brute_force_joint(q, 0)
    assert sum(joint_p.values()) == pytest.approx(1.0, abs=1e-5)
    entropy = -sum(v * math.log(v) for v in joint_p.values())
    kl = sum(v * (math.log(v) - math.log(joint_q[k])) for k, v in joint_p.items())
    assert p.entropy().item() == pytest.approx(entropy, rel=1e-4)
    assert q.kl_from(p).item() == pytest.approx(kl, rel=1e-4)
    assert clone_loss(p, p).item() == pytest.approx(0.0, abs=1e-6)
    # log_prob = object log-prob + the bins' log-probs given the object
    action = torch.tensor([[2, 1, 0, 1]])
    row = 2 if autoregressive else 0
    expected = (p.object_log_probs[0, 2] + p.bin_log_probs[0][0, row, 1]
                + p.bin_log_probs[1][0, row, 0] + p.bin_log_probs[2][0, row, 1])
    assert p.log_prob(action).item() == pytest.approx(expected.item())


@pytest.mark.parametrize("autoregressive", [False, True])
def test_cliffs_are_never_sampled(autoregressive):
    torch.manual_seed(0)
    policy = BlueprintPolicy(PolicyConfig(141, 61, 13, autoregressive=autoregressive))
    with torch.no_grad():  # push the cliff logits up: the mask must still win
        policy.policy_head.object_logit.bias.fill_(50.0)
    obs = env_obs(8).repeat(64, 1, 1)
    actions = policy.act(obs)[0]
    assert actions[:, 0].max().item() < 7
    distribution = policy(obs)[0]
    assert distribution.object_probs[:, 7:].max().item() == 0.0


def test_shared_and_dual_architectures():
    shared = BlueprintPolicy(PolicyConfig(141, 61, 13, arch="shared"))
    dual = BlueprintPolicy(PolicyConfig(141, 61, 13, arch="dual"))
    obs = env_obs(3)
    distribution, value, aux = shared(obs)
    assert value.shape == (3,) and aux is None
    distribution, value, aux = dual(obs)
    assert value.shape == (3,) and aux.shape == (3,)
    count = lambda module: sum(p.numel() for p in module.parameters())  # noqa: E731
    assert count(dual) > 1.7 * count(shared)  # a second extractor
    # The value of the dual net does not depend on the policy extractor.
    before = dual.value(obs)
    with torch.no_grad():
        for p in dual.extractor.parameters():
            p.add_(1.0)
    torch.testing.assert_close(dual.value(obs), before)


def test_any_number_of_objects_with_padding():
    torch.manual_seed(0)
    policy = BlueprintPolicy(PolicyConfig(141, 61, 13, autoregressive=True))
    obs = env_obs(2)
    padded = torch.cat([obs, torch.randn(2, 3, 14)], dim=1)  # three padding tokens
    valid = torch.ones(2, 12, dtype=torch.bool)
    valid[:, 9:] = False
    d1, v1, _ = policy(obs)
    d2, v2, _ = policy(padded, valid)
    torch.testing.assert_close(v1, v2)
    torch.testing.assert_close(d1.object_log_probs, d2.object_log_probs[:, :9])
    assert d2.object_probs[:, 9:].max().item() == 0.0
    # More blocks than the default 7 also run (a policy can be tried on other N).
    many = torch.cat([obs[:, :7]] * 2 + [obs[:, 7:]], dim=1)
    assert policy.act(many)[0].shape == (2, 4)


def test_blocks_outside_the_budget_are_left_out_like_padding():
    torch.manual_seed(0)
    policy = BlueprintPolicy(PolicyConfig(141, 61, 13, autoregressive=True))
    env = BridgeEnv()
    budgeted = torch.from_numpy(env.reset(seed=0, options={"gap": 0.30,
                                                           "blocks_available": 5})[0])[None]
    # The same scene without the two unavailable tokens: blocks 0-4 and the cliffs.
    without = torch.cat([budgeted[:, :5], budgeted[:, 7:]], dim=1)
    d1, v1, _ = policy(budgeted)
    d2, v2, _ = policy(without)
    torch.testing.assert_close(v1, v2)
    torch.testing.assert_close(d1.object_log_probs[:, :5], d2.object_log_probs[:, :5])
    assert d1.object_probs[:, 5:].max().item() == 0.0
    for bins1, bins2 in zip(d1.bin_log_probs, d2.bin_log_probs):
        torch.testing.assert_close(bins1[:, :5], bins2[:, :5])


def test_wrong_token_size_is_refused():
    policy = BlueprintPolicy(SMALL)
    with pytest.raises(ValueError, match="13 features; this policy was built for 14"):
        policy(torch.zeros(1, 9, 13))


def test_curriculum_rules():
    curriculum = AdaptiveCurriculum()
    assert curriculum.p == 0.01
    curriculum.record([True] * 7 + [False] * 3)  # 0.7 > 0.6
    assert curriculum.update() == pytest.approx(0.11)
    curriculum.record([False] * 100)  # window of 100: now 0.0 < 0.3
    assert curriculum.update() == pytest.approx(0.01)
    assert curriculum.update() == pytest.approx(0.01)  # clipped at the minimum
    curriculum.record([True] * 100)
    for _ in range(20):
        curriculum.update()
    assert curriculum.p == 1.0
    curriculum.record([True] * 45 + [False] * 55)  # 0.45: stays
    assert curriculum.update() == 1.0
    fixed = AdaptiveCurriculum(CurriculumConfig(fixed=0.91))
    fixed.record([True] * 100)
    assert fixed.update() == 0.91
    with pytest.raises(ValueError, match="fixed p must be in"):
        CurriculumConfig(fixed=2.0)


def test_curriculum_ceiling_from_the_training_config():
    from bridgecraft.agents.train import make_curriculum
    from bridgecraft.agents.train_config import TrainConfig

    capped = make_curriculum(TrainConfig(curriculum_max=0.91))
    capped.record([True] * 100)
    for _ in range(20):
        capped.update()
    assert capped.p == pytest.approx(0.91)  # 9 % of the episodes stay uniform over all gaps
    assert make_curriculum(TrainConfig()).config.maximum == 1.0
    with pytest.raises(ValueError, match=r"curriculum_max must be in \[0.01, 1\], got 1.5"):
        TrainConfig(curriculum_max=1.5)
    # A run branched with a lower ceiling from a state above it starts at the ceiling.
    capped.load_state_dict({"p": 1.0, "recent": []})
    assert capped.p == pytest.approx(0.91)
    fixed = make_curriculum(TrainConfig(curriculum=False))  # and a fixed p stays fixed
    fixed.load_state_dict({"p": 0.31, "recent": []})
    assert fixed.p == fixed.config.fixed


def test_length_scale_multiplies_positions_and_velocities_only():
    obs = env_obs(batch=2)
    obs[:, :, 6:9] = 0.01  # give the velocities something to scale
    base = BlueprintPolicy(PolicyConfig(141, 61, 13))
    scaled = BlueprintPolicy(PolicyConfig(141, 61, 13, length_scale=20.0))
    scaled.load_state_dict(base.state_dict())  # the scale is not a saved parameter
    expected = obs.clone()
    expected[:, :, 0:3] *= 20.0
    expected[:, :, 6:9] *= 20.0
    valid = torch.ones(obs.shape[:2], dtype=torch.bool)
    torch.testing.assert_close(scaled.extractor(obs, valid), base.extractor(expected, valid))
    with pytest.raises(ValueError, match="length_scale must be > 0, got 0"):
        PolicyConfig(141, 61, 13, length_scale=0.0)


def test_evaluation_under_the_oracles_block_budget():
    from bridgecraft.agents.evaluate import run_episodes
    from bridgecraft.config import SceneConfig, TaskConfig
    from bridgecraft.env import case_set

    torch.manual_seed(0)
    policy = BlueprintPolicy(PolicyConfig(141, 61, 13))
    # Narrow gaps, where the oracle needs 1 or 3 blocks and random placements pile up more.
    scene, task = SceneConfig(), TaskConfig(horizon=12, max_gap=1.0, hard_gap=0.9)
    cases = case_set(6, 0, scene, task, "all")
    records = run_episodes(policy, cases, scene, task, deterministic=False, oracle_budget=True)
    assert all(r["blocks_used"] <= r["min_blocks"] for r in records)
    unbudgeted = run_episodes(policy, cases, scene, task, deterministic=False)
    assert any(r["blocks_used"] > r["min_blocks"] for r in unbudgeted)  # the budget bound


def test_evaluation_summary_numbers():
    from bridgecraft.agents.evaluate import summarise

    def record(success, used, minimum, corrections=0, removals=0, roughness=0.0):
        return {"success": success, "blocks_used": used, "min_blocks": minimum,
                "flatness": max(0.1 - roughness, 0.0) if success else 0.0,
                "roughness_m": roughness, "return": 1.0,
                "corrections": corrections, "removals": removals}

    records = [record(True, 5, 5), record(True, 7, 5, corrections=2, roughness=0.3),
               record(False, 7, 7), record(True, 1, 1, removals=1), record(False, 3, None),
               record(True, 6, 7, roughness=0.04)]
    summary = summarise(records)
    assert summary["success_rate"] == pytest.approx(4 / 6)
    assert summary["success_by_min_blocks"] == {
        "1": {"episodes": 1, "success_rate": 1.0}, "5": {"episodes": 2, "success_rate": 1.0},
        "7": {"episodes": 2, "success_rate": 0.5}, "none": {"episodes": 1, "success_rate": 0.0}}
    assert summary["mean_excess_blocks"] == pytest.approx(1 / 4)  # 0, 2, 0, -1 over the solved
    # At most the oracle's count is minimal: fewer (the last record) counts too.
    assert summary["minimal_material_rate"] == pytest.approx(3 / 4)
    assert summary["blocks_used_by_min_blocks"] == {"1": {"1": 1}, "5": {"5": 1, "7": 1},
                                                    "7": {"6": 1}}
    assert summary["mean_roughness_m"] == pytest.approx(0.34 / 4)
    assert summary["flat_deck_rate"] == pytest.approx(3 / 4)  # 0.3 m is beyond d = 0.1
    assert summary["correction_rate"] == pytest.approx(1 / 6)
    assert summary["removal_rate"] == pytest.approx(1 / 6)
