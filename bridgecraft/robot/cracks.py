"""Closing the joints between decks: aim a deck to touch its neighbour, push a crack the
bridge camera still sees shut, and after the last block push shut the cracks that later
placements opened.

Only joints the blueprint has (`deck_joints`) are closed: a deck the blueprint holds a few
millimetres off another, aimed to touch it, can tip it into the gap.
"""

from __future__ import annotations

import contextlib
import itertools

import numpy as np

from bridgecraft.blueprint import Instruction, kind_of
from bridgecraft.config import SceneConfig
from bridgecraft.robot.arm import MotionError
from bridgecraft.robot.context import BuildContext
from bridgecraft.robot.grasps import square_top_down_turns
from bridgecraft.robot.moves import Moves
from bridgecraft.robot.params import BUILD_PARAMS, BuildParams
from bridgecraft.robot.perception import deck_intervals, seen_above, seen_points

Intervals = list[tuple[float, float]]  # stretches of y where a deck top is seen


def deck_joints(instructions: list[Instruction], scene: SceneConfig,
                params: BuildParams = BUILD_PARAMS) -> list[np.ndarray]:
    """(y, z) where the ends of two lying decks of the blueprint (each block where its last
    instruction puts it, each of its own length) meet at the same height, `crack_limit`
    apart or less."""
    last = {instruction.block: instruction for instruction in instructions}
    decks = [i for i in last.values() if i.kind == "deck"]
    limit = params.crack_limit

    def ends(deck: Instruction) -> tuple[float, float]:
        half = scene.length_of(deck.block) / 2
        return deck.y - half, deck.y + half

    return [np.array([(ends(left)[1] + ends(right)[0]) / 2, left.z])
            for left in decks for right in decks
            if abs(left.z - right.z) < scene.block_thickness / 2
            and -limit <= ends(right)[0] - ends(left)[1] <= limit
            and left.y < right.y]


class Cracks:
    def __init__(self, context: BuildContext, moves: Moves):
        self.context, self.moves = context, moves
        self.arm, self.params, self.scene = context.arm, context.params, context.scene

    # ------------------------------------------------------------------ seeing decks
    def look(self) -> np.ndarray:
        """What the bridge camera sees now (`seen_points`), for the tests below."""
        return seen_points(self.context.bridge_camera, self.arm.data)

    def deck_intervals(self, gap_tolerance: float, seen: np.ndarray) -> Intervals:
        """The stretches of y where the bridge camera sees (`seen`, a `look`) a top face at
        the deck height, those at least `deck_seen_fraction` of the shortest block on offer
        long: a leaning block's top crosses that height over a centimetre or two, and it is
        no deck to close a joint with."""
        deck_top = self.scene.cliff_height + self.scene.block_thickness
        shortest = self.params.deck_seen_fraction * min(self.scene.lengths)
        return [(start, end) for start, end in self.top_intervals(deck_top, gap_tolerance, seen)
                if end - start >= shortest]

    def top_intervals(self, height: float, gap_tolerance: float, seen: np.ndarray) -> Intervals:
        # Only top faces at `height` (end faces seen obliquely would fill the cracks in), and
        # only near the plane of the success rays (a deck turned a little about z has ends
        # that reach further at its edges than where the rays are).
        band = self.params.top_band
        return deck_intervals(seen, height - band, height + band,
                              self.params.deck_strip_half_width, gap_tolerance=gap_tolerance)

    def designed_joint(self, y: float, z: float) -> bool:
        """Whether the blueprint has a joint between decks within `abut_range` of y at the
        height of a deck centred at z."""
        joints = self.context.joints
        return joints is None or any(
            abs(joint[1] - z) < self.scene.block_thickness / 2
            and abs(joint[0] - y) < self.params.abut_range for joint in joints)

    # ------------------------------------------------------------------ one new deck
    def abutted_target(self, target: np.ndarray, angle: float, length: float) -> np.ndarray:
        """Shift a flat deck's target along y so that its ends (the deck `length` long) touch
        the decks already in place next to them (seen by the bridge camera)."""
        if kind_of(angle) != "deck":
            return target
        reach, clearance = self.params.abut_range, self.params.abut_clearance
        intervals = self.deck_intervals(self.params.deck_gap_tolerance, self.look())
        half = length / 2
        left_end, right_end = target[1] - half, target[1] + half
        shift_left = [end + clearance - left_end for _, end in intervals
                      if abs(end - left_end) < reach
                      and self.designed_joint(left_end, target[2])]
        shift_right = [start - clearance - right_end for start, _ in intervals
                       if abs(start - right_end) < reach
                       and self.designed_joint(right_end, target[2])]
        shifts = shift_left + shift_right
        if not shifts:
            return target
        shifted = target.copy()
        shifted[1] += float(np.mean(shifts)) if shift_left and shift_right else shifts[0]
        return shifted

    def close_crack(self, target: np.ndarray, angle: float, length: float) -> float:
        """After a flat deck `length` long is placed: if the bridge
        camera sees a crack wider than
        `crack_limit` between it and a deck it should touch, push the deck shut from its far
        end (`push`) where that end is free, again while a crack stays (`push_attempts`),
        else grasp it again where it lies and slide it shut, once. Returns the distance
        closed (0 if there was no crack).

        A push, not a grasp: closing the fingers on a deck that rests on pillars shoves it
        and the pillars under it, and a slid deck springs back when let go; a push touches
        only the deck's end face. A second slide does more harm than good: lifting a deck
        unloads the pillar it shares with its neighbour, which tips and drags the neighbour."""
        if kind_of(angle) != "deck":
            return 0.0
        self.moves.go_home()  # out of the bridge camera's view
        seen = self.look()
        intervals = self.deck_intervals(self.params.crack_gap_tolerance, seen)
        crack = self.crack_next_to(target[1], intervals, length)
        if crack is None:
            return 0.0
        shift, deck_center = crack
        half = length / 2
        near_end = deck_center + np.sign(shift) * half
        if not self.designed_joint(near_end, target[2]):
            return 0.0
        # A crack a push left (a deck on one pillar tips it and comes back with it as the
        # fist leaves) is pushed again, re-measured: nothing leans on the deck yet.
        closed = 0.0
        for _ in range(self.params.push_attempts):
            far_end = deck_center - np.sign(shift) * half
            if not self.far_end_is_free(far_end, -np.sign(shift), intervals, target[2], seen):
                break
            try:
                self.push(far_end, shift, target[2])
            except MotionError:
                break
            closed += abs(shift)
            self.moves.go_home()
            seen = self.look()
            intervals = self.deck_intervals(self.params.crack_gap_tolerance, seen)
            crack = self.crack_next_to(target[1], intervals, length)
            if crack is None:
                break
            shift, deck_center = crack
        if closed == 0.0:  # not pushed: its far end is not free, or out of reach
            self.moves.slide(np.array([0.0, deck_center, target[2]]), np.array([0.0, shift]),
                             self.params.slide_lift)
            closed = abs(shift)
        return closed

    def crack_next_to(self, y: float, intervals: Intervals,
                      length: float) -> tuple[float, float] | None:
        """(shift that closes it, the deck's seen centre) for a crack wider than
        `crack_limit` between the deck `length` long around `y`
        and a neighbour within `abut_range`, both among the seen deck `intervals`, else
        None."""
        reach, clearance = self.params.abut_range, self.params.abut_clearance
        half = length / 2
        own = [iv for iv in intervals if iv[0] - half / 2 <= y <= iv[1] + half / 2]
        if not own:
            return None
        start, end = own[0]
        # The seen surface may be this deck merged with a neighbour it touches: only an end
        # near where this deck's own end should be is its end (a slide would otherwise move
        # the neighbour, opening the joint that was shut).
        own_start, own_end = abs(start - (y - half)) < reach, abs(end - (y + half)) < reach
        left = [start - e for _, e in intervals if own_start and 0 < start - e < reach]
        right = [s - end for s, _ in intervals if own_end and 0 < s - end < reach]
        if left and left[0] > self.params.crack_limit:
            return -(left[0] - clearance), start + half
        if right and right[0] > self.params.crack_limit:
            return right[0] - clearance, end - half
        return None

    def far_end_is_free(self, end: float, outwards: float, intervals: Intervals,
                        deck_z: float, seen: np.ndarray) -> bool:
        """No deck seen (`intervals`) from just beyond the end at y = `end` to `push_room`
        beyond it (a neighbour touching there makes one seen surface with the deck, which
        reaches in), and nothing else seen there (`seen`, the look `intervals` came from)
        above the fist's tip: a block leaning on the end face is no deck, and the fist
        coming down would knock it and the deck off."""
        params = self.params
        low, high = sorted((end + outwards * params.crack_limit, end + outwards * params.push_room))
        if any(start < high and stop > low for start, stop in intervals):
            return False
        tip = deck_z - self.scene.block_thickness / 2 + params.push_tip_above_bottom
        return not seen_above(seen, tip, (low, high), self.scene.block_depth / 2)

    # ------------------------------------------------------------------ after the last block
    def close_last_cracks(self) -> list[float]:
        """Push shut the cracks that placing later decks opened between earlier ones,
        leftmost first, re-measuring after each push. Of the two seen surfaces beside a
        crack, the shorter whose outer end is free is pushed. A joint pushed
        `push_attempts` times is left as it is: a crack that pushes do not close would
        otherwise take every turn from the cracks beside it. Returns the widths of the
        cracks pushed; stops at the first move that fails."""
        params = self.params
        closed = []
        pushed_at: list[float] = []  # where each push's crack was
        deck_z = self.scene.cliff_height + self.scene.block_thickness / 2
        for _ in range(len(self.context.physical)):
            try:
                self.moves.go_home()  # out of the bridge camera's view
            except MotionError:
                break
            seen = self.look()
            intervals = self.deck_intervals(params.crack_gap_tolerance, seen)
            cracks = [(k, intervals[k + 1][0] - intervals[k][1], at)
                      for k in range(len(intervals) - 1)
                      for at in [(intervals[k][1] + intervals[k + 1][0]) / 2]
                      if self.designed_joint(at, deck_z)]
            choice = None
            for k, width, at in cracks:
                tried = sum(abs(at - earlier) < params.abut_range for earlier in pushed_at)
                free = (self._free_sides(intervals, k, width, deck_z, seen)
                        if params.crack_limit < width < params.abut_range
                        and tried < params.push_attempts else [])
                if free:
                    choice = width, at, free[0]
                    break
            if choice is None:
                break
            width, at, (_, far_end, shift) = choice
            try:
                self.push(far_end, shift, deck_z)
            except MotionError:
                break
            closed.append(width)
            pushed_at.append(at)
        return closed

    def _free_sides(self, intervals: Intervals, k: int, width: float, deck_z: float,
                    seen: np.ndarray) -> list[tuple[float, float, float]]:
        """(length, outer end, shift that closes the crack) of the seen surfaces either
        side of the crack after intervals[k] whose outer end is free, shorter first."""
        closing = width - self.params.abut_clearance
        sides = [(intervals[k][1] - intervals[k][0], intervals[k][0], closing),
                 (intervals[k + 1][1] - intervals[k + 1][0], intervals[k + 1][1], -closing)]
        return [side for side in sorted(sides)
                if self.far_end_is_free(side[1], -np.sign(side[2]), intervals, deck_z, seen)]

    # ------------------------------------------------------------------ the push
    def push(self, far_end: float, shift: float, deck_z: float) -> None:
        """Push the deck whose far end face is seen at y = `far_end` by `shift` along y,
        with the closed hand against that face (`push_*`)."""
        arm, outwards = self.arm, -np.sign(shift)
        arm.grip(True)  # a fist: nothing is held
        try:
            self._push_with_fist(far_end, shift, outwards, deck_z)
        except MotionError:
            self.moves.go_home()
            raise
        finally:
            arm.grip(False)

    def _push_with_fist(self, far_end: float, shift: float, outwards: float,
                        deck_z: float) -> None:
        """Lower the fist beside the deck's end, `push_tip_above_bottom` above its underside
        (clear of the pillar top or cliff beside it), `push_clearance` from the end face, and
        move it along y until the deck touches its neighbour."""
        arm, params = self.arm, self.params
        approach = params.approach_distance
        bottom = deck_z - self.scene.block_thickness / 2
        last_error = None
        hand_z = bottom + params.push_tip_above_bottom + arm.fingers_reach_below_grasp()
        for rotation in square_top_down_turns():
            above = np.array([0.0, far_end + outwards * params.push_standoff,
                              hand_z + approach])
            try:
                arm.move_to(arm.solve(above, rotation))
                break
            except MotionError as error:
                last_error = error
        else:
            raise MotionError(f"cannot reach beside the deck end at y = {far_end:.3f}: "
                              f"{last_error}")
        # Where the face is from the hand now, then stand off `push_clearance` from it.
        gap = self._hand_gap(far_end, outwards, deck_z + approach)
        start, _ = arm.grasp_pose()
        start += [0.0, -outwards * (gap - params.push_clearance), 0.0]
        start[2] = hand_z
        arm.move_line(start + [0, 0, approach], rotation)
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
            arm.move_line(here + [0.0, outwards * params.push_clearance, 0.0], rotation)
            arm.move_line(here + [0.0, outwards * params.push_clearance, approach], rotation)
        arm.wait(params.settle_after_place)

    def _hand_gap(self, end: float, outwards: float, z: float) -> float:
        """Distance along y from the deck end face at y = `end` (around height `z`) to the
        arm, by rays cast outwards from a grid over the face at the arm's own geoms."""
        half_x, half_z = self.scene.block_depth / 2, self.scene.block_thickness / 2
        origins = [np.array([x, end, z + dz])
                   for x, dz in itertools.product(np.linspace(-half_x, half_x, 5),
                                                  np.linspace(-half_z, half_z, 5))]
        distances = self.arm.distances_to_arm(origins, np.array([0.0, outwards, 0.0]))
        if not distances:
            raise MotionError(f"the hand is not beside the deck end at y = {end:.3f}")
        return min(distances)
