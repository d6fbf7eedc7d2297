"""Standing pillars up where the sideways hand does not fit.

A pillar is placed held sideways, approached horizontally from the front. Near a cliff the
fingers would be in the cliff: the pillar is then stood up further in (a stand-in spot) and
slid to its place gripped top-down, or, where no stand-in fits either (a gap about a block
wide has a cliff within a hand's width on both sides), stood up on a cliff top, regrasped
top-down and lowered in from above.
"""

from __future__ import annotations

import contextlib

import numpy as np

from bridgecraft.robot.arm import MotionError
from bridgecraft.robot.context import BuildContext
from bridgecraft.robot.grasps import square_top_down, square_top_down_turns, upright_in_hand
from bridgecraft.robot.moves import Moves
from bridgecraft.robot.perception import top_face_center


class PillarPlacer:
    def __init__(self, context: BuildContext, moves: Moves):
        self.context, self.moves = context, moves
        self.arm, self.params, self.scene = context.arm, context.params, context.scene

    # ------------------------------------------------------------------ stand-ins
    def stand_ins(self, target: np.ndarray) -> list[np.ndarray]:
        """Positions nearer the middle of the gap than `target`, nearest first, where the
        sideways fingers clear the pillars the blueprint has already stood up."""
        params, center = self.params, self.context.center
        toward = 1.0 if center >= target[1] else -1.0
        steps = (np.arange(1, round(params.stand_in_range / params.stand_in_step) + 1)
                 * params.stand_in_step)
        keep_off = self.scene.block_thickness + params.stand_in_clearance
        off_middle = abs(target[1] - center)
        positions = []
        for y in target[1] + toward * steps:
            if abs(y - center) >= off_middle:
                break  # past the middle, it would only near the other cliff
            if all(abs(y - other) >= keep_off for other in self.context.pillars):
                positions.append(np.array([target[0], y, target[2]]))
        return positions

    def stand_in(self, target: np.ndarray, target_rotation: np.ndarray) -> np.ndarray | None:
        """Stand the held pillar up at the first stand-in spot for `target` where it can be
        placed; that spot, or None (still held) where none takes it."""
        for spot in self.stand_ins(target):
            with contextlib.suppress(MotionError):
                self.moves.place(spot, target_rotation)
                return spot
        return None

    def slide_into_place(self, stand_in: np.ndarray, target: np.ndarray, block: int) -> None:
        """Slide the pillar `block` stood up at `stand_in` to `target`, gripped top-down
        `upright_grip_below_top` below its top, seeing where it stands before each slide."""
        params = self.params
        top = target[2] + self.context.length_of(block) / 2
        seen_near = stand_in[:2]
        for attempt in range(params.slide_attempts):
            self.moves.go_home()  # out of the bridge camera's view
            # Its top face's centre, in x too: fingers closing off-centre would tip it over.
            seen = top_face_center(self.context.bridge_camera, self.arm.data, top,
                                   params.top_band, seen_near, radius=self.scene.block_thickness)
            if seen is None:
                raise MotionError(f"the pillar stood up at y = {stand_in[1]:.3f} is not "
                                  f"seen standing there")
            shift = target[:2] - seen
            if np.linalg.norm(shift) < params.slide_tolerance:
                return
            grip = np.array([*seen, top - params.upright_grip_below_top])
            rotation = self.slide_turn(grip, shift, block)
            if rotation is None:
                if attempt == 0:
                    raise MotionError(f"no room for the open hand to slide the pillar "
                                      f"stood up at y = {stand_in[1]:.3f} to y = "
                                      f"{target[1]:.3f}: its fingers would come within "
                                      f"{params.finger_clearance * 1000:.0f} mm of a cliff or "
                                      f"a block")
                return  # left where the last slide put it: the next would hit a cliff
            self.moves.slide(grip, shift, params.slide_lift, rotation)
            seen_near = target[:2]

    def slide_turn(self, grip: np.ndarray, shift: np.ndarray, block: int) -> np.ndarray | None:
        """The top-down hand that slides `block`, gripped at `grip`, by `shift`, turned
        either way about the vertical (the far finger of its pair reaches further one way
        than the other): of those whose open fingers come down at `grip` `finger_clearance`
        clear of the cliffs and the other blocks, the one whose fingers open widest of them
        where the slide ends; None if neither comes down clear. A finger set down on a cliff
        top would hold the hand up, and the servo correction that followed would tip the
        pillar; opening against a cliff face where the slide ends only stops that finger."""
        arm, clearance = self.arm, self.params.finger_clearance
        others = arm.obstacles_besides(block)
        best, best_end = None, -np.inf
        for rotation in square_top_down_turns():
            try:
                at_grip = arm.solve(grip, rotation, check_collisions=False)
                at_end = arm.solve(grip + [shift[0], shift[1], 0.0], rotation, seed=at_grip,
                                   check_collisions=False)
            except MotionError:
                continue
            if arm.finger_clearance(at_grip, others, clearance) < clearance:
                continue
            end_clearance = arm.finger_clearance(at_end, others, clearance)
            if end_clearance > best_end:
                best, best_end = rotation, end_clearance
        return best

    # ------------------------------------------------------------------ from a cliff top
    def carry_upright(self, target: np.ndarray, target_rotation: np.ndarray) -> None:
        """Stand the held block up on top of a cliff (nearer cliff first; spots where an
        earlier attempt left a block are skipped), see its top face from the bridge camera,
        regrasp it top-down (`upright_grip_below_top` down) and lower it into place from
        above. If it cannot be lowered in, it is stood back on the cliff top rather than let
        go near the gap. Not slid afterwards: gripped at its top in a narrow gap, an upright
        block swings."""
        arm, block, params = self.arm, self.arm.held_block, self.params
        length = self.context.length_of(block)
        occupied = self.context.occupied_spots
        errors = []
        for spot in self.cliff_top_spots(target, length):
            try:
                self.moves.place(spot, target_rotation)
                break
            except MotionError as error:
                errors.append(str(error))
        else:
            raise MotionError(f"cannot stand it up on either cliff: {'; '.join(errors)}")
        occupied.append(spot)  # until it is lifted off again
        self.moves.go_home()  # out of the camera's view
        top = spot[2] + length / 2
        seen = top_face_center(self.context.bridge_camera, arm.data, top, params.top_band,
                               spot[:2], radius=self.scene.block_thickness)
        if seen is None:
            raise MotionError(f"the block stood up on the cliff at "
                              f"{np.round(spot[:2], 3).tolist()} is not seen standing there")
        center = np.array([*seen, spot[2]])
        grip = np.array([*seen, top - params.upright_grip_below_top])
        rotation = square_top_down()
        arm.move_to(arm.solve(grip + [0, 0, params.approach_distance], rotation))
        arm.move_line(grip, rotation)
        arm.grip(True)
        # Where the hand is once closed (closing on a block that stands on its support
        # moves the hand, not the block) gives the block's place in the hand.
        hand_position, hand_rotation = arm.grasp_pose()
        in_hand = hand_rotation.T @ (center - hand_position)
        in_hand[0] = 0.0  # closing centres it across the fingers (grasp x)
        arm.hold(block, in_hand, upright_in_hand(hand_rotation.T @ target_rotation))
        arm.move_line(grip + [0, 0, params.approach_distance], rotation)
        occupied.pop()
        try:
            self.moves.place(target, target_rotation)
        except MotionError:
            with contextlib.suppress(MotionError):
                self.moves.place(spot, target_rotation)
                occupied.append(spot)
            raise

    def cliff_top_spots(self, target: np.ndarray, length: float) -> list[np.ndarray]:
        """Upright centres of a block `length` long on the cliff
        tops (`cliff_spot_inset` in from the edge, `cliff_spot_x` towards the arm), the
        cliff nearer to `target` first, leaving out spots a block was left on."""
        z = self.scene.cliff_height + length / 2
        offset = self.context.gap / 2 + self.params.cliff_spot_inset
        center = self.context.center
        ys = [center - offset, center + offset]
        spots = [np.array([self.params.cliff_spot_x, y, z]) for y in ys
                 if not any(np.isclose(used[1], y) for used in self.context.occupied_spots)]
        return sorted(spots, key=lambda spot: abs(spot[1] - target[1]))
