"""Statics scenarios with a known answer, used to choose and to test the physics parameters.

Each scenario places blocks on an edge or a support with an overhang a fraction `margin`
of the statics limit: below 1 the structure must stand, above 1 it must fall. The same
scenarios run in the test-suite and in `benchmarks/physics_params.py`, which is how the
defaults in SceneConfig were picked (docs/PHYSICS.md).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from bridgecraft.config import SceneConfig
from bridgecraft.sim.physics import BridgeSim

STAND_MOTION = 0.002  # m: a block that stands moves less than this
FALL_DROP = 0.02  # m: a block that falls ends at least this much lower (or in staging)
WATCH_SECONDS = 2.0


def _cantilever(sim: BridgeSim, margin: float) -> list[tuple[float, float]]:
    """One block lying on the left cliff, overhanging the edge by `margin` x half its length:
    at margin 1 its centre of mass is exactly over the edge."""
    config = sim.config
    left, _ = sim.valley
    limit = config.block_length / 2  # overhang at which the COM is over the edge
    overhang = margin * limit
    target = (left - config.block_length / 2 + overhang,
              config.cliff_height + config.block_thickness / 2)
    sim.place(0, *target, 0.0)
    return [target]


def _two_block_stack(sim: BridgeSim, margin: float) -> list[tuple[float, float]]:
    """The harmonic stack: the top block overhangs the bottom one by 0.45 l and the bottom
    one overhangs the edge by d1; the pair's centre of mass is over the edge at
    2 d1 + 0.45 l = l, so the limit on d1 is 0.275 l."""
    config = sim.config
    left, _ = sim.valley
    length, thick = config.block_length, config.block_thickness
    d1 = margin * 0.275 * length
    bottom_y = left - length / 2 + d1
    base = config.cliff_height + thick / 2
    targets = [(bottom_y, base), (bottom_y + 0.45 * length, base + thick)]
    for block, target in enumerate(targets):
        sim.place(block, *target, 0.0)
    return targets


def _balanced_on_pillar(sim: BridgeSim, margin: float) -> list[tuple[float, float]]:
    """A deck on a pillar in the middle of the valley, its centre of mass offset from the
    pillar axis by `margin` x half the pillar's thickness (the edge of its top face)."""
    config = sim.config
    offset = margin * config.block_thickness / 2
    pillar = (sim.center, config.block_length / 2)
    deck = (sim.center + offset, config.block_length + config.block_thickness / 2)
    sim.place(0, *pillar, 90.0)
    sim.place(1, *deck, 0.0)
    return [pillar, deck]


SCENARIOS: dict[str, tuple[Callable[[BridgeSim, float], list[tuple[float, float]]], float]] = {
    # name: (builder, gap in block lengths)
    "cantilever": (_cantilever, 2.0),
    "two_block_stack": (_two_block_stack, 2.0),
    "balanced_on_pillar": (_balanced_on_pillar, 2.0),
}


def run_scenario(config: SceneConfig, name: str, margin: float) -> bool:
    """Build one scenario at `margin` and return whether every placed block stood."""
    builder, gap_lengths = SCENARIOS[name]
    sim = BridgeSim(config, gap=gap_lengths * config.block_length)
    placed = builder(sim, margin)
    before = np.array([[0.0, y, z] for y, z in placed])
    placed = list(range(len(placed)))
    sim.wait(WATCH_SECONDS)  # a slow topple that the settle called still must show here
    after = sim.block_poses()[placed, :3]
    stood = sim.active[placed].all() and np.abs(after - before).max() < STAND_MOTION
    fell = (~sim.active[placed]).any() or (before[:, 2] - after[:, 2]).max() > FALL_DROP
    if stood == fell:
        raise AssertionError(f"{name} at margin {margin}: neither clearly stood nor fell "
                             f"(moved {np.abs(after - before).max():.4f} m)")
    return bool(stood)
