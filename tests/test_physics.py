"""Physics sanity: statics limits, teleport safety, settling, the reset rule."""

import math

import numpy as np
import pytest

from bridgecraft.config import SceneConfig
from bridgecraft.design import design
from bridgecraft.sim import BridgeSim
from bridgecraft.sim.statics import SCENARIOS, run_scenario

CONFIGS = {"planar": SceneConfig(), "free": SceneConfig(joint="free")}


@pytest.mark.parametrize("joint", sorted(CONFIGS))
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_statics_limit(joint, name):
    """Inside the statics limit it stands, past it it falls (5 % either side)."""
    assert run_scenario(CONFIGS[joint], name, 0.95) is True
    assert run_scenario(CONFIGS[joint], name, 1.05) is False


def test_deck_spanning_gap_with_overlap_stands():
    sim = BridgeSim(gap=0.10)
    sim.place(0, 0.0, 0.145, 0.0)
    sim.wait(2.0)
    assert sim.is_success()
    assert abs(sim.block_poses()[0, 1]) < 1e-3


def test_deck_shorter_than_gap_falls():
    sim = BridgeSim(gap=0.13)
    sim.place(0, 0.0, 0.145, 0.0)
    assert not sim.is_success()
    assert sim.block_poses()[0, 2] < 0.1  # it fell into the valley


@pytest.mark.parametrize("gap", [0.10, 0.22, 0.32, 0.40, 0.46])
def test_oracle_bridge_stands_for_seconds(gap):
    sim = BridgeSim(gap=gap)
    for i in design(gap, 0.0):
        sim.place(i.block, i.y, i.z, i.angle)
    before = sim.block_poses()[:, :3].copy()
    sim.wait(3.0)
    assert sim.is_success()
    assert np.abs(sim.block_poses()[:, :3] - before).max() < 1e-3


def test_teleport_into_cliff_is_lifted_not_exploded():
    sim = BridgeSim(gap=0.20)
    left, _ = sim.valley
    # Half inside the left cliff, well below its top.
    result = sim.place(0, left, 0.05, 0.0)
    assert result.lifted > 0
    poses = sim.block_poses()
    assert np.isfinite(poses).all()
    assert np.abs(sim.block_velocities()).max() < 0.05
    assert 0 < poses[0, 2] < 0.3


def test_teleport_into_block_lifts_to_first_free_height():
    config = SceneConfig()
    sim = BridgeSim(config, gap=0.30)
    sim.place(0, 0.0, config.block_thickness / 2, 0.0)  # lying on the floor
    result = sim.place(1, 0.0, config.block_thickness / 2, 0.0)  # same spot
    # Lifted by one thickness, to within one lift step.
    assert config.block_thickness - 1e-9 <= result.lifted <= config.block_thickness + \
        config.lift_step + 1e-9
    z = sim.block_poses()[:, 2]
    assert z[1] == pytest.approx(1.5 * config.block_thickness, abs=2e-3)
    assert z[0] == pytest.approx(0.5 * config.block_thickness, abs=2e-3)


def test_teleport_with_no_overlap_is_not_lifted():
    sim = BridgeSim(gap=0.30)
    assert sim.place(0, 0.0, 0.2, 0.0).lifted == 0.0


def test_settle_stops_when_still_and_reports_cap():
    sim = BridgeSim(gap=0.30)
    result = sim.place(0, 0.0, 0.30, 45.0)  # dropped and tumbling
    assert not result.cap_hit
    assert result.settle_steps > 0
    short = BridgeSim(SceneConfig(max_settle_time=0.05), gap=0.30)
    capped = short.place(0, 0.0, 0.30, 45.0)
    assert capped.cap_hit
    assert capped.settle_steps == short.config.max_settle_steps


def test_still_means_still():
    """What place() calls settled does not move on its own afterwards."""
    rng = np.random.default_rng(3)
    sim = BridgeSim(gap=0.30)
    left, right = sim.valley
    for step in range(12):
        sim.place(step % 7, rng.uniform(left, right), rng.uniform(0.03, 0.3),
                  rng.choice([-45.0, 0.0, 90.0]))
    before = sim.block_poses()[sim.active, :3].copy()
    active = sim.active.copy()
    sim.wait(1.0)
    moved = np.abs(sim.block_poses()[active, :3] - before).max()
    assert moved < 5e-3


@pytest.mark.parametrize("joint", sorted(CONFIGS))
def test_settle_speeds_are_the_maxima_over_blocks_in_the_valley(joint):
    """The stillness test's speeds: highest norms of `block_velocities` over active blocks."""
    sim = BridgeSim(CONFIGS[joint], gap=0.30)
    rng = np.random.default_rng(0)
    exact = joint == "planar"  # free joints' world-frame angular velocity is rotated
    for _ in range(300):
        sim.active[:] = rng.random(sim.config.num_blocks) < 0.5
        sim.data.qvel[:] = rng.normal(size=sim.model.nv) * 10.0 ** rng.integers(-9, 2)
        velocities = sim.block_velocities()[sim.active]
        linear, angular, rise = sim._speeds()
        if not sim.active.any():
            assert (linear, angular, rise) == (0.0, 0.0, 0.0)
            continue
        expected = (np.linalg.norm(velocities[:, :3], axis=1).max(),
                    np.linalg.norm(velocities[:, 3:], axis=1).max(), velocities[:, 2].max())
        if exact:
            assert (linear, angular, rise) == expected
        else:
            assert (linear, angular, rise) == pytest.approx(expected, rel=1e-12)
    sim.active[:] = False
    sim.active[2] = True
    sim.data.qvel[sim.ids.dof_adr[2]] = np.nan  # a diverged block reads as moving
    assert all(math.isnan(speed) for speed in sim._speeds())
    sim.active[2] = False
    assert sim._speeds() == (0.0, 0.0, 0.0)  # a NaN outside the valley is not looked at


def test_reset_action_returns_block_to_staging():
    sim = BridgeSim(gap=0.20)
    sim.place(0, 0.0, 0.145, 0.0)
    assert sim.active[0]
    left, _ = sim.valley
    result = sim.place(0, left - 0.2, 0.2, 0.0)  # target fully over the left cliff
    assert result.reset_action
    assert not sim.active[0]
    assert result.reset_blocks == (0,)


def test_block_leaving_the_valley_is_reset():
    sim = BridgeSim(gap=0.20)
    left, _ = sim.valley
    # Overhangs the edge by 1 cm only (footprint overlaps the valley), and stays on the cliff.
    result = sim.place(0, left - 0.05, 0.145, 0.0)
    assert sim.active[0] and not result.reset_blocks
    # Leaning outwards on the cliff top with a corner over the valley: it topples onto the
    # cliff, out of the valley, and the reset rule sends it back to staging.
    sim2 = BridgeSim(gap=0.20)
    l2, _ = sim2.valley
    out = sim2.place(0, l2 - 0.03, 0.1864, 75.0)
    assert not out.reset_action
    assert out.reset_blocks == (0,)
    assert not sim2.active[0]


def test_removing_a_pillar_drops_the_deck():
    sim = BridgeSim(gap=0.22)
    for i in design(0.22, 0.0):
        sim.place(i.block, i.y, i.z, i.angle)
    assert sim.is_success()
    result = sim.place(0, 0.5, 0.1, 0.0)  # reset the pillar
    assert result.reset_action
    assert not sim.is_success()


def test_bad_inputs_name_the_value():
    sim = BridgeSim(gap=0.2)
    with pytest.raises(ValueError, match=r"block must be an integer in \[0, 6\], got 7"):
        sim.place(7, 0.0, 0.1, 0.0)
    with pytest.raises(ValueError, match="z must be a finite number"):
        sim.place(0, 0.0, math.nan, 0.0)
    with pytest.raises(ValueError, match=r"gap must be in \(0, 0.480\]"):
        BridgeSim(gap=0.9)
    with pytest.raises(ValueError, match="num_blocks"):
        SceneConfig(num_blocks=0)
    with pytest.raises(ValueError, match="contact_timeconst"):
        SceneConfig(timestep=0.02)


def test_block_poses_shape_and_quaternion():
    sim = BridgeSim(gap=0.2)
    sim.place(0, 0.0, 0.06, 90.0)
    poses = sim.block_poses()
    assert poses.shape == (7, 7)
    np.testing.assert_allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0, atol=1e-9)
    angle = 2 * np.degrees(np.arctan2(poses[0, 4], poses[0, 3]))
    assert angle == pytest.approx(90.0, abs=0.5)


def test_friction_noise_is_seeded():
    config = SceneConfig(friction_noise=0.1)
    a = BridgeSim(config, seed=1).model.geom_friction[:, 0].copy()
    b = BridgeSim(config, seed=1).model.geom_friction[:, 0].copy()
    c = BridgeSim(config, seed=2).model.geom_friction[:, 0].copy()
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
