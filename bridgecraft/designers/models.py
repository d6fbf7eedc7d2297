"""Which shipped model designs for which blocks, and the designer a command takes by default.

Today one model is shipped, the paper's (`models/ppg_shared.pt`): trained on 7 blocks of the
task's unit length l, its attention takes any number of them, but its tokens carry no
block sizes, so it designs for blocks all l long only. Blocks of several lengths have no
shipped model yet (issue 49, part 3): their default designer is the oracle. A policy is
refused for them in one line unless `--checkpoint` is a model whose tokens carry lengths
(trained with `TaskConfig.block_length_choices`). A shipped model that sees sizes is added
to SHIPPED_MODELS.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from bridgecraft.config import SceneConfig
from bridgecraft.shipped import DEFAULT_MODEL


@dataclass(frozen=True)
class ShippedModel:
    file: str  # in the package's models (`bridgecraft.shipped.shipped_model_path`)
    blocks: str  # the blocks it designs for, in words
    fits: Callable[[SceneConfig], bool]


SHIPPED_MODELS = (
    ShippedModel(DEFAULT_MODEL, "any number of blocks, all of the unit length",
                 lambda scene: scene.unit_blocks),
)
NO_MIXED_MODEL = ("no shipped model handles blocks of several lengths yet (the paper's model "
                  "sees no block sizes)")


def fitting_model(scene: SceneConfig) -> ShippedModel | None:
    """The first shipped model that designs for `scene`'s blocks, or None."""
    return next((model for model in SHIPPED_MODELS if model.fits(scene)), None)


def default_designer(scene: SceneConfig) -> str:
    """"policy" (the shipped model that fits) where one fits the blocks, else "oracle"."""
    return "policy" if fitting_model(scene) is not None else "oracle"


def check_policy_fits(unit_blocks: bool, checkpoint=None, hint: str = "") -> None:
    """ValueError, one line, where a policy cannot design for the blocks (`unit_blocks`:
    whether they are all of the unit length, `SceneConfig.unit_blocks`): no shipped model
    fits them, or (`checkpoint` given) it is a model of the paper's tokens, which carry no
    sizes, while the blocks' lengths differ. `hint`, where given, ends the line ("; " and
    what to do instead)."""
    if unit_blocks:
        return
    end = f"; {hint}" if hint else ""
    if checkpoint is None:
        raise ValueError(NO_MIXED_MODEL + end)
    from bridgecraft.agents.checkpoint import file_sees_sizes  # torch: only for a checkpoint

    if file_sees_sizes(checkpoint):
        return
    raise ValueError(f"--checkpoint {checkpoint}: its policy sees no block sizes, so it cannot "
                     f"design for blocks of several lengths{end}")
