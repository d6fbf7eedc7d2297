"""Picking a block from the staging row, placing it, setting it down and sliding it."""

from __future__ import annotations

import contextlib

import numpy as np

from bridgecraft.robot.arm import MotionError
from bridgecraft.robot.context import BuildContext
from bridgecraft.robot.grasps import (
    is_sideways,
    placement_grasps,
    pre_place_moves,
    square_top_down,
    squared_in_hand,
    top_down_across,
)
from bridgecraft.robot.perception import (
    BlockEstimate,
    detect_blocks,
    held_top_face,
    held_top_height,
    top_face,
)


class Moves:
    def __init__(self, context: BuildContext):
        self.context = context
        self.arm, self.params, self.scene = context.arm, context.params, context.scene

    def go_home(self) -> None:
        self.arm.go_home(self.params.home_tolerance)

    def staged_blocks(self) -> list[BlockEstimate]:
        return detect_blocks(self.context.camera, self.arm.data, *self.context.staging_region)

    def identify(self, estimate: BlockEstimate) -> int:
        """Which physical block the estimate is, for bookkeeping of the report only."""
        return int(np.argmin(np.linalg.norm(self.arm.block_centres() - estimate.center, axis=1)))

    # ------------------------------------------------------------------ pick
    def pick(self, estimate: BlockEstimate, physical: int, length: float) -> None:
        """Grasp the staged block top-down at its centre across its narrow faces and lift it;
        `length` is the block's, as the build knows it."""
        arm, approach, lift = self.arm, self.params.approach_distance, self.params.lift_height
        last_error = None
        for rotation in top_down_across(estimate.axis):
            try:
                pre = arm.solve(estimate.center + [0, 0, approach], rotation)
                arm.move_to(pre)
                arm.move_line(estimate.center, rotation)
                # Where the hand really is (joint encoders) against where the camera saw the
                # block gives the block's place in the hand, which placing compensates for;
                # across the fingers (grasp x) closing centres it, so that part is dropped.
                hand_position, hand_rotation = arm.grasp_pose()
                arm.grip(True)
                arm.move_line(estimate.center + [0, 0, lift], rotation)
            except MotionError as error:
                last_error = error
                continue
            block_rotation = np.stack([estimate.axis, np.cross([0, 0, 1.0], estimate.axis),
                                       [0, 0, 1.0]], axis=1)
            in_hand = self._seen_depth_in_hand(
                hand_rotation.T @ (estimate.center - hand_position), estimate.axis, length)
            in_hand[0] = 0.0
            arm.hold(physical, in_hand, squared_in_hand(hand_rotation.T @ block_rotation))
            return
        raise MotionError(f"cannot grasp the block at {np.round(estimate.center, 3).tolist()}: "
                          f"{last_error}")

    def _seen_depth_in_hand(self, in_hand: np.ndarray, axis: np.ndarray,
                            length: float) -> np.ndarray:
        """The block's offset in the hand lifted from the staging table, its depth in the
        fingers (grasp z, vertical) corrected by the height of its top face that the
        staging camera sees beyond the fingers. Closing the hand moves the block along the
        approach axis by millimetres; placed sideways as a pillar, that depth would become
        an error in x, where the fingers that later grasp the deck on it catch it. A block
        no longer than twice `held_end_from` shows no top beyond the fingers and is left as
        it is."""
        params = self.params
        hand_position, hand_rotation = self.arm.grasp_pose()
        center = hand_position + hand_rotation @ in_hand
        thickness = self.scene.block_thickness
        top = held_top_height(self.context.camera, self.arm.data, center[:2], axis,
                              length, self.scene.block_depth,
                              center[2] + thickness / 2, params.held_top_band,
                              params.held_end_from, params.held_min_points)
        if top is None:
            return in_hand
        center[2] = top - thickness / 2
        return hand_rotation.T @ (center - hand_position)

    def _see_upright_in_hand(self) -> None:
        """Correct the model of where the upright block held sideways is in the hand from
        its top face, seen by the bridge camera: turned upright it moves in the fingers
        along the approach, which would be its error in x."""
        arm = self.arm
        hand_position, hand_rotation = arm.grasp_pose()
        center = hand_position + hand_rotation @ arm.held.offset_position
        half = self.context.length_of(arm.held_block) / 2
        seen = top_face(self.context.bridge_camera, arm.data, center[2] + half,
                        self.params.held_top_band, center[:2],
                        radius=self.scene.block_thickness)
        if seen is None:
            return
        center = np.array([*seen[0], seen[1] - half])
        arm.held.offset_position = hand_rotation.T @ (center - hand_position)

    def _see_deck_in_hand(self) -> bool:
        """Correct the model of the deck held from above from its top face, seen by the
        bridge camera beyond the fingers: where it is along its length (both ends, or the
        one the arm does not hide and the block's length) and, where both ends are seen,
        its height and how it is tilted. The grip moves a deck by millimetres along its
        length and tilts it by degrees (1.5 along it and 3 across it, traced); set down that
        far off, or one edge first, it comes to rest millimetres from the deck it should
        touch. Whether it was seen."""
        arm, params = self.arm, self.params
        hand_position, hand_rotation = arm.grasp_pose()
        center = hand_position + hand_rotation @ arm.held.offset_position
        axis = hand_rotation @ arm.held.offset_rotation[:, 0]  # near horizontal: `place` checks
        level = np.array([axis[0], axis[1], 0.0]) / np.linalg.norm(axis[:2])
        length = self.context.length_of(arm.held_block)
        half_thickness = self.scene.block_thickness / 2
        top = held_top_face(self.context.bridge_camera, arm.data, center[:2], level, length,
                            self.scene.block_depth, center[2] + half_thickness,
                            params.held_top_band, params.held_end_from,
                            params.held_end_reach, params.held_min_points)
        if top.low is None and top.high is None:
            return False
        if top.low is None or top.high is None:
            shift = top.low + length / 2 if top.high is None else top.high - length / 2
        else:
            shift = (top.low + top.high) / 2
        center += level * shift
        if top.normal is not None:
            rise = -(top.normal[:2] @ level[:2]) / top.normal[2]  # along the length, per m
            center[2] = top.height + rise * shift - half_thickness
            # Turn the model by the least rotation that takes the normal of its top face (of
            # the block's axes across its length, the one nearest to up) to the seen face's.
            across = hand_rotation @ arm.held.offset_rotation[:, 1:]
            up = max((sign * across[:, k] for k in range(2) for sign in (1.0, -1.0)),
                     key=lambda direction: direction[2])
            arm.held.offset_rotation = (hand_rotation.T @ _turn_onto(up, top.normal)
                                        @ hand_rotation @ arm.held.offset_rotation)
        arm.held.offset_position = hand_rotation.T @ (center - hand_position)
        return True

    # ------------------------------------------------------------------ place
    def place(self, target_position: np.ndarray, target_rotation: np.ndarray) -> None:
        """Put the held block at (target_position, target_rotation) and let go, trying each
        grasp that holds it so (`placement_grasps`) and each way in (`pre_place_moves`)."""
        arm, params = self.arm, self.params
        grasp_in_block = arm.held.offset_rotation.T
        # Only a pillar's top face is its end face, which `_see_upright_in_hand` measures;
        # on a leaning block it would find another surface.
        upright = abs(target_rotation[2, 0]) > params.pillar_cosine
        lying = abs(target_rotation[2, 0]) < params.deck_sine
        last_error = None
        options = [(rotation, move)
                   for rotation in placement_grasps(target_rotation, grasp_in_block,
                                                    self.context.square_section, params)
                   for move in pre_place_moves(rotation[:, 2], params)]

        def release_pose(rotation: np.ndarray) -> np.ndarray:  # grasp frame, not block centre
            return (target_position - [0, 0, params.release_press]
                    - rotation @ arm.held.offset_position)

        for rotation, (direction, distance, rise) in options:
            release = release_pose(rotation)
            pre_position = release - direction * distance + [0, 0, rise]
            try:
                pre = arm.solve(pre_position, rotation)
                # The release pose must be reachable; it touches the structure by design.
                arm.solve(release, rotation, seed=pre, check_collisions=False)
                arm.move_to(pre)
                if upright and is_sideways(rotation[:, 2], params):  # its top face clear
                    self._see_upright_in_hand()
                    release = release_pose(rotation)
                    arm.solve(release, rotation, seed=pre, check_collisions=False)
                elif lying:
                    modelled = arm.held.offset_rotation
                    if self._see_deck_in_hand():
                        # The hand turns so that the deck, as now seen, is set down as planned,
                        # here, above the structure: turning on the way down swings the
                        # deck's ends by millimetres, onto the neighbour it is to touch.
                        rotation = rotation @ modelled @ arm.held.offset_rotation.T
                        release = release_pose(rotation)
                        arm.solve(release, rotation, seed=pre, check_collisions=False)
                        arm.move_line(pre_position, rotation)
                self.set_down(release, rotation)
                arm.let_go()
            except MotionError as error:
                last_error = error
                continue
            # The block is down; if the straight retreat has no IK solution, the next planned
            # move starts from here (backing up first when it must).
            with contextlib.suppress(MotionError):
                arm.move_line(pre_position, rotation)
            arm.wait(params.settle_after_place)
            return
        raise MotionError(f"cannot place at {np.round(target_position, 3).tolist()}: "
                          f"{last_error}")

    def set_down(self, release: np.ndarray, rotation: np.ndarray) -> None:
        """Bring the held block `set_down_hover` above its resting pose with the servo offset
        removed, then press it down to `release` (`release_press` below that pose) carrying
        that correction and no more: removing the offset while pressing would push the
        command ever deeper, and the wound-up arm lurches when the fingers open."""
        params = self.params
        self.arm.move_line(release + [0, 0, params.release_press + params.set_down_hover],
                           rotation)
        try:
            self.arm.move_line(release, rotation, remove_offset=False)
        except MotionError as error:
            # Where something held the hand back on the way down, the carried correction is
            # centimetres, and the press is aimed that far beyond the pose.
            wound = float(np.linalg.norm(self.arm.servo_offset[0]))
            raise MotionError(f"cannot press the block down at "
                              f"{np.round(release, 3).tolist()}: the servo correction "
                              f"carried from the way down is {wound * 1000:.0f} mm "
                              f"(something held the hand back); {error}") from error

    def slide(self, position: np.ndarray, shift: np.ndarray, lift: float,
              rotation: np.ndarray | None = None) -> None:
        """Grasp top-down at `position` (the hand turned so that the closed fingers hold the
        block square: `rotation`, by default `square_top_down()`), lift by `lift` (0: slide
        it on its supports), move by `shift` (x, y), set it down pressing `release_press`
        and let go.

        The moves after the grip start from where the hand is once closed: closing on a
        block that stands on its supports pushes the hand up by millimetres, and aimed from
        the grasp point the lift would not clear the ground."""
        arm, params = self.arm, self.params
        rotation = square_top_down() if rotation is None else rotation
        arm.move_to(arm.solve(position + [0, 0, params.approach_distance], rotation))
        arm.move_line(position, rotation)
        arm.grip(True)
        position, _ = arm.grasp_pose()
        moved = position + [shift[0], shift[1], 0.0]
        try:
            arm.move_line(position + [0, 0, lift], rotation)
            arm.move_line(moved + [0, 0, lift], rotation)
            self.set_down(moved - [0, 0, params.release_press], rotation)
        finally:  # never carry on with the fingers closed on a block nobody holds
            arm.grip(False)
        arm.move_line(moved + [0, 0, params.approach_distance], rotation)
        arm.wait(params.settle_after_place)


def _turn_onto(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """The least rotation that takes the unit vector `start` to the unit vector `end`
    (less than a right angle apart)."""
    axis = np.cross(start, end)
    sine, cosine = np.linalg.norm(axis), float(start @ end)
    if sine < 1e-12:
        return np.eye(3)
    axis /= sine
    cross = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                      [-axis[1], axis[0], 0.0]])
    return np.eye(3) + sine * cross + (1.0 - cosine) * cross @ cross
