"""Build a blueprint with the arm: perceive, grasp, carry, place, release, retreat, settle.

The blueprint is first replayed in the design simulator, which tells for every instruction
where the block really went (a teleport into another body is lifted clear there, so the arm
must put the block down at the lifted height, not push it into the structure) and which
instructions were reset actions. Then, for each instruction that puts a block into the
valley, the arm takes a block that its camera sees in the staging row, grasps it top-down at
its centre of mass across its 5 cm faces, carries it along a collision-free RRT-Connect
path, and lowers it to the target along the grasp's approach axis. A pillar is the block
turned upright: the arm holds it sideways, approaching horizontally from the front, which
the box's symmetries allow (`placement_grasps`). Where the sideways hand does not fit (near
a cliff) the pillar is stood up further in and slid there, or, as a last resort, stood up on
a cliff top, regrasped top-down and lowered in. A deck is aimed to touch the decks already
in place; a crack the bridge camera still sees is pushed shut by the closed hand against the
deck's free end, and after the last block the cracks later placements opened are pushed
shut too. The built scene is judged with the same ray-cast success test as the design
simulator.
"""

from __future__ import annotations

import contextlib
import itertools
import time
from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np

from bridgecraft.blueprint import Instruction, check_blocks
from bridgecraft.config import SceneConfig
from bridgecraft.robot.arm import TOP_DOWN, Arm, MotionError, grasp_rotation
from bridgecraft.robot.ik import GRASP_YAW
from bridgecraft.robot.perception import (
    BlockEstimate,
    DepthCamera,
    deck_intervals,
    detect_blocks,
    held_top_height,
    top_face,
    top_face_center,
)
from bridgecraft.robot.planner import HeldBlock
from bridgecraft.robot.scene import ROBOT_GEOM_GROUP, rays_ignore_robot, staging_region
from bridgecraft.sim import BridgeSim
from bridgecraft.sim.skyline import Skyline, total_variation

APPROACH_DISTANCE = 0.10  # m of straight-line approach and retreat along the grasp axis
PLACE_APPROACHES = (APPROACH_DISTANCE, 0.05)  # m, tried in turn: a low sideways reach is shorter
# A grasp never approaches from below, nor along y (into a cliff) unless it comes down at
# least STEEP_APPROACH below the horizontal, onto the block.
STEEP_APPROACH = np.radians(40.0)
# A hand is sideways when the cosine of its approach axis to the vertical is below
# SIDEWAYS_COSINE (more than 60 degrees off it: a pillar held from the front), and tilted
# between that and TILTED_HAND_COSINE. Only a tilted hand may also come straight down to its
# release pose (`pre_place_moves`), not a sideways one nor one that already points down.
SIDEWAYS_COSINE = 0.5
TILTED_HAND_COSINE = np.cos(np.radians(1.0))
PRE_PLACE_RISE = 0.02  # m: the pre-place pose is also this much higher (a sideways approach
# would otherwise start with the block skimming the table)
LIFT_HEIGHT = 0.15  # m above the staging table after grasping
RELEASE_PRESS = 0.002  # m below the resting pose the hand aims when letting go: the block
# comes to rest on its supports (it slips a little up in the fingers), and their friction holds
# it while the fingers open; let go in the air, the opening fingers drag it by millimetres
SET_DOWN_HOVER = 0.001  # m: the held block is brought this far above its resting pose with
# the servo offset removed, then pressed down carrying that correction and no more. Removing
# the offset while pressing pushed the command ever deeper (the block stops on its supports):
# the wound-up arm lurched by up to a centimetre when the fingers opened, dragging the block
# (measured); pressed with no correction, the hand stopped short and the block dropped.
SETTLE_AFTER_PLACE = 0.6  # s
# Closing the joints: a deck whose end the blueprint puts within ABUT_RANGE of a deck that
# the bridge camera sees is aimed to touch it, ABUT_CLEARANCE away, whatever the blueprint's
# coordinates say: the placement error (millimetres) would otherwise open cracks. A crack
# wider than CRACK_LIMIT that remains is slid shut (`close_crack`). Only joints that the
# blueprint has (two decks' ends within CRACK_LIMIT, `deck_joints`) are closed: the
# policy's 0.108 m design holds two decks out from the cliffs, 4.6 mm apart, and aimed to
# touch, the second tipped the first into the gap (traced).
ABUT_RANGE = 0.012
ABUT_CLEARANCE = 0.0005
BRIDGE_CAMERA_SIZE = (960, 1280)  # ~0.9 mm per pixel on the deck
CRACK_GAP_TOLERANCE = 0.0012  # m: wider gaps between seen points are cracks
CRACK_LIMIT = 0.0012  # m: a deck is pushed (or slid) shut against its neighbour above this
# A crack is pushed shut where the deck's far end is free: the closed hand is lowered beside
# that end, its lowest point PUSH_TIP_ABOVE_BOTTOM above the deck's underside (clear of the
# pillar top or cliff beside it), PUSH_CLEARANCE from the end face, and moved along y until
# the deck touches its neighbour. The gap between hand and end face is measured by casting
# rays from the seen end face at the arm's own geometry (its model at the read joint angles).
# The far end is free if no deck is seen within PUSH_ROOM of it.
# The hand comes down from APPROACH_DISTANCE above and PUSH_STANDOFF out from the end face.
PUSH_TIP_ABOVE_BOTTOM, PUSH_CLEARANCE, PUSH_ROOM, PUSH_STANDOFF = 0.008, 0.003, 0.05, 0.05
# How far a block is lifted to slide it (sliding a deck on its supports instead measured
# worse over the benchmark's widths, docs/ROBOT.md).
SLIDE_LIFT = 0.004
# A pillar too near a cliff for the sideways hand (its fingers would be in the cliff) is
# stood up further in, STAND_IN_STEP at a time up to STAND_IN_RANGE away, where the fingers
# clear the other pillars by STAND_IN_CLEARANCE, then regrasped top-down
# (fingers closing along x, parallel to the cliff faces) and slid into place.
STAND_IN_STEP = 0.01
STAND_IN_RANGE = 0.10
STAND_IN_CLEARANCE = 0.05
SLIDE_ATTEMPTS, SLIDE_TOLERANCE = 3, 0.002  # slides of a pillar, each measured afterwards
# An upright block is gripped top-down (to slide it, or to lower it in from a cliff top)
# this far below its top face: as deep as the open hand goes with 8 mm to spare. Aimed at
# its centre of mass, 6 cm down, the hand landed on its top at 5.3 cm and the offset
# removal pressed it down by 2.5 cm (measured). Gripped 2.5 cm below its top, a slid pillar
# tilted in the fingers and landed 13-15 mm off along x (measured in the open).
UPRIGHT_GRIP_BELOW_TOP = 0.045
FINGER_CLEARANCE = 0.003  # m: the open fingers keep this from a cliff or a block in a slide
# Where no stand-in fits either (a pillar in a gap about a block wide has a cliff within a
# hand's width on both sides), the pillar is stood up on top of a cliff, CLIFF_SPOT_INSET in
# from its edge and CLIFF_SPOT_X towards the arm (at x = 0 the top-down regrasp above it is
# at the edge of the arm's reach, measured), regrasped top-down UPRIGHT_GRIP_BELOW_TOP down
# (held 2.5 cm below its top it swung in the fingers while carried: a 3 cm error, measured)
# and lowered into the gap from above (`carry_upright`).
CLIFF_SPOT_INSET, CLIFF_SPOT_X = 0.12, 0.05
# The held block's top face is seen HELD_END_FROM or more from its centre along its length
# (the fingers, about 3.4 cm either side, hide the rest) within HELD_TOP_BAND of where the
# hand's model of it puts it; fewer than HELD_MIN_POINTS seen there leave the model as is.
HELD_END_FROM, HELD_TOP_BAND, HELD_MIN_POINTS = 0.045, 0.012, 50
PILLAR_COSINE = np.cos(np.radians(5.0))  # a block within 5 degrees of vertical is a pillar
TOP_BAND = 0.004  # m around a top face's height that counts as that face
HOME_TOLERANCE = 0.01  # rad
DECK_STRIP_HALF_WIDTH = 0.003  # m either side of the plane x = 0 where deck tops are measured
DECK_GAP_TOLERANCE = 0.003  # m: nearer points belong to one surface (over 3 pixels)
# A seen stretch of deck top shorter than this fraction of a block is not a deck (a leaning
# block crossing the deck height). Taken for a deck, the policy's 0.353 m design had its
# leaning block pushed as a deck's free end after the last block, and the bridge fell
# (traced); a deck whose end a leaning block hides is still seen over 8-9 cm there.
DECK_SEEN_FRACTION = 0.5


@dataclass
class Placement:
    index: int  # position in the blueprint
    block: int  # the blueprint's block id
    status: str  # "placed", "skipped: ...", "failed: ..."
    target: list[float] | None = None  # (x, y, z) of the block centre the arm aimed at
    position_error_m: float | None = None  # settled block centre vs target
    angle_error_deg: float | None = None  # settled long axis vs target long axis
    crack_closed_m: float = 0.0  # a crack to a neighbouring deck that was pushed or slid shut
    planning_times_s: list[float] = field(default_factory=list)


@dataclass
class BuildReport:
    success: bool
    blocks_used: int
    placements: list[Placement]
    planning_time_median_s: float | None
    placement_error_max_m: float | None
    roughness_m: float
    sim_seconds: float
    wall_seconds: float
    final_cracks_closed_m: list[float] = field(default_factory=list)  # `close_last_cracks`
    frames: list[np.ndarray] = field(default_factory=list, repr=False)

    def to_dict(self) -> dict:
        data = asdict(self)
        data.pop("frames")
        return data


def rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


# The block's own frame has its long side along local x; at design angle 0 it lies across
# the valley (along world y), so its design-frame rotation is Rx(angle) @ Rz(90 deg).
BOX_CORNERS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
LYING_ACROSS = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])


def box_symmetries(square_section: bool) -> list[np.ndarray]:
    """Rotations (in the block's frame) that map the block onto itself: half turns that keep
    the long side (local x) on its line and, for a square cross-section (depth ==
    thickness), quarter turns about the long side too."""
    rotations = []
    for perm in itertools.permutations(range(3)):
        if perm[0] != 0 or (not square_section and perm != (0, 1, 2)):
            continue
        for signs in itertools.product((1, -1), repeat=3):
            matrix = np.zeros((3, 3))
            matrix[range(3), perm] = signs
            if np.linalg.det(matrix) > 0:
                rotations.append(matrix)
    return rotations


def placement_grasps(target_rotation: np.ndarray, grasp_in_block: np.ndarray,
                     square_section: bool) -> list[np.ndarray]:
    """Grasp rotations that put the held block at `target_rotation`, best first: approach
    from above, else horizontally from the front (+x side, where the valley is open), never
    from below or along y (into a cliff) unless coming down by at least STEEP_APPROACH. A
    block leaning by 45 degrees is approached square to its upper face: held from the front
    instead, a finger would lie under it, where it rests on its support (traced)."""
    candidates = []
    for symmetry in box_symmetries(square_section):
        grasp = target_rotation @ symmetry @ grasp_in_block
        approach = grasp[:, 2]
        along_y = abs(approach[1]) > 0.5 and -approach[2] < np.sin(STEEP_APPROACH)
        if approach[2] > 0.1 or along_y:
            continue
        candidates.append((-approach[2] * 2 - approach[0], grasp))
    candidates.sort(key=lambda item: -item[0])
    return [grasp for _, grasp in candidates]


def pre_place_moves(approach: np.ndarray) -> list[tuple[np.ndarray, float, float]]:
    """(direction, distance, rise): the pre-place pose is `distance` back along `direction`
    from the release pose and `rise` higher. In the order tried: back along the grasp's
    approach axis by each of PLACE_APPROACHES (PRE_PLACE_RISE higher), then, for a tilted
    hand, straight above by each of them. Backing out along a tilted axis puts the wrist
    further out still: for a block leaning 45 degrees off the left cliff that is out of the
    arm's reach, while the release pose is not (traced on the policy's 0.32 m design)."""
    moves = [(approach, distance, PRE_PLACE_RISE) for distance in PLACE_APPROACHES]
    if SIDEWAYS_COSINE < -approach[2] < TILTED_HAND_COSINE:
        moves += [(np.array([0.0, 0.0, -1.0]), distance, 0.0) for distance in PLACE_APPROACHES]
    return moves


def rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def squared_in_hand(in_hand_rotation: np.ndarray) -> np.ndarray:
    """The held block's rotation in the grasp frame once the fingers have closed: its turn
    about the approach axis is the hand's own GRASP_YAW, not the turn seen before closing."""
    long_axis = in_hand_rotation[:, 0]
    if long_axis[1] < 0:  # the box is symmetric: measure the turn of the axis's y > 0 half
        long_axis = -long_axis
    seen_yaw = np.arctan2(-long_axis[0], long_axis[1])
    return rotation_z(GRASP_YAW - seen_yaw) @ in_hand_rotation


def square_top_down() -> np.ndarray:
    """The top-down grasp, fingers closing along world x (parallel to the cliff faces), that
    holds a block square to the world axes once closed: the closed fingers hold a block turned
    by GRASP_YAW about the approach axis, which points down, so a hand turned psi about
    world z holds it at psi - GRASP_YAW."""
    return grasp_rotation(TOP_DOWN, np.array([np.cos(GRASP_YAW), np.sin(GRASP_YAW), 0.0]))


def square_top_down_turns() -> tuple[np.ndarray, np.ndarray]:
    """`square_top_down` and that hand turned half a turn about the vertical: both hold a
    block square; their fingers spread differently."""
    return square_top_down(), square_top_down() @ rotation_z(np.pi)


def upright_in_hand(in_hand_rotation: np.ndarray) -> np.ndarray:
    """The rotation in the grasp frame of an upright block held top-down across square
    faces: the closing fingers align its faces with the grasp axes, turned by GRASP_YAW about
    the approach axis (`squared_in_hand` is the same for a block grasped lying)."""
    return rotation_z(GRASP_YAW) @ np.round(in_hand_rotation)


def effective_targets(instructions: list[Instruction], scene: SceneConfig, gap: float,
                      center: float) -> list[tuple[Instruction, float, bool]]:
    """(instruction, z the block really went to, was it a reset action) in the design sim."""
    check_blocks(instructions, scene.num_blocks)
    sim = BridgeSim(scene, gap=gap, center=center)
    effective = []
    for instruction in instructions:
        result = sim.place(instruction.block, instruction.y, instruction.z, instruction.angle)
        effective.append((instruction, instruction.z + result.lifted, result.reset_action))
    return effective


def deck_joints(instructions: list[Instruction], scene: SceneConfig) -> list[np.ndarray]:
    """(y, z) where the ends of two lying decks of the blueprint (each block where its last
    instruction puts it) meet at the same height, CRACK_LIMIT apart or less."""
    last = {instruction.block: instruction for instruction in instructions}
    decks = [i for i in last.values() if np.isclose(np.sin(np.radians(i.angle)), 0.0)]
    half = scene.block_length / 2
    return [np.array([(left.y + right.y) / 2, left.z]) for left in decks for right in decks
            if abs(left.z - right.z) < scene.block_thickness / 2
            and -CRACK_LIMIT <= (right.y - half) - (left.y + half) <= CRACK_LIMIT
            and left.y < right.y]


class Builder:
    def __init__(self, scene: SceneConfig, gap: float, center: float = 0.0, seed: int = 0,
                 record: bool = False):
        self.scene, self.gap, self.center = scene, gap, center
        self.arm = Arm(scene, gap, center, seed=seed, record=record)
        self.camera = DepthCamera(self.arm.model)
        self.bridge_camera = DepthCamera(self.arm.model, camera="bridge",
                                         size=BRIDGE_CAMERA_SIZE)
        self.region = staging_region(scene)
        self.physical: dict[int, int] = {}  # blueprint block id -> physical block index
        self.pillars: list[float] = []  # y of the pillars stood up so far
        self.occupied_spots: list[np.ndarray] = []  # cliff-top spots a block was left on
        self.square_section = np.isclose(scene.block_depth, scene.block_thickness)
        # The blueprint's joints between decks (`deck_joints`), set by `build`; None: any
        # seen neighbour within ABUT_RANGE is one.
        self.joints: list[np.ndarray] | None = None

    # ------------------------------------------------------------------ perception
    def staged_blocks(self) -> list[BlockEstimate]:
        return detect_blocks(self.camera, self.arm.data, *self.region)

    def _deck_intervals(self, gap_tolerance: float) -> list[tuple[float, float]]:
        """The stretches of y where the bridge camera sees a top face at the deck height,
        those at least DECK_SEEN_FRACTION of a block long: a leaning block's top crosses
        that height over a centimetre or two, and it is no deck to close a joint with."""
        deck_top = self.scene.cliff_height + self.scene.block_thickness
        shortest = DECK_SEEN_FRACTION * self.scene.block_length
        return [(start, end) for start, end in self._top_intervals(deck_top, gap_tolerance)
                if end - start >= shortest]

    def _top_intervals(self, height: float, gap_tolerance: float) -> list[tuple[float, float]]:
        # Only top faces at `height` (end faces seen obliquely would fill the cracks in), and
        # only near the plane of the success rays (a deck turned a little about z has ends
        # that reach further at its edges than where the rays are).
        return deck_intervals(self.bridge_camera, self.arm.data, height - TOP_BAND,
                              height + TOP_BAND, DECK_STRIP_HALF_WIDTH,
                              gap_tolerance=gap_tolerance)

    def _designed_joint(self, y: float, z: float) -> bool:
        """Whether the blueprint has a joint between decks within ABUT_RANGE of y at the
        height of a deck centred at z."""
        return self.joints is None or any(
            abs(joint[1] - z) < self.scene.block_thickness / 2 and abs(joint[0] - y) < ABUT_RANGE
            for joint in self.joints)

    def abutted_target(self, target: np.ndarray, angle: float) -> np.ndarray:
        """Shift a flat deck's target along y so that its ends touch the decks already in
        place next to them (seen by the bridge camera)."""
        if not np.isclose(np.sin(np.radians(angle)), 0.0):
            return target
        intervals = self._deck_intervals(DECK_GAP_TOLERANCE)
        half = self.scene.block_length / 2
        left_end, right_end = target[1] - half, target[1] + half
        shift_left = [end + ABUT_CLEARANCE - left_end for _, end in intervals
                      if abs(end - left_end) < ABUT_RANGE
                      and self._designed_joint(left_end, target[2])]
        shift_right = [start - ABUT_CLEARANCE - right_end for start, _ in intervals
                       if abs(start - right_end) < ABUT_RANGE
                       and self._designed_joint(right_end, target[2])]
        shifts = shift_left + shift_right
        if not shifts:
            return target
        shifted = target.copy()
        shifted[1] += float(np.mean(shifts)) if shift_left and shift_right else shifts[0]
        return shifted

    def close_crack(self, target: np.ndarray, angle: float) -> float:
        """After a flat deck is placed: if the bridge camera sees a crack wider than
        CRACK_LIMIT between it and a deck it should touch, push the deck shut from its far
        end (`_push`) where that end is free, else grasp it again where it lies and slide
        it shut; once. Returns the distance closed (0 if there was no crack).

        Grasping a deck that rests on pillars moves it: the closing fingers shove it by up
        to 3 mm, dragging the pillars and the neighbour on them, and it springs back by a
        millimetre when let go (traced). A push touches only the deck's end face. A second
        slide does more harm than good: lifting a deck unloads the pillar it shares with its
        neighbour, which tips and drags the neighbour by a millimetre or so (measured)."""
        if not np.isclose(np.sin(np.radians(angle)), 0.0):
            return 0.0
        self._go_home()  # out of the bridge camera's view
        intervals = self._deck_intervals(CRACK_GAP_TOLERANCE)
        crack = self._crack_next_to(target[1], intervals)
        if crack is None:
            return 0.0
        shift, deck_center = crack
        near_end = deck_center + np.sign(shift) * self.scene.block_length / 2
        if not self._designed_joint(near_end, target[2]):
            return 0.0
        far_end = deck_center + np.sign(shift) * -self.scene.block_length / 2
        pushed = False
        if self._far_end_is_free(far_end, -np.sign(shift), intervals):
            with contextlib.suppress(MotionError):
                self._push(far_end, shift, target[2])
                pushed = True
        if not pushed:
            self._slide(np.array([0.0, deck_center, target[2]]), np.array([0.0, shift]),
                        SLIDE_LIFT)
        return abs(shift)

    @staticmethod
    def _far_end_is_free(end: float, outwards: float,
                         intervals: list[tuple[float, float]]) -> bool:
        """No deck seen (`intervals`) from just beyond the end at y = `end` to PUSH_ROOM
        beyond it (a neighbour touching there makes one seen surface with the deck, which
        reaches in)."""
        low, high = sorted((end + outwards * CRACK_LIMIT, end + outwards * PUSH_ROOM))
        return not any(start < high and stop > low for start, stop in intervals)

    def _push(self, far_end: float, shift: float, deck_z: float) -> None:
        """Push the deck whose far end face is seen at y = `far_end` by `shift` along y,
        with the closed hand against that face (PUSH_*)."""
        arm, outwards = self.arm, -np.sign(shift)
        arm.grip(True)  # a fist: nothing is held
        try:
            self._push_with_fist(far_end, shift, outwards, deck_z)
        except MotionError:
            self._go_home()
            raise
        finally:
            arm.grip(False)

    def _push_with_fist(self, far_end: float, shift: float, outwards: float,
                        deck_z: float) -> None:
        arm = self.arm
        bottom = deck_z - self.scene.block_thickness / 2
        last_error = None
        hand_z = bottom + PUSH_TIP_ABOVE_BOTTOM + self._hand_lowest_below_grasp()
        for rotation in square_top_down_turns():
            above = np.array([0.0, far_end + outwards * PUSH_STANDOFF,
                              hand_z + APPROACH_DISTANCE])
            try:
                arm.move_to(arm.solve(above, rotation))
                break
            except MotionError as error:
                last_error = error
        else:
            raise MotionError(f"cannot reach beside the deck end at y = {far_end:.3f}: "
                              f"{last_error}")
        # Where the face is from the hand now, then stand off PUSH_CLEARANCE from it.
        gap = self._hand_gap(far_end, outwards, deck_z + APPROACH_DISTANCE)
        start, _ = arm.grasp_pose()
        start += [0.0, -outwards * (gap - PUSH_CLEARANCE), 0.0]
        start[2] = hand_z
        arm.move_line(start + [0, 0, APPROACH_DISTANCE], rotation)
        arm.move_line(start, rotation)
        gap = self._hand_gap(far_end, outwards, deck_z)
        here, _ = arm.grasp_pose()
        # The servo offset is carried, not removed: should the deck meet its neighbour
        # early, removing it would push both on.
        arm.move_line(here + [0.0, -outwards * gap + shift, 0.0], rotation,
                      remove_offset=False)
        # Pushed: a failed retreat must not make the caller slide the deck as well; the next
        # planned move starts from here.
        with contextlib.suppress(MotionError):
            here, _ = arm.grasp_pose()
            arm.move_line(here + [0.0, outwards * PUSH_CLEARANCE, 0.0], rotation)
            arm.move_line(here + [0.0, outwards * PUSH_CLEARANCE, APPROACH_DISTANCE], rotation)
        arm.wait(SETTLE_AFTER_PLACE)

    def _hand_lowest_below_grasp(self) -> float:
        """How far below the grasp point the fingers reach as they are now, the hand
        pointing down as at home (their geoms' bounding boxes, from the arm's own model;
        the same at any turn of the hand about the vertical)."""
        model, data = self.arm.model, self.arm.data
        mujoco.mj_kinematics(model, data)
        position, _ = self.arm.grasp_pose()
        lowest = position[2]
        for geom in self.arm.ids.finger_geoms:
            center, half = model.geom_aabb[geom, :3], model.geom_aabb[geom, 3:]
            frame = data.geom_xmat[geom].reshape(3, 3)
            corners = data.geom_xpos[geom] + (center + BOX_CORNERS * half) @ frame.T
            lowest = min(lowest, float(corners[:, 2].min()))
        return position[2] - lowest

    def _hand_gap(self, end: float, outwards: float, z: float) -> float:
        """Distance along y from the deck end face at y = `end` (around height `z`) to the
        arm, by rays cast outwards at the arm's geoms only."""
        model, data = self.arm.model, self.arm.data
        mujoco.mj_kinematics(model, data)
        groups = np.zeros(mujoco.mjNGROUP, dtype=np.uint8)
        groups[ROBOT_GEOM_GROUP] = 1
        half_x, half_z = self.scene.block_depth / 2, self.scene.block_thickness / 2
        distances = []
        for x, dz in itertools.product(np.linspace(-half_x, half_x, 5),
                                       np.linspace(-half_z, half_z, 5)):
            geom = np.array([-1], dtype=np.int32)
            distance = mujoco.mj_ray(model, data, np.array([x, end, z + dz]),
                                     np.array([0.0, outwards, 0.0]), groups, 1, -1, geom)
            if distance >= 0:
                distances.append(distance)
        if not distances:
            raise MotionError(f"the hand is not beside the deck end at y = {end:.3f}")
        return min(distances)

    def _crack_next_to(self, y: float,
                       intervals: list[tuple[float, float]]) -> tuple[float, float] | None:
        """(shift that closes it, the deck's seen centre) for a crack wider than CRACK_LIMIT
        between the deck around `y` and a neighbour within ABUT_RANGE, both among the seen
        deck `intervals`, else None."""
        half = self.scene.block_length / 2
        own = [iv for iv in intervals if iv[0] - half / 2 <= y <= iv[1] + half / 2]
        if not own:
            return None
        start, end = own[0]
        # The seen surface may be this deck merged with a neighbour it touches: only an end
        # near where this deck's own end should be is its end (a slide would otherwise move
        # the neighbour, opening the joint that was shut).
        own_start, own_end = (abs(start - (y - half)) < ABUT_RANGE,
                              abs(end - (y + half)) < ABUT_RANGE)
        left = [start - e for _, e in intervals if own_start and 0 < start - e < ABUT_RANGE]
        right = [s - end for s, _ in intervals if own_end and 0 < s - end < ABUT_RANGE]
        if left and left[0] > CRACK_LIMIT:
            return -(left[0] - ABUT_CLEARANCE), start + half
        if right and right[0] > CRACK_LIMIT:
            return right[0] - ABUT_CLEARANCE, end - half
        return None

    def _slide(self, position: np.ndarray, shift: np.ndarray, lift: float,
               rotation: np.ndarray | None = None) -> None:
        """Grasp top-down at `position` (fingers closing along x, parallel to the cliff
        faces, the hand turned so that the closed fingers hold the block square: `rotation`,
        by default `square_top_down()`), lift by
        `lift` (0: slide it on its supports), move by `shift` (x, y), set it down pressing
        RELEASE_PRESS and let go.

        The moves after the grip start from where the hand is once closed: closing on a
        block that stands on its supports pushes the hand up by about 6 mm (measured on a
        pillar). Aimed from the grasp point instead, the lift never cleared the ground and
        the offset removal pressed the pillar down while it was dragged (traced on the
        policy's 0.168 m design); on 0.289 m the set-down met the ground early and the
        command was wound 2.7 cm down."""
        arm = self.arm
        rotation = square_top_down() if rotation is None else rotation
        arm.move_to(arm.solve(position + [0, 0, APPROACH_DISTANCE], rotation))
        arm.move_line(position, rotation)
        arm.grip(True)
        position, _ = arm.grasp_pose()
        moved = position + [shift[0], shift[1], 0.0]
        try:
            arm.move_line(position + [0, 0, lift], rotation)
            arm.move_line(moved + [0, 0, lift], rotation)
            self._set_down(moved - [0, 0, RELEASE_PRESS], rotation)
        finally:  # never carry on with the fingers closed on a block nobody holds
            arm.grip(False)
        arm.move_line(moved + [0, 0, APPROACH_DISTANCE], rotation)
        arm.wait(SETTLE_AFTER_PLACE)

    def _set_down(self, release: np.ndarray, rotation: np.ndarray) -> None:
        """Bring the held block to just above its resting pose, then press it down to
        `release` (RELEASE_PRESS below that pose): SET_DOWN_HOVER."""
        self.arm.move_line(release + [0, 0, RELEASE_PRESS + SET_DOWN_HOVER], rotation)
        try:
            self.arm.move_line(release, rotation, remove_offset=False)
        except MotionError as error:
            # The press carries the hover's servo correction. Where something held the hand
            # back on the way down, that correction is centimetres, and the press is aimed
            # that far beyond the pose (traced: 15 cm, below the table, on a pillar slide).
            wound = float(np.linalg.norm(self.arm.servo_offset[0]))
            raise MotionError(f"cannot press the block down at "
                              f"{np.round(release, 3).tolist()}: the servo correction "
                              f"carried from the way down is {wound * 1000:.0f} mm "
                              f"(something held the hand back); {error}") from error

    def _go_home(self) -> None:
        if np.abs(self.arm.q - self.arm.home).max() > HOME_TOLERANCE:
            self.arm.move_to(self.arm.home)

    def _identify(self, estimate: BlockEstimate) -> int:
        """Which physical block the estimate is, for bookkeeping of the report only."""
        positions = self.arm.data.xpos[self.arm.ids.block_bodies]
        return int(np.argmin(np.linalg.norm(positions - estimate.center, axis=1)))

    # ------------------------------------------------------------------ one instruction
    def pick(self, estimate: BlockEstimate, physical: int) -> None:
        arm = self.arm
        across = np.cross([0.0, 0.0, 1.0], estimate.axis)
        last_error = None
        for closing in (across, -across):
            rotation = grasp_rotation(TOP_DOWN, closing)
            try:
                pre = arm.solve(estimate.center + [0, 0, APPROACH_DISTANCE], rotation)
                arm.move_to(pre)
                arm.move_line(estimate.center, rotation)
                # Where the hand really is (joint encoders) against where the camera saw the
                # block gives the block's place in the hand, which placing compensates for;
                # across the fingers (grasp x) closing centres it, so that part is dropped.
                hand_position, hand_rotation = arm.grasp_pose()
                arm.grip(True)
                arm.move_line(estimate.center + [0, 0, LIFT_HEIGHT], rotation)
            except MotionError as error:
                last_error = error
                continue
            block_rotation = np.stack([estimate.axis, np.cross([0, 0, 1.0], estimate.axis),
                                       [0, 0, 1.0]], axis=1)
            in_hand = self._seen_depth_in_hand(
                hand_rotation.T @ (estimate.center - hand_position), estimate.axis)
            in_hand[0] = 0.0
            arm.held = HeldBlock(physical, in_hand,
                                 squared_in_hand(hand_rotation.T @ block_rotation))
            return
        raise MotionError(f"cannot grasp the block at {np.round(estimate.center, 3).tolist()}: "
                          f"{last_error}")

    def _seen_depth_in_hand(self, in_hand: np.ndarray, axis: np.ndarray) -> np.ndarray:
        """The block's offset in the hand lifted from the staging table, its depth in the
        fingers (grasp z, vertical) corrected by the height of its top face that the
        staging camera sees beyond the fingers. Closing the hand moves the block 1-3 mm
        along the approach axis (five picks measured); placed sideways as a pillar, that
        depth becomes an error in x, and a pillar sticking out beside the deck resting on it
        is caught by the fingers that later grasp that deck (traced)."""
        hand_position, hand_rotation = self.arm.grasp_pose()
        center = hand_position + hand_rotation @ in_hand
        thickness = self.scene.block_thickness
        top = held_top_height(self.camera, self.arm.data, center[:2], axis,
                              self.scene.block_length, self.scene.block_depth,
                              center[2] + thickness / 2, HELD_TOP_BAND, HELD_END_FROM,
                              HELD_MIN_POINTS)
        if top is None:
            return in_hand
        center[2] = top - thickness / 2
        return hand_rotation.T @ (center - hand_position)

    def _see_upright_in_hand(self) -> None:
        """Correct the model of where the upright block held sideways is in the hand from
        its top face, seen by the bridge camera. Turned upright it moves in the fingers by
        up to 5 mm along the approach (measured), which would be its error in x."""
        arm = self.arm
        hand_position, hand_rotation = arm.grasp_pose()
        center = hand_position + hand_rotation @ arm.held.offset_position
        half = self.scene.block_length / 2
        seen = top_face(self.bridge_camera, arm.data, center[2] + half, HELD_TOP_BAND,
                        center[:2], radius=self.scene.block_thickness)
        if seen is None:
            return
        center = np.array([*seen[0], seen[1] - half])
        arm.held.offset_position = hand_rotation.T @ (center - hand_position)

    def place(self, target_position: np.ndarray, target_rotation: np.ndarray) -> None:
        arm = self.arm
        grasp_in_block = arm.held.offset_rotation.T
        # A pillar: the block's length (its x) vertical. Only a pillar's top face is its end
        # face, which `_see_upright_in_hand` measures; read on a leaning block it found
        # another surface and moved the hand's model of the block by 2.6 cm (traced on the
        # policy's 0.32 m design, a 45 degree block).
        upright = abs(target_rotation[2, 0]) > PILLAR_COSINE
        last_error = None
        options = [(rotation, move)
                   for rotation in placement_grasps(target_rotation, grasp_in_block,
                                                    self.square_section)
                   for move in pre_place_moves(rotation[:, 2])]

        def release_pose(rotation: np.ndarray) -> np.ndarray:  # grasp frame, not block centre
            return target_position - [0, 0, RELEASE_PRESS] - rotation @ arm.held.offset_position

        for rotation, (direction, distance, rise) in options:
            approach = rotation[:, 2]
            release = release_pose(rotation)
            pre_position = release - direction * distance + [0, 0, rise]
            try:
                pre = arm.solve(pre_position, rotation)
                # The release pose must be reachable; it touches the structure by design.
                arm.solve(release, rotation, seed=pre, check_collisions=False)
                arm.move_to(pre)
                if upright and abs(approach[2]) < SIDEWAYS_COSINE:  # its top face clear
                    self._see_upright_in_hand()
                    release = release_pose(rotation)
                    arm.solve(release, rotation, seed=pre, check_collisions=False)
                self._set_down(release, rotation)
                arm.grip(False)
                arm.held = None
            except MotionError as error:
                last_error = error
                continue
            # The block is down; if the straight retreat has no IK solution, the next planned
            # move starts from here (backing up first when it must).
            with contextlib.suppress(MotionError):
                arm.move_line(pre_position, rotation)
            arm.wait(SETTLE_AFTER_PLACE)
            return
        raise MotionError(f"cannot place at {np.round(target_position, 3).tolist()}: "
                          f"{last_error}")

    def place_block(self, target: np.ndarray, target_rotation: np.ndarray,
                    angle: float) -> None:
        """Place the held block; a pillar the hand cannot reach sideways where it belongs
        is stood up further from the cliff and slid there (`STAND_IN_*`), or else carried
        upright from a cliff top (`carry_upright`)."""
        block = self.arm.held.block
        try:
            self.place(target, target_rotation)
            return
        except MotionError as error:
            if not np.isclose(np.cos(np.radians(angle)), 0.0):
                raise
            direct_error = error
        for stand_in in self._stand_ins(target):
            with contextlib.suppress(MotionError):
                self.place(stand_in, target_rotation)
                break
        else:
            try:
                # Not slid afterwards: gripped at its top in a narrow gap, an upright block
                # swings (a 10-40 mm error, measured).
                self.carry_upright(target, target_rotation)
                return
            except MotionError as carry_error:
                raise MotionError(f"{direct_error}; nor stood up within {STAND_IN_RANGE} m "
                                  f"of it to slide it there; nor carried upright: "
                                  f"{carry_error}") from carry_error
        top = target[2] + self.scene.block_length / 2
        seen_near = stand_in[:2]
        for attempt in range(SLIDE_ATTEMPTS):
            self._go_home()  # out of the bridge camera's view
            # Its top face's centre, in x too: fingers closing off-centre would tip it over.
            seen = top_face_center(self.bridge_camera, self.arm.data, top, TOP_BAND,
                                   seen_near, radius=self.scene.block_thickness)
            if seen is None:
                raise MotionError(f"the pillar stood up at y = {stand_in[1]:.3f} is not "
                                  f"seen standing there")
            shift = target[:2] - seen
            if np.linalg.norm(shift) < SLIDE_TOLERANCE:
                return
            grip = np.array([*seen, top - UPRIGHT_GRIP_BELOW_TOP])
            rotation = self._slide_turn(grip, shift, block)
            if rotation is None:
                if attempt == 0:
                    raise MotionError(f"no room for the open hand to slide the pillar "
                                      f"stood up at y = {stand_in[1]:.3f} to y = "
                                      f"{target[1]:.3f}: its fingers would come within "
                                      f"{FINGER_CLEARANCE * 1000:.0f} mm of a cliff or a "
                                      f"block")
                return  # left where the last slide put it: the next would hit a cliff
            self._slide(grip, shift, SLIDE_LIFT, rotation)
            seen_near = target[:2]

    def _slide_turn(self, grip: np.ndarray, shift: np.ndarray,
                    block: int) -> np.ndarray | None:
        """The top-down hand that slides `block`, gripped at `grip`, by `shift`, turned
        either way about the vertical (the far finger of its pair reaches about 4.7 cm one way
        and 3.6 cm the other): of those whose open fingers come down at `grip` FINGER_CLEARANCE
        clear of the cliffs and the other blocks, the one whose fingers open widest of them
        where the slide ends; None if neither comes down clear. A finger set down on a cliff
        top held the hand 5 cm up, and the servo correction that followed wound the command
        12 cm down and tipped the pillar (traced). Opening against a cliff face where the
        slide ends only stops that finger (a pillar 4 mm from the cliff was slid there)."""
        arm = self.arm
        others = [*arm.ids.cliff_geoms, *np.delete(arm.ids.block_geoms, block).tolist()]
        best, best_end = None, -np.inf
        for rotation in square_top_down_turns():
            try:
                at_grip = arm.solve(grip, rotation, check_collisions=False)
                at_end = arm.solve(grip + [shift[0], shift[1], 0.0], rotation, seed=at_grip,
                                   check_collisions=False)
            except MotionError:
                continue
            if arm.finger_clearance(at_grip, others, FINGER_CLEARANCE) < FINGER_CLEARANCE:
                continue
            end_clearance = arm.finger_clearance(at_end, others, FINGER_CLEARANCE)
            if end_clearance > best_end:
                best, best_end = rotation, end_clearance
        return best

    def carry_upright(self, target: np.ndarray, target_rotation: np.ndarray) -> None:
        """Stand the held block up on top of a cliff (nearer cliff first; spots where an
        earlier attempt left a block are skipped), see its top face from the bridge camera,
        regrasp it top-down (`UPRIGHT_GRIP_BELOW_TOP` down) and lower it into place from
        above. If it cannot be lowered in, it is stood back on the cliff top rather than let
        go near the gap."""
        arm, block = self.arm, self.arm.held.block
        errors = []
        for spot in self._cliff_top_spots(target):
            try:
                self.place(spot, target_rotation)
                break
            except MotionError as error:
                errors.append(str(error))
        else:
            raise MotionError(f"cannot stand it up on either cliff: {'; '.join(errors)}")
        self.occupied_spots.append(spot)  # until it is lifted off again
        self._go_home()  # out of the camera's view
        top = spot[2] + self.scene.block_length / 2
        seen = top_face_center(self.bridge_camera, arm.data, top, TOP_BAND, spot[:2],
                               radius=self.scene.block_thickness)
        if seen is None:
            raise MotionError(f"the block stood up on the cliff at "
                              f"{np.round(spot[:2], 3).tolist()} is not seen standing there")
        center = np.array([*seen, spot[2]])
        grip = np.array([*seen, top - UPRIGHT_GRIP_BELOW_TOP])
        rotation = square_top_down()
        arm.move_to(arm.solve(grip + [0, 0, APPROACH_DISTANCE], rotation))
        arm.move_line(grip, rotation)
        arm.grip(True)
        # Where the hand is once closed (closing on a block that stands on its support
        # moves the hand, not the block) gives the block's place in the hand.
        hand_position, hand_rotation = arm.grasp_pose()
        in_hand = hand_rotation.T @ (center - hand_position)
        in_hand[0] = 0.0  # closing centres it across the fingers (grasp x)
        arm.held = HeldBlock(block, in_hand, upright_in_hand(hand_rotation.T @ target_rotation))
        arm.move_line(grip + [0, 0, APPROACH_DISTANCE], rotation)
        self.occupied_spots.pop()
        try:
            self.place(target, target_rotation)
        except MotionError:
            with contextlib.suppress(MotionError):
                self.place(spot, target_rotation)
                self.occupied_spots.append(spot)
            raise

    def _cliff_top_spots(self, target: np.ndarray) -> list[np.ndarray]:
        """Upright block centres on the cliff tops (`CLIFF_SPOT_*`), the cliff nearer to
        `target` first."""
        z = self.scene.cliff_height + self.scene.block_length / 2
        offset = self.gap / 2 + CLIFF_SPOT_INSET
        ys = [self.center - offset, self.center + offset]
        spots = [np.array([CLIFF_SPOT_X, y, z]) for y in ys
                 if not any(np.isclose(used[1], y) for used in self.occupied_spots)]
        return sorted(spots, key=lambda spot: abs(spot[1] - target[1]))

    def _stand_ins(self, target: np.ndarray) -> list[np.ndarray]:
        """Positions nearer the middle of the gap than `target`, nearest first, where the
        sideways fingers clear the pillars the blueprint has already stood up."""
        toward = 1.0 if self.center >= target[1] else -1.0
        steps = np.arange(1, round(STAND_IN_RANGE / STAND_IN_STEP) + 1) * STAND_IN_STEP
        keep_off = self.scene.block_thickness + STAND_IN_CLEARANCE
        off_middle = abs(target[1] - self.center)
        positions = []
        for y in target[1] + toward * steps:
            if abs(y - self.center) >= off_middle:
                break  # past the middle, it would only near the other cliff
            if all(abs(y - other) >= keep_off for other in self.pillars):
                positions.append(np.array([target[0], y, target[2]]))
        return positions

    # ------------------------------------------------------------------ a blueprint
    def build(self, instructions: list[Instruction]) -> BuildReport:
        start = time.perf_counter()
        self.joints = deck_joints(instructions, self.scene)
        placements = []
        for index, (instruction, z, reset) in enumerate(
                effective_targets(instructions, self.scene, self.gap, self.center)):
            placements.append(self._execute(index, instruction, z, reset))
        final_cracks = self.close_last_cracks()
        # Out of the way of the judging rays; if no path home exists the arm stays put.
        with contextlib.suppress(MotionError):
            self.arm.move_to(self.arm.home)
        report = self._report(placements, time.perf_counter() - start)
        report.final_cracks_closed_m = final_cracks
        return report

    def close_last_cracks(self) -> list[float]:
        """Push shut the cracks that placing later decks opened between earlier ones
        (traced on the 0.32 m Π: placing and pushing the last deck opened the joint between
        the first two by 2.3 mm), leftmost first, re-measuring after each push. Of the two
        seen surfaces beside a crack, the shorter whose outer end is free is pushed.
        Returns the widths of the cracks pushed; stops at the first move that fails."""
        closed = []
        deck_z = self.scene.cliff_height + self.scene.block_thickness / 2
        for _ in range(len(self.physical)):
            try:
                self._go_home()  # out of the bridge camera's view
            except MotionError:
                break
            intervals = self._deck_intervals(CRACK_GAP_TOLERANCE)
            cracks = [(k, intervals[k + 1][0] - intervals[k][1])
                      for k in range(len(intervals) - 1)
                      if self._designed_joint((intervals[k][1] + intervals[k + 1][0]) / 2,
                                              deck_z)]
            choice = None
            for k, width in cracks:
                free = (self._free_sides(intervals, k, width)
                        if CRACK_LIMIT < width < ABUT_RANGE else [])
                if free:
                    choice = width, free[0]
                    break
            if choice is None:
                break
            width, (_, far_end, shift) = choice
            try:
                self._push(far_end, shift, deck_z)
            except MotionError:
                break
            closed.append(width)
        return closed

    def _free_sides(self, intervals: list[tuple[float, float]], k: int,
                    width: float) -> list[tuple[float, float, float]]:
        """(length, outer end, shift that closes the crack) of the seen surfaces either
        side of the crack after intervals[k] whose outer end is free, shorter first."""
        sides = [(intervals[k][1] - intervals[k][0], intervals[k][0], width - ABUT_CLEARANCE),
                 (intervals[k + 1][1] - intervals[k + 1][0], intervals[k + 1][1],
                  -(width - ABUT_CLEARANCE))]
        return [side for side in sorted(sides)
                if self._far_end_is_free(side[1], -np.sign(side[2]), intervals)]

    def _execute(self, index: int, instruction: Instruction, z: float, reset: bool) -> Placement:
        block = instruction.block
        if reset:
            status = ("skipped: a reset action on a block in staging is a no-op"
                      if block not in self.physical else
                      "skipped: removing a block from the structure is not supported")
            return Placement(index, block, status)
        if block in self.physical:
            return Placement(index, block, "skipped: moving a block that is already in the "
                                           "structure is not supported")
        target = np.array([0.0, instruction.y, z])
        target_rotation = rotation_x(np.radians(instruction.angle)) @ LYING_ACROSS
        placement = Placement(index, block, "placed", target.tolist())
        planned_before = len(self.arm.log.planning_times)
        try:
            # Home first: out of the cameras' view, and every pick starts from the same
            # configuration (IK seeded there finds the same arm posture each time).
            self._go_home()
            target = self.abutted_target(target, instruction.angle)
            placement.target = target.tolist()
            staged = self.staged_blocks()
            if not staged:
                raise MotionError("the camera sees no block in the staging row")
            # The staged block nearest to the arm's current grasp position: short moves.
            here, _ = self.arm.grasp_pose()
            estimate = min(staged, key=lambda e: np.linalg.norm(e.center - here))
            physical = self._identify(estimate)
            self.pick(estimate, physical)
            self.place_block(target, target_rotation, instruction.angle)
            if np.isclose(np.cos(np.radians(instruction.angle)), 0.0):
                self.pillars.append(float(target[1]))
            try:
                placement.crack_closed_m = self.close_crack(target, instruction.angle)
            except MotionError as error:
                placement.status = f"placed (crack not closed: {error})"
            self.physical[block] = physical
            placement.position_error_m, placement.angle_error_deg = self._error(
                physical, target, target_rotation)
        except MotionError as error:
            placement.status = f"failed: {error}"
            if self.arm.held is not None:  # put down what it holds, wherever it is safe
                self.arm.grip(False)
                self.arm.held = None
        placement.planning_times_s = self.arm.log.planning_times[planned_before:]
        return placement

    def _error(self, physical: int, target: np.ndarray, target_rotation: np.ndarray):
        data, body = self.arm.data, self.arm.ids.block_bodies[physical]
        position_error = float(np.linalg.norm(data.xpos[body] - target))
        axis = data.xmat[body].reshape(3, 3)[:, 0]
        cosine = min(1.0, abs(float(axis @ target_rotation[:, 0])))
        return position_error, float(np.degrees(np.arccos(cosine)))

    def _report(self, placements: list[Placement], wall: float) -> BuildReport:
        model, data = self.arm.model, self.arm.data
        mujoco.mj_kinematics(model, data)
        skyline = Skyline(model, self.scene, self.arm.ids.block_geoms, self.gap, self.center,
                          geomgroup=rays_ignore_robot())
        heights, on_block = skyline.cast(data)
        success = bool(skyline.covered(heights, on_block).all())
        left, right = self.center - self.gap / 2, self.center + self.gap / 2
        ys = data.xpos[self.arm.ids.block_bodies, 1]
        xs = data.xpos[self.arm.ids.block_bodies, 0]
        in_valley = int(np.sum((np.abs(xs) < 0.1) & (ys > left - self.scene.block_length / 2)
                               & (ys < right + self.scene.block_length / 2)))
        times = self.arm.log.planning_times
        errors = [p.position_error_m for p in placements if p.position_error_m is not None]
        return BuildReport(
            success=success, blocks_used=in_valley, placements=placements,
            planning_time_median_s=float(np.median(times)) if times else None,
            placement_error_max_m=max(errors) if errors else None,
            roughness_m=total_variation(heights), sim_seconds=float(data.time),
            wall_seconds=wall, frames=self.arm.log.frames)
