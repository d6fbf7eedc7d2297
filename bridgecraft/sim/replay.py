"""Replay a list of instructions in the teleport simulator, on one compiled model per scene.

Every check that asks "what does this blueprint do in the design simulator?" (the standing
structure, its building order, the corner holds, the placement-error check) is a replay:
a sim with fresh cliffs, then `place` for each instruction. Compiling the MuJoCo model is the
costly part of making a sim, so replays reuse one sim per SceneConfig, reset to exactly the
state a new `BridgeSim(scene, gap, center)` starts in (tests/test_replay.py holds reused and
fresh replays to the same poses, bit for bit).

Instructions are duck-typed: anything with .block, .y, .z and .angle (degrees), such as
`bridgecraft.blueprint.Instruction`, so the simulator does not depend on the design layer.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Protocol

from bridgecraft.config import SceneConfig
from bridgecraft.sim.physics import BridgeSim, PlaceResult

FRESH_SEED = 0  # the seed a BridgeSim made without one starts from
SHARED_SCENES = 4  # scenes whose compiled sim is kept; callers use one or two

# (dy in m, dz in m, dangle in degrees) added to an instruction's pose
Offset = tuple[float, float, float]
NO_OFFSET: Offset = (0.0, 0.0, 0.0)


class InstructionLike(Protocol):
    block: int
    y: float
    z: float
    angle: float


@dataclass(frozen=True)
class Replay:
    """The outcome of `replay`. `sim` is left in the state after the last instruction; with
    the shared sim it is valid only until the next replay of the same scene, so read what
    you need from it first."""

    sim: BridgeSim
    results: list[PlaceResult]  # one per instruction, in order


# A cache rather than a sim threaded through every caller: the checks call each other
# behind public signatures (tolerance -> structure) and each replay starts with a full reset,
# so sharing one sim per scene is safe as long as no two replays of a scene interleave.
@functools.lru_cache(maxsize=SHARED_SCENES)
def _shared_sim(scene: SceneConfig) -> BridgeSim:
    return BridgeSim(scene)


def prepared_sim(scene: SceneConfig, gap: float, center: float = 0.0,
                 sim: BridgeSim | None = None) -> BridgeSim:
    """`sim` (else the scene's shared sim) reset to the state `BridgeSim(scene, gap, center)`
    starts in: cliffs, every block parked in staging, fresh physics data and the friction of
    the default seed."""
    if sim is None:
        sim = _shared_sim(scene)
    elif sim.config != scene:
        raise ValueError("sim was built for a different SceneConfig than the replay's scene")
    sim.reset(gap, center, seed=FRESH_SEED)
    return sim


def replay_steps(instructions: Iterable[InstructionLike], sim: BridgeSim,
                 perturbations: Mapping[int, Offset] | None = None) -> Iterator[PlaceResult]:
    """Place each instruction on `sim` from the state it is in, yielding each `PlaceResult`
    with the sim in the state after that placement (a caller may stop early).

    With `perturbations` (instruction index -> offset), every instruction is placed at its
    pose plus its offset, NO_OFFSET where none is given."""
    for index, instruction in enumerate(instructions):
        if perturbations is None:
            y, z, angle = instruction.y, instruction.z, instruction.angle
        else:
            dy, dz, dangle = perturbations.get(index, NO_OFFSET)
            y, z, angle = instruction.y + dy, instruction.z + dz, instruction.angle + dangle
        yield sim.place(instruction.block, y, z, angle)


def replay(instructions: Iterable[InstructionLike], scene: SceneConfig, gap: float,
           center: float = 0.0, perturbations: Mapping[int, Offset] | None = None,
           sim: BridgeSim | None = None) -> Replay:
    """Every instruction placed in order on fresh cliffs (`prepared_sim`), optionally off
    their poses by `perturbations` (`replay_steps`)."""
    sim = prepared_sim(scene, gap, center, sim)
    return Replay(sim, list(replay_steps(instructions, sim, perturbations)))
