"""Robot layer: perception error, IK round trips, planning around an obstacle, an
end-to-end build of the 10 cm bridge, and bad blueprints."""

import copy

import mujoco
import numpy as np
import pytest

from bridgecraft.blueprint import Instruction, load_blueprint, save_blueprint
from bridgecraft.config import SceneConfig
from bridgecraft.design import design
from bridgecraft.robot.build import Builder, effective_targets
from bridgecraft.robot.cracks import deck_joints
from bridgecraft.robot.grasps import (
    LYING_ACROSS,
    placement_grasps,
    pre_place_moves,
    rotation_x,
    rotation_z,
    square_top_down,
)
from bridgecraft.robot.ik import ArmIK
from bridgecraft.robot.params import BUILD_PARAMS
from bridgecraft.robot.perception import (
    DepthCamera,
    detect_blocks,
    held_top_face,
    held_top_height,
    top_face,
    top_face_center,
)
from bridgecraft.robot.planner import CollisionChecker, HeldBlock, plan
from bridgecraft.robot.scene import build_robot_scene, staging_region

ABUT_CLEARANCE = BUILD_PARAMS.abut_clearance
BRIDGE_CAMERA_SIZE = BUILD_PARAMS.bridge_camera_size
CLIFF_SPOT_INSET = BUILD_PARAMS.cliff_spot_inset
HELD_END_FROM = BUILD_PARAMS.held_end_from
HELD_MIN_POINTS = BUILD_PARAMS.held_min_points
HELD_TOP_BAND = BUILD_PARAMS.held_top_band
PLACE_APPROACHES = BUILD_PARAMS.place_approaches
SLIDE_LIFT = BUILD_PARAMS.slide_lift
STAND_IN_CLEARANCE = BUILD_PARAMS.stand_in_clearance
UPRIGHT_GRIP_BELOW_TOP = BUILD_PARAMS.upright_grip_below_top

SCENE = SceneConfig()
HOME = np.array([0, np.pi, np.pi, 0, np.pi, 0])


@pytest.fixture(scope="module")
def robot():
    model, ids = build_robot_scene(SCENE, 0.22)
    return model, ids


def test_perception_error_on_random_staging(robot):
    model, ids = robot
    data = mujoco.MjData(model)
    data.qpos[ids.arm_qpos] = HOME
    camera = DepthCamera(model)
    rng = np.random.default_rng(0)
    position_errors, angle_errors = [], []
    for _ in range(10):
        for b in range(SCENE.num_blocks):
            adr = ids.block_qpos[b]
            yaw = rng.uniform(-0.4, 0.4)
            data.qpos[adr:adr + 3] = model.qpos0[adr:adr + 3] + [*rng.uniform(-0.02, 0.02, 2), 0]
            data.qpos[adr + 3:adr + 7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
        mujoco.mj_forward(model, data)
        estimates = detect_blocks(camera, data, *staging_region(SCENE))
        assert len(estimates) == SCENE.num_blocks
        truth = data.xpos[ids.block_bodies]
        for estimate in estimates:
            k = np.argmin(np.linalg.norm(truth - estimate.center, axis=1))
            axis = data.xmat[ids.block_bodies[k]].reshape(3, 3)[:2, 0]
            position_errors.append(np.linalg.norm(truth[k] - estimate.center))
            cosine = abs(axis @ estimate.axis[:2]) / np.linalg.norm(axis)
            angle_errors.append(np.degrees(np.arccos(min(1.0, cosine))))
    assert max(position_errors) < 0.005 and max(angle_errors) < 3.0


def test_bridge_camera_finds_a_pillar_top(robot):
    """What the pillar slide relies on: the centre of a pillar's top face in the valley,
    also beside a cliff whose top, flush with the pillar's, lies inside the search disc."""
    model, ids = robot
    data = mujoco.MjData(model)
    data.qpos[ids.arm_qpos] = HOME
    camera = DepthCamera(model, camera="bridge", size=BRIDGE_CAMERA_SIZE)
    pillar = ids.block_qpos[1]
    upright = np.empty(4)
    mujoco.mju_mat2Quat(upright, np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]).ravel())
    left_cliff_face = -0.22 / 2
    beside_cliff = left_cliff_face + 0.005 + SCENE.block_thickness / 2
    for pillar_xy in ((0.004, 0.03), (-0.006, -0.04), (0.003, beside_cliff)):
        data.qpos[pillar:pillar + 7] = [*pillar_xy, SCENE.block_length / 2, *upright]
        mujoco.mj_forward(model, data)
        seen = top_face_center(camera, data, SCENE.cliff_height, 0.004, np.array(pillar_xy),
                               radius=SCENE.block_thickness)
        assert np.linalg.norm(seen - pillar_xy) < 0.002


def test_bridge_camera_sees_a_raised_upright_block(robot):
    """What placing a pillar relies on: the top face of an upright block held above the
    valley, seen where the hand's model of it (3 mm off in height here) says it is."""
    model, ids = robot
    data = mujoco.MjData(model)
    data.qpos[ids.arm_qpos] = HOME
    camera = DepthCamera(model, camera="bridge", size=BRIDGE_CAMERA_SIZE)
    upright = np.empty(4)
    mujoco.mju_mat2Quat(upright, np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]).ravel())
    center = np.array([0.005, -0.03, SCENE.cliff_height + 0.02])
    block = ids.block_qpos[1]
    data.qpos[block:block + 7] = [*center, *upright]
    mujoco.mj_forward(model, data)
    top = center[2] + SCENE.block_length / 2
    seen_xy, seen_height = top_face(camera, data, top + 0.003, HELD_TOP_BAND,
                                    center[:2] + 0.003, radius=SCENE.block_thickness)
    assert np.linalg.norm(seen_xy - center[:2]) < 0.002
    assert abs(seen_height - top) < 0.001


def test_staging_camera_sees_a_lifted_blocks_top_beyond_the_fingers(robot):
    model, ids = robot
    data = mujoco.MjData(model)
    data.qpos[ids.arm_qpos] = HOME
    camera = DepthCamera(model)
    (low_x, low_y), (high_x, high_y) = staging_region(SCENE)
    center = np.array([(low_x + high_x) / 2, (low_y + high_y) / 2, 0.15])
    axis = np.array([np.cos(0.3), np.sin(0.3), 0.0])
    lying = np.empty(4)
    mujoco.mju_axisAngle2Quat(lying, np.array([0.0, 0, 1]), 0.3)
    block = ids.block_qpos[0]
    data.qpos[block:block + 7] = [*center, *lying]
    mujoco.mj_forward(model, data)
    top = center[2] + SCENE.block_thickness / 2
    arguments = (SCENE.block_length, SCENE.block_depth, top - 0.004, HELD_TOP_BAND,
                 HELD_END_FROM, HELD_MIN_POINTS)
    seen = held_top_height(camera, data, center[:2], axis, *arguments)
    assert seen is not None and abs(seen - top) < 0.001
    # Nothing at that height elsewhere: no estimate rather than a wrong one.
    assert held_top_height(camera, data, center[:2] + [0.0, 0.3], axis, *arguments) is None


def test_bridge_camera_sees_a_raised_decks_ends_and_tilt(robot):
    """What placing a deck relies on: the top face of a deck held above the valley, beyond
    where the fingers would be, found where it is when the hand's model of it is 3 mm off
    along its length and level while the deck is tilted 1.5 degrees along its length and 3
    across it (as the grip leaves it, traced): both ends, the face's normal and its height
    over the modelled centre."""
    model, ids = robot
    data = mujoco.MjData(model)
    data.qpos[ids.arm_qpos] = HOME
    camera = DepthCamera(model, camera="bridge", size=BRIDGE_CAMERA_SIZE)
    pitch, roll = np.radians(1.5), np.radians(3.0)
    tilt = (np.array([[1, 0, 0], [0, np.cos(pitch), -np.sin(pitch)],
                      [0, np.sin(pitch), np.cos(pitch)]])  # the +y end up
            @ np.array([[np.cos(roll), 0, np.sin(roll)], [0, 1, 0],
                        [-np.sin(roll), 0, np.cos(roll)]]))  # the -x edge up
    tilted = np.empty(4)
    mujoco.mju_mat2Quat(tilted, (tilt @ LYING_ACROSS).astype(float).ravel())
    center = np.array([0.0, 0.03, SCENE.cliff_height + 0.1])
    block = ids.block_qpos[1]
    data.qpos[block:block + 7] = [*center, *tilted]
    mujoco.mj_forward(model, data)
    axis = np.array([0.0, 1.0, 0.0])
    top = center[2] + SCENE.block_thickness / 2
    modelled = center[:2] + [0.0, 0.003]
    arguments = (SCENE.block_length, SCENE.block_depth, top + 0.002, HELD_TOP_BAND,
                 HELD_END_FROM, BUILD_PARAMS.held_end_reach, HELD_MIN_POINTS)
    seen = held_top_face(camera, data, modelled, axis, *arguments)
    assert (seen.low + seen.high) / 2 == pytest.approx(-0.003, abs=0.001)
    assert seen.high - seen.low == pytest.approx(SCENE.block_length, abs=0.003)
    assert seen.normal @ (tilt @ [0.0, 0.0, 1.0]) > np.cos(np.radians(0.2))
    assert seen.height == pytest.approx(top + 0.003 * np.tan(pitch), abs=0.0005)
    # Nothing at that height elsewhere: no estimate rather than a wrong one.
    elsewhere = held_top_face(camera, data, modelled + [0.0, 0.3], axis, *arguments)
    assert (elsewhere.low, elsewhere.high, elsewhere.normal) == (None, None, None)


def test_ik_round_trip(robot):
    model, ids = robot
    ik = ArmIK(model, ids, seed=0)
    rng = np.random.default_rng(1)
    solved = 0
    for _ in range(10):
        q = HOME + rng.uniform(-0.6, 0.6, 6)
        q[1:3] = np.clip(q[1:3], ik.low[1:3], ik.high[1:3])
        position, rotation = ik.forward(q)
        result = ik.solve(position, rotation, HOME)
        if result.qpos is None:
            continue
        solved += 1
        position2, rotation2 = ik.forward(result.qpos)
        assert np.linalg.norm(position2 - position) < 1e-3
        assert np.abs(rotation2 - rotation).max() < 1e-2
        assert np.all(result.qpos[1:3] >= ik.low[1:3]) and np.all(result.qpos[1:3] <= ik.high[1:3])
    assert solved >= 8


def test_collision_bits_keep_exactly_the_forbidden_contacts(robot):
    """The checker lets MuJoCo find only robot-to-world contacts; over random arm poses, with
    no block held, then one, then another, then none again, it must judge as the rule stated
    on all contacts does: forbidden is a contact with the robot or held block on one side
    only. The reference prunes nothing (every body's margin 1 m, every body's bits set), so
    the checker's own pruning by body margins and bits is under test too."""
    model, ids = robot
    checker = CollisionChecker(model, ids)
    reference = copy.copy(model)  # the scene's own collision bits
    reference.geom_margin[:] = checker.model.geom_margin
    reference.body_margin[:] = 1.0
    reference.body_contype[:] = reference.body_conaffinity[:] = -1
    robot_geoms = np.isin(reference.geom_bodyid, ids.robot_bodies)
    ik = ArmIK(model, ids)
    rng = np.random.default_rng(0)
    scratch, data = mujoco.MjData(model), mujoco.MjData(reference)
    verdicts = []
    holds = [None, HeldBlock(2, np.array([0.0, 0.0, -0.03]), np.eye(3)),
             HeldBlock(4, np.array([0.0, 0.02, -0.03]), np.eye(3)), None]
    for holding in holds:
        checker.sync(scratch, holding)
        moving = robot_geoms.copy()
        if holding is not None:
            moving[ids.block_geoms[holding.block]] = True
        for _ in range(1500):
            q = rng.uniform(np.where(np.isfinite(ik.low), ik.low, -np.pi),
                            np.where(np.isfinite(ik.high), ik.high, np.pi))
            valid = checker.valid(q)
            data.qpos[:] = checker.data.qpos  # the arm and the held block as it placed them
            mujoco.mj_kinematics(reference, data)
            mujoco.mj_collision(reference, data)
            pairs = data.contact.geom[:data.ncon]
            forbidden = bool(np.any(moving[pairs[:, 0]] != moving[pairs[:, 1]]))
            assert valid == (not forbidden), (holding, q)
            verdicts.append(valid)
    assert 0.1 < np.mean(verdicts) < 0.9, np.mean(verdicts)  # both verdicts exercised


def test_a_free_straight_move_is_planned_as_the_segment(robot):
    model, ids = robot
    checker = CollisionChecker(model, ids)
    ik = ArmIK(model, ids)
    down = np.stack([[0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]], axis=1)
    start = ik.solve(np.array([0.35, -0.1, 0.25]), down, HOME).qpos
    goal = ik.solve(np.array([0.35, 0.1, 0.25]), down, HOME).qpos
    data = mujoco.MjData(model)
    data.qpos[ids.arm_qpos] = start
    checker.sync(data, None)
    result = plan(checker, start, goal, ik.low, ik.high, seed=0)
    assert len(result.path) == 2
    np.testing.assert_array_equal(result.path[0], start)
    np.testing.assert_array_equal(result.path[1], goal)


def test_planner_goes_around_an_obstacle(robot):
    model, ids = robot
    checker = CollisionChecker(model, ids)
    data = mujoco.MjData(model)
    ik = ArmIK(model, ids)
    down = np.stack([[0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]], axis=1)
    start = ik.solve(np.array([0.35, -0.2, 0.05]), down, HOME).qpos
    goal = ik.solve(np.array([0.35, 0.2, 0.05]), down, HOME).qpos
    # An obstacle exactly where the straight joint-space path puts the hand half-way.
    middle, _ = ik.forward((start + goal) / 2)
    adr = ids.block_qpos[3]
    data.qpos[adr:adr + 7] = [*middle, 1, 0, 0, 0]
    data.qpos[ids.arm_qpos] = start
    checker.sync(data, None)
    straight = [start + (goal - start) * k / 50 for k in range(51)]
    assert not all(checker.valid(q) for q in straight)  # the obstacle is really in the way
    result = plan(checker, start, goal, ik.low, ik.high, seed=0)
    assert result.path is not None, result.status
    assert len(result.path) > 2  # not the straight segment through the obstacle
    dense = []
    for a, b in zip(result.path[:-1], result.path[1:]):
        dense += [a + (b - a) * k / 40 for k in range(41)]
    assert all(checker.valid(q) for q in dense)


def test_builds_the_10cm_bridge():
    report = Builder(SCENE, 0.10).build(design(0.10, 0.0))
    assert report.success, report.to_dict()
    assert report.blocks_used == 1
    assert report.placements[0].status.startswith("placed")
    assert report.placement_error_max_m < 0.01
    assert report.planning_time_median_s is not None


def test_blueprint_json_round_trip(tmp_path):
    instructions = design(0.32, 0.0)
    save_blueprint(tmp_path / "b.json", instructions)
    assert load_blueprint(tmp_path / "b.json") == instructions
    (tmp_path / "bad.json").write_text('[{"block": 0, "y": 0.1}]')
    with pytest.raises(ValueError, match="needs numeric block, y, z and angle"):
        load_blueprint(tmp_path / "bad.json")


def test_blueprint_with_a_missing_block_is_refused():
    with pytest.raises(ValueError, match="names block 9; valid blocks are 0..6"):
        effective_targets([Instruction(9, 0.0, 0.145, 0.0)], SCENE, 0.10, 0.0)


@pytest.mark.slow
def test_unreachable_target_is_a_reported_failure():
    builder = Builder(SCENE, 0.10)
    report = builder.build([Instruction(0, 0.0, 0.9, 0.0)])  # 90 cm above the gap
    placement = report.placements[0]
    assert placement.status.startswith("failed: ")
    assert not report.success


def test_stand_ins_for_a_pillar_near_a_cliff():
    builder = Builder(SCENE, 0.35, center=-0.05)
    target = np.array([0.0, -0.17, 0.06])
    ys = [p[1] for p in builder._stand_ins(target)]
    assert ys[0] == pytest.approx(-0.16) and ys == sorted(ys) and ys[-1] == pytest.approx(-0.07)
    builder.pillars = [-0.08]  # the fingers must clear it by STAND_IN_CLEARANCE
    assert all(abs(y + 0.08) >= SCENE.block_thickness + STAND_IN_CLEARANCE for y in
               (p[1] for p in builder._stand_ins(target)))
    narrow = Builder(SCENE, 0.109, center=0.022)  # a T whose pillar is mid-gap: nowhere nearer
    assert narrow._stand_ins(np.array([0.0, 0.02, 0.06])) == []


@pytest.mark.slow
def test_pillar_with_no_room_for_the_sideways_hand_is_carried_upright(monkeypatch):
    # The T of a 10.9 cm gap: its pillar's faces are 3 cm from both cliffs, where neither
    # the sideways hand nor a stand-in fits; it is stood up on a cliff top, regrasped
    # top-down at its centre and lowered in.
    width, center = 0.1086, 0.022
    builder = Builder(SCENE, width, center=center)
    target = np.array([0.0, 0.02, 0.06])
    assert builder._stand_ins(target) == []
    left_edge = center - width / 2  # the target is left of the middle: that cliff first
    spots = builder._cliff_top_spots(target, builder.scene.block_length)
    assert [spot[1] for spot in spots] == pytest.approx(
        [left_edge - CLIFF_SPOT_INSET, center + width / 2 + CLIFF_SPOT_INSET])
    carried = []
    original = Builder.carry_upright
    monkeypatch.setattr(Builder, "carry_upright",
                        lambda self, *args: carried.append(args) or original(self, *args))
    report = builder.build([Instruction(0, 0.02, 0.06, 90.0)])
    placement = report.placements[0]
    assert placement.status == "placed", placement.status
    assert len(carried) == 1
    assert builder.occupied_spots == []  # lifted off the cliff again
    # Across the gap and in height it is where it belongs; along the cliffs (x, which the
    # bridge does not depend on) the opening fingers drag it by 2-15 mm (measured).
    aim = np.array(placement.target)
    settled = builder.arm.data.xpos[builder.arm.ids.block_bodies[builder.physical[0]]]
    assert abs(settled[1] - aim[1]) < 0.005 and abs(settled[2] - aim[2]) < 0.003
    assert placement.angle_error_deg < 3.0


def test_crack_to_close_is_at_the_new_decks_own_end():
    # Deck tops seen by the bridge camera: a deck at y = 0 with a 3.5 mm crack to its left
    # neighbour is slid left by the crack less ABUT_CLEARANCE, gripped at its seen centre.
    builder = Builder(SCENE, 0.32)
    half = SCENE.block_length / 2
    seen = [(-0.18, -0.06), (-0.0565, -0.0565 + 2 * half)]
    shift, grip_y = builder._crack_next_to(0.0, seen, builder.scene.block_length)
    assert shift == pytest.approx(-(0.0035 - ABUT_CLEARANCE))
    assert grip_y == pytest.approx(-0.0565 + half)
    # The last deck, at y = 0.12, lies flush against that one: the camera sees the two as one
    # surface, whose left end (with the crack beyond it) is the other deck's, not this one's.
    seen[1:] = [(-0.0565, 0.0585 + 2 * half)]
    assert builder._crack_next_to(0.1185, seen, builder.scene.block_length) is None


def builder_with_blocks(gap: float, poses: list[tuple[float, float, str]]) -> Builder:
    """A builder whose blocks 0, 1, ... are set directly at (y, z), "upright" or "lying"
    across the gap, and let settle: the scene a crack-closing skill then acts on."""
    builder = Builder(SCENE, gap)
    data, ids = builder.arm.data, builder.arm.ids
    quats = {"upright": np.empty(4), "lying": np.empty(4)}
    mujoco.mju_mat2Quat(quats["upright"],
                        np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]).ravel())
    mujoco.mju_mat2Quat(quats["lying"], LYING_ACROSS.astype(float).ravel())
    for block, (y, z, kind) in enumerate(poses):
        address = ids.block_qpos[block]
        data.qpos[address:address + 7] = [0.0, y, z, *quats[kind]]
    mujoco.mj_forward(builder.arm.model, data)
    builder.arm.wait(0.5)
    return builder


def test_crack_is_pushed_shut_from_the_decks_free_end(monkeypatch):
    """A T bridge's second deck put down 3 mm from the first, over the pillar they share: the
    closed hand, lowered beside the deck's end over the cliff, pushes it against the first.
    The blocks are set in place directly here; only the push is the arm's."""
    half, deck_z = SCENE.block_length / 2, SCENE.cliff_height + SCENE.block_thickness / 2
    crack = 0.003
    builder = builder_with_blocks(0.22, [(0.0, SCENE.block_length / 2, "upright"),
                                         (-half, deck_z, "lying"),
                                         (half + crack, deck_z, "lying")])
    data, ids = builder.arm.data, builder.arm.ids
    first_before = data.xpos[ids.block_bodies[1], 1]

    def no_slide(*args):
        raise AssertionError("slid, not pushed")

    monkeypatch.setattr(builder, "_slide", no_slide)
    closed = builder.close_crack(np.array([0.0, half, deck_z]), angle=0.0,
                                   length=builder.scene.block_length)
    assert closed == pytest.approx(crack - ABUT_CLEARANCE, abs=0.001)
    first, second = data.xpos[ids.block_bodies[1:3], 1]
    assert second - first - 2 * half < 0.0015  # the ray test tolerates cracks under 2 mm
    assert abs(first - first_before) < 0.0005  # the first deck is not pushed along


def test_a_deck_end_with_a_block_beside_it_is_not_free_to_push():
    # A deck across an upright and the right cliff, and a block standing on the cliff top
    # 3 mm from the deck's end: no deck top is seen there, and the fist coming down would
    # hit the block (as a block leaning on a deck's end face was hit, and the deck fell).
    half, deck_z = SCENE.block_length / 2, SCENE.cliff_height + SCENE.block_thickness / 2
    beside = 2 * half + 0.003 + SCENE.block_thickness / 2
    builder = builder_with_blocks(0.22, [
        (0.0, SCENE.block_length / 2, "upright"), (half, deck_z, "lying"),
        (beside, SCENE.cliff_height + SCENE.block_length / 2, "upright")])
    data, ids = builder.arm.data, builder.arm.ids
    cracks = builder.cracks
    seen = cracks.look()
    intervals = cracks.deck_intervals(BUILD_PARAMS.crack_gap_tolerance, seen)
    far_end = intervals[-1][1]
    assert far_end == pytest.approx(2 * half, abs=0.002)
    assert not cracks.far_end_is_free(far_end, 1.0, intervals, deck_z, seen)
    # The same end with the block moved beyond the push room is free.
    address = ids.block_qpos[2]
    data.qpos[address + 1] = 2 * half + BUILD_PARAMS.push_room + 0.03
    mujoco.mj_forward(builder.arm.model, data)
    assert cracks.far_end_is_free(far_end, 1.0, intervals, deck_z, cracks.look())


def test_last_cracks_are_pushed_from_the_shorter_sides_free_end(monkeypatch):
    # Seen deck tops after the last placement: a 2.5 mm crack between one deck (left) and
    # two that touch (right). The left deck is pushed right from its left end, once: the
    # camera then sees one surface.
    builder = Builder(SCENE, 0.32)
    builder.physical = {0: 0, 1: 1, 2: 2}
    monkeypatch.setattr(builder, "_go_home", lambda: None)
    view = {"seen": [(-0.18, -0.0605), (-0.058, 0.18)]}
    monkeypatch.setattr(builder, "_deck_intervals", lambda tolerance, seen: view["seen"])
    pushes = []

    def push(far_end, shift, deck_z):
        pushes.append((far_end, shift))
        view["seen"] = [(-0.18, 0.18)]

    monkeypatch.setattr(builder, "_push", push)
    assert builder.close_last_cracks() == [pytest.approx(0.0025)]
    assert pushes == [(-0.18, pytest.approx(0.0025 - ABUT_CLEARANCE))]


def test_a_leaning_blocks_top_is_no_deck_to_push(monkeypatch):
    # Seen at the deck height after the last placement of the policy's 0.353 m design: a
    # deck whose left end a leaning block hides, that leaning block's top crossing the
    # height over 1.5 cm, and a deck 4 mm right of it. Taken for a deck, the short stretch
    # was pushed as the shorter side's free end, and the bridge fell.
    builder = Builder(SCENE, 0.353)
    builder.physical = {0: 0, 1: 1, 2: 2}
    monkeypatch.setattr(builder, "_go_home", lambda: None)
    seen = [(-0.136, -0.049), (0.061, 0.0766), (0.0806, 0.200)]
    monkeypatch.setattr(builder, "_top_intervals", lambda height, tolerance, points: seen)
    assert builder._deck_intervals(0.001, None) == [seen[0], seen[2]]
    monkeypatch.setattr(builder, "_push", lambda *args: pytest.fail(f"pushed {args}"))
    assert builder.close_last_cracks() == []


def test_leaning_block_is_grasped_square_to_its_upper_face():
    # Held from the front, a block leaning 45 degrees has a finger under it, where it rests
    # on its support; held square to its upper face, the hand is tilted, and backing out
    # along that tilt is out of reach near a cliff, so it may also come straight down.
    in_hand = LYING_ACROSS.T  # the top-down pick's grasp in the block's frame
    leaning = rotation_x(np.radians(45.0)) @ LYING_ACROSS
    best = placement_grasps(leaning, in_hand, square_section=True)[0]
    upper_face_normal = leaning @ np.array([0.0, 0.0, 1.0])
    assert best[:, 2] == pytest.approx(-upper_face_normal)
    straight_down = [distance for direction, distance, _ in pre_place_moves(best[:, 2])
                     if np.allclose(direction, [0, 0, -1.0])]
    assert straight_down == list(PLACE_APPROACHES)
    pillar = rotation_x(np.radians(90.0)) @ LYING_ACROSS
    sideways = placement_grasps(pillar, in_hand, square_section=True)[0][:, 2]
    flat = placement_grasps(LYING_ACROSS, in_hand, square_section=True)[0][:, 2]
    assert sideways == pytest.approx([-1.0, 0.0, 0.0]) and flat == pytest.approx([0, 0, -1.0])
    for approach in (sideways, flat):  # backed out along their own axis only
        assert all(np.allclose(direction, approach)
                   for direction, _, _ in pre_place_moves(approach))


@pytest.mark.slow
def test_places_a_block_leaning_off_the_cliff():
    # From the policy's 0.32 m design: a block at 45 degrees, its lower end on the left
    # cliff top, its underside on the end of a deck that a pillar holds up. The supports
    # are put in place directly; the arm places the leaning block.
    gap = 0.32
    builder = Builder(SCENE, gap)
    arm = builder.arm
    supports = [(-0.07157, 0.05982, 90.0), (-0.07070, 0.14459, 0.0)]
    for physical, (y, z, angle) in zip((SCENE.num_blocks - 1, SCENE.num_blocks - 2), supports):
        adr = arm.ids.block_qpos[physical]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, (rotation_x(np.radians(angle)) @ LYING_ACROSS).ravel())
        arm.data.qpos[adr:adr + 7] = [0.0, y, z, *quat]
        arm.data.qvel[arm.ids.block_dofs[physical]:arm.ids.block_dofs[physical] + 6] = 0
    mujoco.mj_forward(arm.model, arm.data)
    arm.wait(0.5)
    placement = builder._execute(0, Instruction(0, -0.15530, 0.18010, 45.0), 0.18010, False)
    assert placement.status == "placed", placement.status
    # Its angle follows where its lower end comes down on the cliff top: a 1 mm shift there
    # turns it by about 1 degree (3.7 degrees measured here, 1.3 in the whole build). Held
    # from the front it slid off by 12 mm and 12 degrees, or fell.
    assert placement.position_error_m < 0.005 and placement.angle_error_deg < 5.0


def _stand_pillar(builder: Builder, physical: int, y: float) -> None:
    arm = builder.arm
    adr = arm.ids.block_qpos[physical]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (rotation_x(np.pi / 2) @ LYING_ACROSS).ravel())
    arm.data.qpos[adr:adr + 7] = [0.0, y, SCENE.block_length / 2, *quat]
    arm.data.qvel[arm.ids.block_dofs[physical]:arm.ids.block_dofs[physical] + 6] = 0
    mujoco.mj_forward(arm.model, arm.data)
    arm.wait(0.3)


def test_slide_turns_the_hand_to_keep_its_fingers_off_the_cliffs():
    gap = 0.22
    builder = Builder(SCENE, gap)
    height = SCENE.block_length - UPRIGHT_GRIP_BELOW_TOP
    turned = square_top_down() @ rotation_z(np.pi)
    shift = np.array([0.0, 0.003])
    # In the open both turns come down clear; the first is kept.
    _stand_pillar(builder, 0, 0.0)
    assert np.allclose(builder._slide_turn(np.array([0, 0.0, height]), shift, 0),
                       square_top_down())
    # 15 mm from a cliff face only the turn whose shorter finger faces that cliff fits:
    # one turn at the left cliff, the other at the right.
    face_offset = 0.015 + SCENE.block_thickness / 2
    for y, expected in ((-gap / 2 + face_offset, square_top_down()),
                        (gap / 2 - face_offset, turned)):
        _stand_pillar(builder, 0, y)
        assert np.allclose(builder._slide_turn(np.array([0, y, height]), shift, 0), expected)
    # 4 mm from it neither does (the policy's 0.256 m design stands a pillar there).
    y = -gap / 2 + 0.004 + SCENE.block_thickness / 2
    _stand_pillar(builder, 0, y)
    assert builder._slide_turn(np.array([0, y, height]), shift, 0) is None


def test_a_slid_pillar_lands_where_it_was_slid():
    # Gripped UPRIGHT_GRIP_BELOW_TOP down, a pillar slid 23 mm along y lands 4 mm off (the
    # opening fingers drag it along x, which the bridge does not depend on); gripped 2.5 cm
    # below its top it tilted in the fingers and landed 13-15 mm off along x (measured).
    builder = Builder(SCENE, 0.22)
    _stand_pillar(builder, 0, 0.0)
    top = SCENE.block_length
    builder._slide(np.array([0.0, 0.0, top - UPRIGHT_GRIP_BELOW_TOP]), np.array([0.0, 0.023]),
                   SLIDE_LIFT)
    arm = builder.arm
    body = arm.ids.block_bodies[0]
    assert np.linalg.norm(arm.data.xpos[body][:2] - [0.0, 0.023]) < 0.006
    assert abs(arm.data.xpos[body][1] - 0.023) < 0.002
    assert abs(arm.data.xmat[body].reshape(3, 3)[2, 0]) > 0.999  # still upright


def test_only_the_blueprints_joints_are_closed(monkeypatch):
    # The policy's 0.108 m design: two decks held out from the cliffs, 4.6 mm apart. Aimed
    # to touch the first, the second tipped it into the gap; the blueprint has no joint
    # there, so the second is put where the blueprint says.
    width, center = 0.10826, -0.00969
    deck_z = SCENE.cliff_height + SCENE.block_thickness / 2
    first, second = Instruction(1, -0.07, deck_z, 0.0), Instruction(0, 0.0546, deck_z, 0.0)
    half = SCENE.block_length / 2
    assert deck_joints([first, second], SCENE) == []
    touching = Instruction(0, first.y + 2 * half + 0.0008, deck_z, 0.0)
    [joint] = deck_joints([first, touching], SCENE)
    assert joint == pytest.approx([first.y + half + 0.0004, deck_z])
    builder = Builder(SCENE, width, center=center)
    seen_first = [(first.y - half, first.y + half)]
    monkeypatch.setattr(builder, "_deck_intervals", lambda tolerance, seen: seen_first)
    target = np.array([0.0, second.y, deck_z])
    builder.joints = deck_joints([first, second], SCENE)
    length = builder.scene.block_length
    assert builder.abutted_target(target, 0.0, length) == pytest.approx(target)
    builder.joints = None  # joints unknown: any seen neighbour within reach is one
    assert builder.abutted_target(target, 0.0, length)[1] == pytest.approx(
        first.y + 2 * half + ABUT_CLEARANCE)
