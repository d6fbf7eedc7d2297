"""Which way the hand holds a block: grasps that put it at a target rotation, the moves that
bring it there, and the block's rotation in the hand once the fingers have closed.

The block's own frame has its long side along local x; at design angle 0 it lies across the
valley (along world y), so its design-frame rotation is Rx(angle) @ Rz(90 deg) (`LYING_ACROSS`).
"""

from __future__ import annotations

import itertools

import numpy as np

from bridgecraft.robot.arm import TOP_DOWN, grasp_rotation
from bridgecraft.robot.ik import GRASP_YAW
from bridgecraft.robot.params import BUILD_PARAMS, BuildParams

LYING_ACROSS = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])


def rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def design_rotation(angle_degrees: float) -> np.ndarray:
    """The world rotation of a block that the blueprint turns `angle_degrees` about x."""
    return rotation_x(np.radians(angle_degrees)) @ LYING_ACROSS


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
                     square_section: bool,
                     params: BuildParams = BUILD_PARAMS) -> list[np.ndarray]:
    """Grasp rotations that put the held block at `target_rotation`, best first: approach
    from above, else horizontally from the front (+x side, where the valley is open), never
    from below or along y (into a cliff) unless coming down by at least `steep_approach`. A
    block leaning by 45 degrees is approached square to its upper face: held from the front,
    a finger would lie under it, where it rests on its support."""
    candidates = []
    for symmetry in box_symmetries(square_section):
        grasp = target_rotation @ symmetry @ grasp_in_block
        approach = grasp[:, 2]
        along_y = abs(approach[1]) > 0.5 and -approach[2] < np.sin(params.steep_approach)
        if approach[2] > 0.1 or along_y:
            continue
        candidates.append((-approach[2] * 2 - approach[0], grasp))
    candidates.sort(key=lambda item: -item[0])
    return [grasp for _, grasp in candidates]


def pre_place_moves(approach: np.ndarray, params: BuildParams = BUILD_PARAMS
                    ) -> list[tuple[np.ndarray, float, float]]:
    """(direction, distance, rise): the pre-place pose is `distance` back along `direction`
    from the release pose and `rise` higher. In the order tried: back along the grasp's
    approach axis by each of `place_approaches` (`pre_place_rise` higher), then, for a tilted
    hand, straight above by each of them: backing out along a tilted axis puts the wrist
    further out still, which near a cliff can be out of reach while the release pose is not."""
    moves = [(approach, distance, params.pre_place_rise) for distance in params.place_approaches]
    if params.sideways_cosine < -approach[2] < params.tilted_hand_cosine:
        moves += [(np.array([0.0, 0.0, -1.0]), distance, 0.0)
                  for distance in params.place_approaches]
    return moves


def is_sideways(approach: np.ndarray, params: BuildParams = BUILD_PARAMS) -> bool:
    """Whether a hand approaching along `approach` holds its block from the side."""
    return abs(approach[2]) < params.sideways_cosine


def squared_in_hand(in_hand_rotation: np.ndarray) -> np.ndarray:
    """The held block's rotation in the grasp frame once the fingers have closed: its turn
    about the approach axis is the hand's own GRASP_YAW, not the turn seen before closing."""
    long_axis = in_hand_rotation[:, 0]
    if long_axis[1] < 0:  # the box is symmetric: measure the turn of the axis's y > 0 half
        long_axis = -long_axis
    seen_yaw = np.arctan2(-long_axis[0], long_axis[1])
    return rotation_z(GRASP_YAW - seen_yaw) @ in_hand_rotation


def upright_in_hand(in_hand_rotation: np.ndarray) -> np.ndarray:
    """The rotation in the grasp frame of an upright block held top-down across square
    faces: the closing fingers align its faces with the grasp axes, turned by GRASP_YAW about
    the approach axis (`squared_in_hand` is the same for a block grasped lying)."""
    return rotation_z(GRASP_YAW) @ np.round(in_hand_rotation)


def top_down_across(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two top-down grasps of a block lying with its long side along `axis`, the
    fingers closing across it one way or the other."""
    across = np.cross([0.0, 0.0, 1.0], axis)
    return grasp_rotation(TOP_DOWN, across), grasp_rotation(TOP_DOWN, -across)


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
