"""Pictures of the learned strategies: the policy designing bridges of 1, 3, 5 and 7 blocks.

    .venv/bin/python scripts/policy_strategies.py [--checkpoint models/ppg_shared.pt]
        [--lookahead W] [--out docs/images] [--gif-blocks 3 5]

Sweeps gap widths (centred cliffs) from narrow to wide with the deterministic policy and,
for each bridge size, keeps the first width where the policy's bridge stands with exactly
that many blocks and the oracle needs as many (else the first where it stands with that
many). A size it never builds with exactly that many blocks is drawn at the
first width where its bridge stands and the oracle needs that many (the summary gives the
blocks it used); a size found in neither way is reported, not drawn. Writes
`policy_<k>blocks.png` (`lookahead_<k>blocks.png` for `design --lookahead W`'s designer, the
rollout search over the policy's designs), one panel per instruction that changed the scene
(an instruction that moves nothing, such as a reset of a block already in staging, has no
panel), and GIFs of those steps for the sizes in --gif-blocks.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bridgecraft.commands.designing import named_designer
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.design import min_blocks_or_none
from bridgecraft.designers import run_design
from bridgecraft.env.tasks import gap_range
from bridgecraft.shipped import shipped_model_path
from bridgecraft.sim.render import save_video

BRIDGE_SIZES = (1, 3, 5, 7)
SWEEP_STEP = 0.005  # m between the widths tried
# A frame changed when more than CHANGED_SHARE of its pixels differ by more than
# PIXEL_CHANGE (of 255) in some channel from the frame before.
PIXEL_CHANGE, CHANGED_SHARE = 10, 0.0005
COLUMNS = 5


def changing_steps(frames: list[np.ndarray]) -> list[int]:
    """Indices i >= 1 of the frames that differ from frame i - 1 (frame 0: the empty scene)."""
    def changed(a, b):
        moved = np.any(np.abs(a.astype(int) - b.astype(int)) > PIXEL_CHANGE, axis=-1)
        return moved.mean() > CHANGED_SHARE

    return [i for i in range(1, len(frames)) if changed(frames[i], frames[i - 1])]


def count_blocks(count: int | None) -> str:
    if count is None:
        return "none"
    return f"{count} block{'' if count == 1 else 's'}"


def montage(outcome, steps: list[int], path: Path, oracle_blocks: int | None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = -(-len(steps) // COLUMNS)
    figure, axes = plt.subplots(rows, COLUMNS, figsize=(3.2 * COLUMNS, 2.6 * rows),
                                squeeze=False)
    for axis in axes.ravel():
        axis.axis("off")
    for axis, step in zip(axes.ravel(), steps):
        instruction = outcome.instructions[step - 1]
        axis.imshow(outcome.frames[step])
        axis.set_title(f"step {step}: block {instruction.block} to y={instruction.y:+.3f}, "
                       f"z={instruction.z:.3f}, {instruction.angle:+.0f}°", fontsize=7)
    figure.suptitle(f"{outcome.designer}, gap {outcome.width:.3f} m (the oracle's bridge: "
                    f"{count_blocks(oracle_blocks)}): {count_blocks(outcome.blocks_used)}, "
                    f"{len(steps)} of {len(outcome.instructions)} instructions changed the "
                    f"scene", fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=shipped_model_path())
    parser.add_argument("--out", type=Path, default=Path("docs/images"))
    parser.add_argument("--gif-blocks", type=int, nargs="*", default=[3, 5])
    parser.add_argument("--step", type=float, default=SWEEP_STEP, help="m between widths")
    parser.add_argument("--lookahead", type=int, default=0,
                        help="draw `design --lookahead W`'s designs (default 0: the policy's)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    designer = named_designer("policy", args.checkpoint, lookahead=args.lookahead)
    prefix = "lookahead" if args.lookahead else "policy"
    scene, task = SceneConfig(), TaskConfig()
    low, high = gap_range(scene, task)
    # size -> the first standing width: minimal with that many blocks, with that many, or
    # where the oracle needs that many
    minimal, exact, by_oracle, oracle_blocks, tried = {}, {}, {}, {}, 0
    for width in map(float, np.arange(low, high + 1e-9, args.step)):
        outcome = run_design(width, designer)
        tried += 1
        if outcome.success:
            oracle_blocks[width] = min_blocks_or_none(width, 0.0, scene, task)
            if outcome.blocks_used == oracle_blocks[width]:
                minimal.setdefault(outcome.blocks_used, width)
            exact.setdefault(outcome.blocks_used, width)
            by_oracle.setdefault(oracle_blocks[width], width)
    summary = {"widths_tried": tried, "checkpoint": str(args.checkpoint),
               "lookahead": args.lookahead, "sizes": {}}
    for size in BRIDGE_SIZES:
        width = minimal.get(size, exact.get(size, by_oracle.get(size)))
        if width is None:
            summary["sizes"][size] = None
            continue
        outcome = run_design(width, designer, record=True)
        steps = changing_steps(outcome.frames)
        path = args.out / f"{prefix}_{size}blocks.png"
        montage(outcome, steps, path, oracle_blocks[width])
        if size in args.gif_blocks:
            save_video(path.with_suffix(".gif"), [outcome.frames[0]]
                       + [outcome.frames[i] for i in steps], fps=1)
        summary["sizes"][size] = {"width": outcome.width, "blocks_used": outcome.blocks_used,
                                  "oracle_blocks": oracle_blocks[width],
                                  "steps_shown": len(steps), "image": str(path)}
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
