"""The arm builds designs of blocks of several lengths (issue 49, part 6): the staging camera
measures each block's length, the builder takes a block of the designed length, the oracle's
mixed designs stand, and `build` refuses only what the arm cannot take."""

import mujoco
import numpy as np
import pytest

from bridgecraft.blueprint import Instruction
from bridgecraft.cli import main
from bridgecraft.commands.building import check_arm_blocks
from bridgecraft.config import SceneConfig
from bridgecraft.design import design
from bridgecraft.robot.arm import MotionError
from bridgecraft.robot.build import Builder
from bridgecraft.robot.perception import BlockEstimate, DepthCamera, detect_blocks
from bridgecraft.robot.scene import build_robot_scene, staged_in_view, staging_region
from bridgecraft.robot.staged import length_margin, take_block

HOME = np.array([0, np.pi, np.pi, 0, np.pi, 0])
# Every length on offer lies in a different place of the row; 0.30 m is the longest allowed.
ROW = (0.12, 0.08, 0.16, 0.12, 0.08, 0.16, 0.30)
# The camera's length error: measured at most 3.0 mm for blocks of 0.06-0.30 m turned by up to
# 23 degrees and shifted by 2 cm (8 layouts each); under the 5 mm that tells lengths 1 cm apart.
LENGTH_ERROR = 0.004


def _true_length(model: mujoco.MjModel, geom: int) -> float:
    return 2 * float(model.geom_size[geom, 0])


def test_the_camera_measures_each_staged_blocks_length():
    scene = SceneConfig().with_lengths(ROW)
    model, ids = build_robot_scene(scene, 0.22)
    data = mujoco.MjData(model)
    data.qpos[ids.arm_qpos] = HOME
    rng = np.random.default_rng(0)
    for block in range(scene.num_blocks):  # each turned and shifted off its spot
        adr = ids.block_qpos[block]
        yaw = rng.uniform(-0.4, 0.4)
        data.qpos[adr:adr + 3] = model.qpos0[adr:adr + 3] + [*rng.uniform(-0.02, 0.02, 2), 0]
        data.qpos[adr + 3:adr + 7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
    mujoco.mj_forward(model, data)
    estimates = detect_blocks(DepthCamera(model), data, *staging_region(scene))
    assert len(estimates) == scene.num_blocks
    truth = data.xpos[ids.block_bodies]
    seen = {}
    for estimate in estimates:
        block = int(np.argmin(np.linalg.norm(truth - estimate.center, axis=1)))
        seen[block] = estimate.extents[0] - _true_length(model, ids.block_geoms[block])
    assert sorted(seen) == list(range(scene.num_blocks))
    assert max(map(abs, seen.values())) < LENGTH_ERROR, seen


def test_the_staging_row_holds_each_blocks_own_length_without_overlap():
    scene = SceneConfig().with_lengths(ROW)
    model, ids = build_robot_scene(scene, 0.22)
    assert [_true_length(model, g) for g in ids.block_geoms] == pytest.approx(ROW)
    low, high = staging_region(scene)
    ends = [model.body_pos[b][0] + sign * length / 2
            for b, length in zip(ids.block_bodies, ROW) for sign in (-1, 1)]
    assert low[0] < min(ends) and max(ends) < high[0]
    assert low[0] > 0.10  # clear of the cliffs (|x| < 0.10), where bridges are built
    assert staged_in_view(scene) == list(range(scene.num_blocks))


def _estimate(y: float, length: float) -> BlockEstimate:
    return BlockEstimate(np.array([0.32, y, 0.025]), np.array([1.0, 0, 0]),
                         np.array([length, 0.05]), pixels=2000)


def test_the_builder_takes_the_nearest_staged_block_of_the_designed_length():
    assert length_margin((0.08, 0.12, 0.16, 0.12), 0.01) == pytest.approx(0.01)
    assert length_margin((0.12, 0.13), 0.01) == pytest.approx(0.005)
    assert length_margin((0.12,) * 7, 0.01) == float("inf")  # one length: any block fits
    staged = [_estimate(0.0, 0.1192), _estimate(-0.15, 0.1577), _estimate(0.30, 0.1601),
              _estimate(0.15, 0.0779)]
    hand = np.array([0.55, 0.0, 0.45])
    assert take_block(staged, 0.16, 0.01, hand) is staged[1]  # nearer of the two 0.16s
    assert take_block(staged, 0.08, 0.01, hand) is staged[3]
    with pytest.raises(MotionError, match=r"no staged block of 0.300 m \(within 10 mm\).*"
                                          r"0.119, 0.158, 0.160, 0.078 m"):
        take_block(staged, 0.30, 0.01, hand)
    with pytest.raises(MotionError, match="sees no block in the staging row"):
        take_block([], 0.12, 0.01, hand)


def test_a_single_long_deck_is_taken_from_a_mixed_row():
    # A 13 cm gap: only a 0.16 m deck spans it alone. The staged block nearest the hand is a
    # 0.12 m one; the arm takes the nearest 0.16 m block instead and the bridge stands.
    scene = SceneConfig().with_lengths(ROW[:6] + (0.12,))
    structure = design(0.13, 0.0, scene)
    assert [scene.lengths[i.block] for i in structure] == [0.16]
    builder = Builder(scene, 0.13)
    report = builder.build(structure)
    assert report.success, [p.status for p in report.placements]
    [placement] = report.placements
    assert placement.length_m == 0.16
    assert abs(placement.measured_length_m - 0.16) < LENGTH_ERROR
    physical = builder.physical[structure[0].block]
    model, geom = builder.arm.model, builder.arm.ids.block_geoms[physical]
    assert _true_length(model, geom) == pytest.approx(0.16)
    assert physical == 2  # of the two 0.16 m blocks (2 at y = -0.15, 5 at 0.30), the nearer
    assert len(report.seen_lengths) == scene.num_blocks
    assert report.length_error_max_m < LENGTH_ERROR


@pytest.mark.slow
def test_the_oracles_design_of_three_lengths_stands():
    # The oracle's 0.20 m bridge of these blocks: a 0.12 m pillar, a 0.16 m and a 0.08 m deck
    # on it, each deck reaching a cliff.
    scene = SceneConfig().with_lengths((0.12, 0.08, 0.16, 0.12, 0.08, 0.16, 0.12))
    structure = design(0.20, 0.0, scene)
    assert sorted(scene.lengths[i.block] for i in structure) == [0.08, 0.12, 0.16]
    report = Builder(scene, 0.20).build(structure)
    assert report.success, [p.status for p in report.placements]
    for placement in report.placements:
        assert placement.status == "placed"
        assert abs(placement.measured_length_m - placement.length_m) < LENGTH_ERROR


def test_a_design_needing_blocks_beyond_the_cameras_view_is_refused():
    mixed = SceneConfig().with_lengths((0.06, 0.30, 0.08, 0.12, 0.16, 0.12, 0.12))
    check_arm_blocks(mixed, [Instruction(0, 0.0, 0.145, 0.0), Instruction(1, 0.1, 0.145, 0.0)])
    # Twelve blocks: the camera sees the middle eight of the staging row; a design that uses
    # nine blocks of 0.12 m cannot be built.
    many = SceneConfig(num_blocks=12)
    needs_nine = [Instruction(block, 0.0, 0.145, 0.0) for block in range(9)]
    with pytest.raises(ValueError, match=r"the design needs 9 block\(s\) of 0.12 m and the "
                                         r"arm's staging camera sees 8: it sees the middle 8 "
                                         r"of the 12 blocks offered"):
        check_arm_blocks(many, needs_nine)
    check_arm_blocks(many, needs_nine[:8])


def test_build_refuses_a_design_beyond_the_cameras_view_in_one_line(capsys):
    # The oracle's 0.55 m bridge of 12 blocks uses 9 of them (5 decks, 4 pillars).
    assert main(["build", "--width", "0.55", "--blocks", "12", "--designer", "oracle"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "the arm's staging camera sees 8" in lines[0], lines


def test_build_refuses_the_policy_for_mixed_blocks_in_one_line(capsys):
    assert main(["build", "--width", "0.3", "--block-sizes", "mixed",
                 "--designer", "policy"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "no shipped model handles blocks of several lengths" in lines[0]
