"""A blueprint: the plain-data interface between designing and constructing.

An instruction moves one block to (y, z) in the plane through the middle of the cliffs,
rotated `angle` degrees about x. A blueprint is a list of instructions, JSON-serialisable.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

# An instruction is a deck or a pillar only when its angle is exactly on 0 or +-90 degrees
# (designs snap settled angles onto the grid); this absorbs only float rounding.
KIND_TOLERANCE = 1e-9  # on the sine or cosine of the angle

Kind = Literal["deck", "pillar", "leaning"]


def kind_of(angle: float) -> Kind:
    """What a block at `angle` degrees about x is: a deck (lying across the valley), a pillar
    (upright) or leaning (anything between)."""
    radians = math.radians(angle)
    if math.isclose(math.sin(radians), 0.0, abs_tol=KIND_TOLERANCE):
        return "deck"
    if math.isclose(math.cos(radians), 0.0, abs_tol=KIND_TOLERANCE):
        return "pillar"
    return "leaning"


@dataclass(frozen=True)
class Instruction:
    block: int
    y: float
    z: float
    angle: float  # degrees about x: 0 lies flat across the valley, +-90 stands upright

    @property
    def kind(self) -> Kind:
        """"deck", "pillar" or "leaning" (`kind_of`)."""
        return kind_of(self.angle)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, item: dict) -> Instruction:
        try:
            return cls(int(item["block"]), float(item["y"]), float(item["z"]),
                       float(item["angle"]))
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f"an instruction needs numeric block, y, z and angle, got {item!r}"
                             ) from error


def save_blueprint(path: str | Path, instructions: list[Instruction]) -> None:
    Path(path).write_text(json.dumps([i.to_dict() for i in instructions], indent=2) + "\n")


def load_blueprint(path: str | Path) -> list[Instruction]:
    try:
        items = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"cannot read blueprint {path}: {error}") from error
    if not isinstance(items, list):
        raise ValueError(f"blueprint {path} must hold a JSON list of instructions")
    return [Instruction.from_dict(item) for item in items]


def check_blocks(instructions: list[Instruction], num_blocks: int) -> None:
    """ValueError naming the first instruction whose block does not exist."""
    for instruction in instructions:
        if not 0 <= instruction.block < num_blocks:
            raise ValueError(f"blueprint instruction {instruction} names block "
                             f"{instruction.block}; valid blocks are 0..{num_blocks - 1}")
