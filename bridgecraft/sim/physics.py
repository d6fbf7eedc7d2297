"""The teleport simulator: put one block at (y, z, angle), then run physics until all is still.

Semantics, in the order `BridgeSim.place` applies them:

1. *Reset action.* A target whose footprint (the block's extent in y) does not overlap the
   valley sends the block back to staging.
2. *Teleport.* Otherwise the block is put at the target with zero velocity. If it would
   penetrate another body (a block, a cliff, the floor) by more than
   `SceneConfig.penetration_tolerance`, it is lifted straight up in `lift_step` increments to
   the first height where it does not: a block is never created inside another, so contact
   forces stay bounded and the scene never blows up. `PlaceResult.lifted` reports the lift.
   (`SceneConfig.overlap = "resolve"` skips the lift, for comparison; docs/PHYSICS.md.)
3. *Settle.* Physics runs until every block in the valley is still (linear and angular speed
   below thresholds at several consecutive checks) or the step cap is reached.
4. *Reset rule.* A block whose footprint no longer overlaps the valley returns to staging;
   if that removed support from others, settling runs again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from bridgecraft.config import SceneConfig, is_real
from bridgecraft.sim import scene as scene_lib
from bridgecraft.sim.skyline import Skyline, total_variation

MAX_RESET_ROUNDS = 4  # settle -> reset-rule rounds; each round can only remove blocks
DEFAULT_GAP = 0.30  # m: a new sim's cliffs where no gap is given


@dataclass(frozen=True)
class PlaceResult:
    """What one instruction did."""

    settle_steps: int  # physics steps run after the teleport, over all rounds
    cap_hit: bool  # settling stopped at max_settle_steps with something still moving
    lifted: float  # metres the block was raised above its target to clear other bodies
    reset_action: bool  # the target was outside the valley
    reset_blocks: tuple[int, ...]  # blocks sent back to staging by the reset rule
    # Highest upward block speed (m/s) seen at the settle checks. Falling and landing never
    # make it large; a block pushed out of an overlap does: it measures teleport safety.
    peak_rise_speed: float = 0.0


class BridgeSim:
    """Two cliffs `gap` apart around y = `center`, N blocks in staging.

    Angles in this API are degrees about the x axis; 0 lies flat across the valley, +-90
    stands upright. `seed` drives the only random element, per-block friction noise
    (`SceneConfig.friction_noise`, off by default).
    """

    def __init__(self, scene: SceneConfig | None = None, gap: float | None = None,
                 center: float = 0.0, seed: int = 0):
        self.config = scene if scene is not None else SceneConfig()
        self.model, self.ids = scene_lib.build_model(self.config)
        self.data = mujoco.MjData(self.model)
        # Per block (their lengths may differ): half extents (depth, length, thickness) and
        # the radius of the sphere that bounds the block.
        self._block_half = [np.array([self.config.block_depth, length,
                                      self.config.block_thickness]) / 2
                            for length in self.config.lengths]
        self._bound_radius = [float(np.linalg.norm(half)) for half in self._block_half]
        self._staging = [scene_lib.staging_pose(self.config, block)
                         for block in range(self.config.num_blocks)]
        self._lin_idx, self._ang_idx = self._velocity_indices()
        self._dof_starts = self.ids.dof_adr.tolist()
        # Without a gap, 0.30 m, or the widest these blocks span where that is less: a sim
        # made before its first case (an env's, a replay's) must not refuse its blocks.
        self.reset(min(DEFAULT_GAP, self.config.max_span()) if gap is None else gap, center,
                   seed)

    # ------------------------------------------------------------------ episode
    def reset(self, gap: float | None = None, center: float | None = None,
              seed: int | None = None) -> None:
        """New cliffs (keeps the old ones where None) and every block back in staging."""
        gap = self.gap if gap is None else gap
        center = self.center if center is None else center
        self.gap, self.center = check_gap(self.config, gap), check_center(center)
        if seed is not None:
            self.seed = seed
            self._randomise_friction(np.random.default_rng(seed))
        scene_lib.place_cliffs(self.model, self.ids, self.config, self.gap, self.center)
        mujoco.mj_resetData(self.model, self.data)
        self.active = np.zeros(self.config.num_blocks, dtype=bool)
        for block in range(self.config.num_blocks):
            self._park(block)
        self.skyline_caster = Skyline(self.model, self.config, self.ids.block_geoms,
                                      self.gap, self.center)
        self._sealed_caster: Skyline | None = None  # made for the first `sealed_caster` call
        mujoco.mj_kinematics(self.model, self.data)

    @property
    def valley(self) -> tuple[float, float]:
        """y of the left and right inner cliff edges."""
        return self.center - self.gap / 2, self.center + self.gap / 2

    # ------------------------------------------------------------------ the instruction
    def place(self, block: int, y: float, z: float, angle: float) -> PlaceResult:
        """Teleport `block` to (y, z) at `angle` degrees about x, then settle."""
        self._check_block(block)
        for name, value in (("y", y), ("z", z), ("angle", angle)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value}")
        angle_rad = math.radians(angle)
        was_active = bool(self.active[block])
        if not self._overlaps_valley(y, self._footprint_half(block, angle_rad)):
            if not was_active:  # already in staging: nothing moves
                return PlaceResult(0, False, 0.0, True, ())
            self._park(block)
            steps, cap_hit, reset_blocks, peak = self._settle_and_apply_reset_rule()
            return PlaceResult(steps, cap_hit, 0.0, True, (block, *reset_blocks), peak)
        self._release(block)
        if self.config.overlap == "lift":
            lifted = self._teleport_clear(block, y, z, angle_rad)
        else:
            lifted = 0.0
            self._set_pose(block, y, z, angle_rad)
        steps, cap_hit, reset_blocks, peak = self._settle_and_apply_reset_rule()
        return PlaceResult(steps, cap_hit, lifted, False, reset_blocks, peak)

    def wait(self, seconds: float) -> PlaceResult:
        """Run physics for `seconds` whether or not things are still, then apply the reset
        rule. Tests use it to show that what `place` called still stays still."""
        steps = round(seconds / self.config.timestep)
        mujoco.mj_step(self.model, self.data, nstep=steps)
        leaving = self._reset_blocks_outside_valley()
        mujoco.mj_kinematics(self.model, self.data)
        return PlaceResult(steps, False, 0.0, False, tuple(leaving))

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict:
        """Everything needed to continue bit-exactly (plain Python types, JSON-safe)."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        return {"gap": self.gap, "center": self.center, "active": self.active.tolist(),
                "friction": self.model.geom_friction[self.ids.block_geoms, 0].tolist(),
                "physics": state.tolist()}

    def set_state(self, state: dict) -> None:
        self.reset(state["gap"], state["center"])
        self.model.geom_friction[self.ids.block_geoms, 0] = state["friction"]
        for block, active in enumerate(state["active"]):
            if active:
                self._release(block)
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        mujoco.mj_setState(self.model, self.data, np.asarray(state["physics"]), spec)
        mujoco.mj_kinematics(self.model, self.data)

    # ------------------------------------------------------------------ observation
    def block_poses(self) -> np.ndarray:
        """(N, 7): position xyz and orientation quaternion wxyz of every block."""
        bodies = self.ids.block_bodies
        return np.concatenate([self.data.xpos[bodies], self.data.xquat[bodies]], axis=1)

    def block_velocities(self) -> np.ndarray:
        """(N, 6): linear and angular velocity in the world frame."""
        qvel = self.data.qvel
        linear = qvel[self._lin_idx]
        angular = qvel[self._ang_idx]
        if self.config.joint == "planar":
            zeros = np.zeros(self.config.num_blocks)
            linear = np.stack([zeros, linear[:, 0], linear[:, 1]], axis=1)
            angular = np.stack([angular[:, 0], zeros, zeros], axis=1)
        else:  # free joint: angular velocity is in the body frame
            rot = self.data.xmat[self.ids.block_bodies].reshape(-1, 3, 3)
            angular = np.einsum("nij,nj->ni", rot, angular)
        return np.concatenate([linear, angular], axis=1)

    def cliff_positions(self) -> np.ndarray:
        """(2, 3): centre of the left and right cliff."""
        return self.model.geom_pos[list(self.ids.cliff_geoms)].copy()

    def skyline(self) -> np.ndarray:
        """Height of the first surface under each ray sample point over the gap."""
        return self.skyline_caster.cast(self.data)[0]

    def coverage(self) -> np.ndarray:
        """Per ray: does it hit a block at or above the success height?"""
        return self.skyline_caster.covered(*self.skyline_caster.cast(self.data))

    def is_success(self) -> bool:
        """Every ray over the gap hits a block at >= cliff_height + thickness - tolerance."""
        return bool(self.coverage().all())

    @property
    def sealed_caster(self) -> Skyline:
        """The skyline's rays cast `crack_width` apart instead of `ray_spacing`. The paper's
        rays, a centimetre apart, pass a deck with cracks of up to a centimetre wherever no
        ray falls into one; these find every crack wider than `crack_width`."""
        if self._sealed_caster is None:
            dense = replace(self.config, ray_spacing=min(self.config.ray_spacing,
                                                         self.config.crack_width))
            self._sealed_caster = Skyline(self.model, dense, self.ids.block_geoms,
                                          self.gap, self.center)
        return self._sealed_caster

    def is_sealed(self) -> bool:
        """The ray test with `sealed_caster`'s rays. A crack wider than `crack_width` always
        fails it, one narrower than half of it never does (a ray in it takes the decks on
        either side); between, it depends on where the rays fall, as with the paper's rays.
        The arm's decks abut: it pushes cracks over 1.2 mm shut (docs/ROBOT.md)."""
        caster = self.sealed_caster
        return bool(caster.covered(*caster.cast(self.data)).all())

    def roughness(self) -> float:
        """Total height variation of the skyline (the paper's flatness penalty)."""
        return total_variation(self.skyline())

    # ------------------------------------------------------------------ internals
    def _velocity_indices(self) -> tuple[np.ndarray, np.ndarray]:
        dof = self.ids.dof_adr[:, None]
        if self.config.joint == "planar":  # dofs: slide y, slide z, hinge x
            return dof + np.arange(2), dof + np.arange(2, 3)
        return dof + np.arange(3), dof + np.arange(3, 6)

    def _check_block(self, block: int) -> None:
        if not (isinstance(block, (int, np.integer)) and 0 <= block < self.config.num_blocks):
            raise ValueError(
                f"block must be an integer in [0, {self.config.num_blocks - 1}], got {block!r}")

    def _randomise_friction(self, rng: np.random.Generator) -> None:
        noise = self.config.friction_noise
        friction = self.config.friction + rng.uniform(-noise, noise, self.config.num_blocks)
        self.model.geom_friction[self.ids.block_geoms, 0] = friction

    def _set_pose(self, block: int, y: float, z: float, angle_rad: float) -> None:
        adr, dof = self.ids.qpos_adr[block], self.ids.dof_adr[block]
        if self.config.joint == "planar":
            self.data.qpos[adr:adr + 3] = (y, z, angle_rad)
            self.data.qvel[dof:dof + 3] = 0.0
        else:
            half = angle_rad / 2
            self.data.qpos[adr:adr + 7] = (0.0, y, z, math.cos(half), math.sin(half), 0.0, 0.0)
            self.data.qvel[dof:dof + 6] = 0.0

    def _park(self, block: int) -> None:
        self.active[block] = False
        scene_lib.set_parked(self.model, self.ids, block, parked=True)
        self._set_pose(block, *self._staging[block], 0.0)

    def _release(self, block: int) -> None:
        self.active[block] = True
        scene_lib.set_parked(self.model, self.ids, block, parked=False)

    def _footprint_half(self, block: int, angle_rad: float) -> float:
        """Half extent in y of the block lying in the instruction plane at this angle."""
        half = self._block_half[block]
        return abs(math.cos(angle_rad)) * half[1] + abs(math.sin(angle_rad)) * half[2]

    def _overlaps_valley(self, y: float, half_extent: float) -> bool:
        left, right = self.valley
        return y - half_extent < right and y + half_extent > left

    def _obstacle_geoms(self, block: int) -> list[int]:
        others = [int(g) for i, g in enumerate(self.ids.block_geoms)
                  if self.active[i] and i != block]
        return [self.ids.floor_geom, *self.ids.cliff_geoms, *others]

    def _penetrates(self, geom: int, radius: float, obstacles: list[int]) -> bool:
        """Whether `geom` (bounded by a sphere of `radius`) penetrates one of `obstacles`."""
        mujoco.mj_kinematics(self.model, self.data)
        tolerance = self.config.penetration_tolerance
        # Python floats: numpy's per-call overhead made this rejection cost more than the
        # distance queries it saves (lifting runs it once per lift_step).
        centres, bounds = self.data.geom_xpos.tolist(), self.model.geom_rbound.tolist()
        x, y, z = centres[geom]
        for other in obstacles:
            if other != self.ids.floor_geom:  # cheap bounding-sphere rejection
                reach = radius + bounds[other]
                dx, dy, dz = centres[other][0] - x, centres[other][1] - y, centres[other][2] - z
                if dx * dx + dy * dy + dz * dz > reach * reach:
                    continue
            if mujoco.mj_geomDistance(self.model, self.data, geom, other, 0.0, None) < -tolerance:
                return True
        return False

    def _teleport_clear(self, block: int, y: float, z: float, angle_rad: float) -> float:
        """Teleport, lifting until nothing is penetrated; returns the lift in metres."""
        geom = int(self.ids.block_geoms[block])
        obstacles = self._obstacle_geoms(block)
        # Above the cliffs and every other block the lifted block is certainly free.
        others = self.ids.block_geoms[self.active & (np.arange(len(self.active)) != block)]
        block_tops = self.data.geom_xpos[others, 2] + self.model.geom_rbound[others]
        highest = float(np.max(block_tops, initial=self.config.cliff_height))
        radius = self._bound_radius[block]
        ceiling = max(z, highest + radius)
        lift = 0.0
        self._set_pose(block, y, z, angle_rad)
        while z + lift < ceiling and self._penetrates(geom, radius, obstacles):
            lift += self.config.lift_step
            self._set_pose(block, y, z + lift, angle_rad)
        return lift

    def _speeds(self) -> tuple[float, float, float]:
        """Highest linear, angular and upward speed over the blocks in the valley.

        Settling calls this at every check, one per two physics steps by default, so it works
        on Python floats: on 7 blocks numpy's per-call overhead cost more than half as much as
        the physics (docs/BENCHMARKS.md). The maxima are taken over squared speeds and then
        rooted; the square root is monotonic, so the figures are exactly the maxima of the
        blocks' velocity norms (a test holds them to it).
        A NaN anywhere in the valley reads as moving, so a diverged scene still runs to the
        step cap, where `_settle` raises."""
        active_blocks = self.active.tolist()
        if not any(active_blocks):
            return 0.0, 0.0, 0.0
        qvel = self.data.qvel.tolist()
        linear2 = angular2 = 0.0
        rise = -math.inf
        diverged = 0.0  # sums every squared speed: NaN exactly when one of them is
        planar = self.config.joint == "planar"
        for dof, active in zip(self._dof_starts, active_blocks):
            if not active:
                continue
            if planar:  # dofs: slide y, slide z, hinge x
                vy, up, wx = qvel[dof:dof + 3]
                lin, ang = vy * vy + up * up, wx * wx
            else:  # free joint dofs: linear xyz, angular xyz
                vx, vy, up, wx, wy, wz = qvel[dof:dof + 6]
                lin, ang = vx * vx + vy * vy + up * up, wx * wx + wy * wy + wz * wz
            if lin > linear2:
                linear2 = lin
            if ang > angular2:
                angular2 = ang
            if up > rise:
                rise = up
            diverged += lin + ang
        if math.isnan(diverged):
            return math.nan, math.nan, math.nan
        return math.sqrt(linear2), math.sqrt(angular2), rise

    def _settle(self, step_budget: int) -> tuple[int, bool, float]:
        """Step until still at `still_checks` consecutive checks.

        Returns (steps, cap_hit, peak upward speed seen at the checks)."""
        config = self.config
        interval = config.check_interval_steps
        steps = still_checks = 0
        peak = 0.0
        while steps < step_budget:
            chunk = min(interval, step_budget - steps)
            mujoco.mj_step(self.model, self.data, nstep=chunk)
            steps += chunk
            linear, angular, rise = self._speeds()
            peak = max(peak, rise)
            still = linear < config.still_linear_speed and angular < config.still_angular_speed
            still_checks = still_checks + 1 if still else 0
            if still_checks >= config.still_checks:
                return steps, False, peak
        if not np.isfinite(self.data.qpos).all():
            raise FloatingPointError("simulation diverged (non-finite state); please report")
        return steps, True, peak

    def _settle_and_apply_reset_rule(self) -> tuple[int, bool, tuple[int, ...], float]:
        total_steps, cap_hit, reset_blocks, peak = 0, False, [], 0.0
        for _ in range(MAX_RESET_ROUNDS):
            steps, cap_hit, round_peak = self._settle(self.config.max_settle_steps - total_steps)
            total_steps += steps
            peak = max(peak, round_peak)
            leaving = self._reset_blocks_outside_valley()
            reset_blocks.extend(leaving)
            if not leaving or not self.active.any() or total_steps >= self.config.max_settle_steps:
                break
        mujoco.mj_kinematics(self.model, self.data)
        return total_steps, cap_hit, tuple(reset_blocks), peak

    def _reset_blocks_outside_valley(self) -> list[int]:
        """The reset rule: park every block whose footprint left the valley; returns them."""
        mujoco.mj_kinematics(self.model, self.data)
        leaving = []
        for block in np.flatnonzero(self.active):
            geom = self.ids.block_geoms[block]
            rot = self.data.geom_xmat[geom].reshape(3, 3)
            half_y = float(np.abs(rot[1]) @ self._block_half[block])
            if not self._overlaps_valley(float(self.data.geom_xpos[geom, 1]), half_y):
                leaving.append(int(block))
        for block in leaving:
            self._park(block)
        return leaving


def check_gap(config: SceneConfig, gap: float) -> float:
    """A gap must be positive and no wider than the blocks can span."""
    max_span = config.max_span()
    if not (is_real(gap) and 0 < gap <= max_span):
        raise ValueError(f"gap must be in (0, {max_span:.3f}] m for {config.num_blocks} blocks "
                         f"of {describe_lengths(config)}, got {gap}")
    return float(gap)


def describe_lengths(config: SceneConfig) -> str:
    """The blocks' lengths in words: "length 0.12 m" for one length, else how many of each,
    e.g. "lengths 3 x 0.08, 4 x 0.16 m"."""
    lengths = config.lengths
    if len(set(lengths)) == 1:
        return f"length {lengths[0]} m"
    counts = ", ".join(f"{lengths.count(length)} x {length}" for length in sorted(set(lengths)))
    return f"lengths {counts} m"


def check_center(center: float) -> float:
    """The gap's centre may be anywhere on the y axis, but must be a finite number."""
    if not (is_real(center) and math.isfinite(center)):
        raise ValueError(f"center must be a finite number (metres), got {center!r}")
    return float(center)
