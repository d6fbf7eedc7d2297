"""Whether a structure still stands when the arm sets one of its blocks down a little off.

The design simulator teleports every block onto its resting pose. The arm sets a block down
within a few millimetres and a degree or two of it (docs/ROBOT.md). A structure whose blocks
hold each other by millimetres stands in the first and falls in the second: the shipped
policy's cheap designs, a deck whose centre of mass is past its cliff's edge, held by the end
of the deck beside it, or a leaning block wedged between two decks.

The check replays the structure in its building order in the design simulator, once for each
block and each error of PLACEMENT_ERRORS: that block is placed off its pose by the error, the
others where they belong. The structure tolerates the arm's errors when it succeeds (the
ray-cast test) after every one of them, and as designed, and when no block needs a temporary
support in that order (`first_unsupported_block`). One block off at a time, by fixed errors,
keeps the check deterministic and its cost at about len(PLACEMENT_ERRORS) x N replays of N
blocks.

It misses a failure that the design simulator's overlap rule hides: a block set into its
neighbour's place is lifted clear there and may settle on the neighbour, tilted, which the
ray-cast test accepts (the policy's two-deck 0.10 m design, docs/ROBOT.md).

It is a predictor, measured on the shipped policy's designs of the robot benchmark's random
widths, built as designed (`benchmarks/placement_tolerance.py`). On the 39 widths where the
failures were traced it fails 12 of the 14 designs that the arm did not build and 2 of the 25
that it built; on 20 widths first seen after it was written, 9 of 11 and 3 of 9 (before the
temporary-support condition was added, which changes none of these). It does not judge the
oracle's designs: 41 of 59 fail it, and the arm, which pushes shut the cracks between decks,
builds every oracle design of its benchmarks.
"""

from __future__ import annotations

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig
from bridgecraft.design.structure import first_unsupported_block
from bridgecraft.sim.replay import replay

# (along y in m, up in m, turned in degrees) by which one block is set down off its pose:
# either way along the gap, turned either way, and let go from above its resting height.
PLACEMENT_ERRORS = ((0.003, 0.0, 0.0), (-0.003, 0.0, 0.0), (0.0, 0.0, 2.0), (0.0, 0.0, -2.0),
                    (0.0, 0.002, 0.0))


def placement_tolerance(structure: list[Instruction], scene: SceneConfig, gap: float,
                        center: float = 0.0) -> list[float]:
    """For each block of `structure` (in its building order), the share of PLACEMENT_ERRORS
    that, made on that block alone, leave a structure that succeeds."""
    return [sum(_succeeds(structure, scene, gap, center, k, error) for error in PLACEMENT_ERRORS)
            / len(PLACEMENT_ERRORS) for k in range(len(structure))]


def tolerates_placement_errors(structure: list[Instruction], scene: SceneConfig, gap: float,
                               center: float = 0.0) -> bool:
    """Whether `structure` can be built one block at a time without a temporary support (the
    arm has none), and succeeds as designed and after each single-block placement error."""
    return (first_unsupported_block(structure, scene, gap, center) is None
            and _succeeds(structure, scene, gap, center, None, (0.0, 0.0, 0.0))
            and all(_succeeds(structure, scene, gap, center, k, error)  # stops at the first fall
                    for k in range(len(structure)) for error in PLACEMENT_ERRORS))


def _succeeds(structure: list[Instruction], scene: SceneConfig, gap: float, center: float,
              off: int | None, error: tuple[float, float, float]) -> bool:
    """Whether `structure` succeeds with block `off` (None: none) placed off by `error`."""
    # {} rather than None: as designed, the blocks get the same (zero) offsets as when one
    # is off, exactly as this check always placed them.
    perturbations = {} if off is None else {off: error}
    return replay(structure, scene, gap, center, perturbations).sim.is_success()
