"""Which staged block the arm takes for an instruction: one that its camera sees to be as long
as the block the design puts there.

The designed block's length is the scene's (`SceneConfig.lengths[instruction.block]`); the
staged blocks' lengths are measured from the staging camera's boxes (`BlockEstimate.extents`),
never read from the simulator. A seen length is taken for the designed one within a margin
that no other length on offer is within: half the smallest difference between the lengths on
offer, and at most `BuildParams.length_tolerance`. Where every block is of one length, any
staged block is taken, as the arm did before it measured lengths (a block put back askew
after a failed placement may measure long).
"""

from __future__ import annotations

import numpy as np

from bridgecraft.robot.arm import MotionError
from bridgecraft.robot.perception import BlockEstimate


def length_margin(lengths: tuple[float, ...], tolerance: float) -> float:
    """How far a seen length may be off a designed one among blocks of `lengths`: half the
    smallest difference between two different lengths, capped at `tolerance`; unbounded
    where all blocks are of one length (any staged block is one of them, however it lies)."""
    distinct = np.unique(np.round(lengths, 9))
    if len(distinct) < 2:
        return float("inf")
    return min(tolerance, float(np.diff(distinct).min()) / 2)


def seen_length(estimate: BlockEstimate) -> float:
    """The block's length as the staging camera measures it: its top face's long extent."""
    return float(estimate.extents[0])


def take_block(staged: list[BlockEstimate], length: float, margin: float,
               near: np.ndarray) -> BlockEstimate:
    """Of the staged blocks seen within `margin` of `length` long, the one nearest to `near`
    (the hand: short moves); MotionError naming what is seen where none is."""
    if not staged:
        raise MotionError("the camera sees no block in the staging row")
    fitting = [estimate for estimate in staged if abs(seen_length(estimate) - length) < margin]
    if not fitting:
        seen = ", ".join(f"{seen_length(estimate):.3f}" for estimate in staged)
        raise MotionError(f"the camera sees no staged block of {length:.3f} m (within "
                          f"{margin * 1000:.0f} mm) in the staging row; it sees blocks of "
                          f"{seen} m")
    return min(fitting, key=lambda estimate: np.linalg.norm(estimate.center - near))
