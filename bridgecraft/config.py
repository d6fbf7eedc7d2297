"""Configuration dataclasses shared by every layer: one place for every number.

`SceneConfig` holds the geometry and physics of the teleport simulator, `TaskConfig` the MDP
(gap sampling, horizon, reward, action discretisation). Lengths are metres, angles degrees
in the public API and radians inside the simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Literal

import numpy as np

JointKind = Literal["planar", "free"]
GRID_DECIMALS = 9  # grid values are rounded so that 0 is 0.0, not 5.6e-17

# Blocks of several lengths (issue 49, beyond the paper). A length must be longer than the
# blocks' 5 cm thickness and depth by at least one step, so that a block lying and one
# standing differ, and at most 0.30 m, a cliff's width and 2.5 block lengths, the hard-case
# threshold: a longer block would lie across more than a cliff's top and span a hard gap
# alone. Lengths are whole centimetres: then half a length is a whole number of the 5 mm y
# grid's steps, and the ends of decks of any lengths laid end to end, with the pillars under
# their joints, all fall on the grid.
BLOCK_LENGTH_RANGE = (0.06, 0.30)  # metres, both included
BLOCK_LENGTH_STEP = 0.01  # metres
MIXED_LENGTHS = (0.08, 0.12, 0.16)  # the set `mixed` draws every block's length from
MAX_BLOCKS = 64


@dataclass(frozen=True)
class SceneConfig:
    """Geometry and physics of the bridge scene.

    Blocks are cuboids of `block_depth` (x) by `block_length` (y) by `block_thickness` (z) at
    angle 0: lying flat with their long side across the valley. At +-90 degrees about x they
    stand upright, `block_length` tall, as a pillar.

    `block_length` is also the task's unit of length, l: gaps are measured in it
    (`TaskConfig`) and the cliff is one l tall. `block_lengths` (ours, beyond the paper) gives
    each block its own length instead, from BLOCK_LENGTH_RANGE in BLOCK_LENGTH_STEP steps;
    l and the cliff stay as they are, so only a block l long stands flush with the cliff top.
    """

    block_length: float = 0.12
    block_thickness: float = 0.05
    block_depth: float = 0.05
    num_blocks: int = 7
    # The length of each block, num_blocks of them; None: every block is block_length long.
    block_lengths: tuple[float, ...] | None = None
    cliff_height: float | None = None  # None -> block_length: a pillar is flush with the cliff top
    cliff_width: float = 0.30  # y extent of each cliff
    friction: float = 0.5
    friction_noise: float = 0.0  # per-block friction uniform in friction +- noise, drawn from seed
    density: float = 600.0  # kg/m^3, pine-like wood

    # Degrees of freedom of a block. "planar" (slide y, slide z, hinge x) keeps every block in
    # the instruction plane; "free" gives each block a 6-DoF free joint. See docs/PHYSICS.md.
    joint: JointKind = "planar"

    # Integration and contact, chosen by measurement (docs/PHYSICS.md).
    timestep: float = 0.008
    solver_iterations: int = 50
    # Elliptic friction cones: on random drops the pyramidal cone left 0.4 % of settles
    # creeping at the stillness thresholds until the step cap; elliptic left none and is
    # faster (docs/PHYSICS.md).
    cone: Literal["elliptic", "pyramidal"] = "elliptic"
    contact_timeconst: float = 0.02  # solref[0]; must stay >= 2 * timestep
    contact_dampratio: float = 1.0  # solref[1]

    # Settling after a teleport: every block is still when its linear speed is below
    # `still_linear_speed` and its angular speed below `still_angular_speed` at
    # `still_checks` consecutive checks, one check every `check_interval` seconds.
    still_linear_speed: float = 0.005  # m/s
    still_angular_speed: float = 0.05  # rad/s
    still_checks: int = 4
    check_interval: float = 0.016  # s
    max_settle_time: float = 4.0  # s of simulated time; then PlaceResult.cap_hit

    # Teleporting into another body. "lift": the block is raised in steps of `lift_step`
    # until it penetrates nothing by more than `penetration_tolerance`. "resolve": it is left
    # where it was put and the contact solver pushes the bodies apart (measured against
    # "lift" in docs/PHYSICS.md).
    overlap: Literal["lift", "resolve"] = "lift"
    lift_step: float = 0.0025
    penetration_tolerance: float = 0.001

    # Skyline: downward rays evenly spaced from one inner cliff edge to the other, both
    # included, at most `ray_spacing` apart.
    ray_spacing: float = 0.01
    # Abutting decks settle a fraction of a millimetre apart; a ray that falls into such a
    # crack would fail a bridge that any wheel rolls over. Where the centre ray fails, the
    # point takes the lower of two rays crack_width / 2 to either side: narrow cracks are
    # bridged, deck ends are not extended.
    crack_width: float = 0.002
    success_tolerance: float = 0.005  # a ray succeeds at >= cliff_height + thickness - tol

    def __post_init__(self) -> None:
        if self.cliff_height is None:
            object.__setattr__(self, "cliff_height", self.block_length)
        positive = ("block_length", "block_thickness", "block_depth", "cliff_height",
                    "cliff_width", "density", "timestep", "lift_step", "contact_timeconst",
                    "check_interval", "max_settle_time",
                    "ray_spacing", "crack_width")
        for name in positive:
            value = getattr(self, name)
            if not value > 0:
                raise ValueError(f"SceneConfig.{name} must be > 0, got {value}")
        if not 0 <= self.friction_noise < self.friction:
            raise ValueError(f"SceneConfig.friction_noise must be in [0, friction), got "
                             f"{self.friction_noise}")
        if self.block_thickness > self.block_length:
            raise ValueError(
                f"SceneConfig.block_thickness ({self.block_thickness}) must not exceed "
                f"block_length ({self.block_length})")
        if not 1 <= self.num_blocks <= MAX_BLOCKS:
            raise ValueError(f"SceneConfig.num_blocks must be in [1, {MAX_BLOCKS}], got "
                             f"{self.num_blocks}")
        if self.block_lengths is not None:
            object.__setattr__(self, "block_lengths", check_block_lengths(
                self.block_lengths, self.num_blocks, "SceneConfig.block_lengths"))
            if min(self.block_lengths) <= self.block_thickness:  # thicker blocks than 5 cm
                raise ValueError(f"SceneConfig.block_lengths must all exceed block_thickness "
                                 f"({self.block_thickness}), got {min(self.block_lengths)}")
        if self.cone not in ("elliptic", "pyramidal"):
            raise ValueError(f"SceneConfig.cone must be 'elliptic' or 'pyramidal', got "
                             f"{self.cone!r}")
        if self.overlap not in ("lift", "resolve"):
            raise ValueError(f"SceneConfig.overlap must be 'lift' or 'resolve', got "
                             f"{self.overlap!r}")
        if self.joint not in ("planar", "free"):
            raise ValueError(f"SceneConfig.joint must be 'planar' or 'free', got {self.joint!r}")
        if self.contact_timeconst < 2 * self.timestep:
            raise ValueError(
                f"SceneConfig.contact_timeconst ({self.contact_timeconst}) must be >= 2 * timestep "
                f"({2 * self.timestep}); MuJoCo would silently stiffen it")

    @property
    def check_interval_steps(self) -> int:
        return max(1, round(self.check_interval / self.timestep))

    @property
    def max_settle_steps(self) -> int:
        return round(self.max_settle_time / self.timestep)

    @property
    def success_height(self) -> float:
        """Success threshold H: cliff height plus one block thickness, less the tolerance."""
        return self.cliff_height + self.block_thickness - self.success_tolerance

    @property
    def block_mass(self) -> float:
        return self.density * self.block_length * self.block_thickness * self.block_depth

    @property
    def lengths(self) -> tuple[float, ...]:
        """The length of every block, in block order."""
        if self.block_lengths is None:
            return (self.block_length,) * self.num_blocks
        return self.block_lengths

    def length_of(self, block: int) -> float:
        return self.block_length if self.block_lengths is None else self.block_lengths[block]

    @property
    def unit_blocks(self) -> bool:
        """Whether every block is one unit l long, as in the paper (any number of them)."""
        return self.block_lengths is None or all(
            math.isclose(length, self.block_length) for length in self.block_lengths)

    def max_span(self) -> float:
        """Widest gap these blocks could bridge. Blocks all `block_length` long (the paper's):
        pillar-and-deck chains of (num_blocks + 1) // 2 decks laid end to end (see
        bridgecraft.design.oracle). Blocks given their own lengths: all of them laid end to
        end, a bound on any structure: which gaps a mix can bridge is the oracle's to say, and
        a mix drawn for an episode is not refused before anything is tried on it."""
        if self.block_lengths is None:
            return ((self.num_blocks + 1) // 2) * self.block_length
        return math.fsum(self.block_lengths)

    def with_lengths(self, lengths) -> SceneConfig:
        """This scene with one block of each of `lengths` (their count is the blocks')."""
        lengths = tuple(lengths)
        return replace(self, num_blocks=len(lengths), block_lengths=lengths)


@dataclass(frozen=True)
class ActionGrid:
    """Discretisation of one action coordinate: `count` values from `low` in steps of `step`."""

    low: float
    step: float
    count: int

    def __post_init__(self) -> None:
        if self.count < 1 or not self.step > 0:
            raise ValueError(f"ActionGrid needs count >= 1 and step > 0, got {self}")

    @property
    def high(self) -> float:
        return self.low + self.step * (self.count - 1)

    def values(self) -> np.ndarray:
        return np.round(self.low + self.step * np.arange(self.count), GRID_DECIMALS)

    def value(self, index: int) -> float:
        return round(self.low + self.step * int(index), GRID_DECIMALS)

    def index_of(self, value: float) -> int:
        """Bin whose value is nearest to `value`; raises if `value` lies outside the grid."""
        index = round((value - self.low) / self.step)
        if not 0 <= index < self.count or abs(self.value(index) - value) > self.step / 2 + 1e-9:
            raise ValueError(f"value {value} is outside the grid [{self.low}, {self.high}]")
        return index


# The TaskConfig fields that shape training but not the paper's MDP: the reward's weights
# (with our training-only terms), the sealed deck and support margin, the block budget and
# the placement noise. A training run branched from another's snapshot may change them
# (the restored episodes do not depend on them), and every evaluation resets them
# (`paper_mdp`).
REWARD_FIELDS = ("c_cons", "c_succ", "c_flat", "c_mat", "flat_tolerance",
                 "c_level", "level_tolerance", "c_flat_shaped", "flat_shaped_scale")
PLACEMENT_NOISE_FIELDS = ("placement_noise_m", "placement_noise_deg")
TRAINING_ONLY_FIELDS = (*REWARD_FIELDS, "sealed_deck", "support_margin_m",
                        "block_budget_prob", *PLACEMENT_NOISE_FIELDS)


@dataclass(frozen=True)
class TaskConfig:
    """The MDP: gap sampling, horizon, reward and the discrete action grid.

    Defaults are the paper's (appendix table) where it gives them. The action grid is ours:
    5 mm in y and z so that decks laid 24 bins (one block length) apart abut exactly, and
    15 degree steps that contain 0 and +-90 degrees exactly.
    """

    # Gap g between the inner cliff edges, in units of block_length.
    min_gap: float = 0.5
    max_gap: float = 3.5
    hard_gap: float = 2.5  # a hard case has g > hard_gap
    hard_case_prob: float = 0.01  # p, driven by the curriculum at run time
    center_shift: float = 0.05  # the gap's centre is uniform on [-shift, shift] (metres)

    horizon: int = 30  # T
    terminate_on_success: bool = False  # the paper's episodes always run T steps

    # Reward R = c_cons R_cons + c_succ R_succ + c_flat R_flat + c_mat R_mat.
    c_cons: float = 0.05
    c_succ: float = 0.1
    c_flat: float = 1.5
    c_mat: float = 0.1
    flat_tolerance: float = 0.1  # d: tolerated total height variation of the deck (metres)

    # Training-only reward terms of ours (weight 0: the paper's reward), docs/TRAINING.md.
    # R_level: the share of rays that hit a block within level_tolerance of the flat deck's
    # height (cliff top + one thickness). R_cons also counts a ramp above deck height; this
    # rewards the flat deck alone, ray by ray, and before the bridge succeeds.
    c_level: float = 0.0
    level_tolerance: float = 0.01  # metres
    # R_flat_shaped = R_succ * exp(-sum |dh| / flat_shaped_scale): R_flat is 0 beyond d, so a
    # ramp learns nothing from it; this one still pays for every centimetre of flatness.
    c_flat_shaped: float = 0.0
    flat_shaped_scale: float = 0.1  # metres of total height variation per factor e

    # Domain randomisation of the teleport (ours, training only): each placement's target is
    # offset by Gaussian noise of these standard deviations, in y and z and in the angle, so
    # that designs which stand only when blocks land to the millimetre stop paying. The arm
    # misses by 2-5 mm typically, 4-9 mm at worst.
    placement_noise_m: float = 0.0
    placement_noise_deg: float = 0.0

    # A sealed deck (ours, training only): a step succeeds only if rays cast
    # SceneConfig.crack_width apart also pass (`BridgeSim.is_sealed`), which fails every
    # crack in the deck wider than that. The paper's rays, a centimetre apart, pass decks
    # laid with gaps of up to a centimetre between them wherever no ray falls in one; the
    # arm's decks abut.
    sealed_deck: bool = False
    # A supported deck (ours, training only; 0: off): a step succeeds only if every block
    # lying in the valley has its centre of mass this far (m) inside the contacts that hold
    # it up (`design.robustness.support_margins`). The teleport keeps a deck that hangs on a
    # neighbour's end face or balances a millimetre inside an edge; the arm's tips.
    support_margin_m: float = 0.0

    # A training curriculum of ours, not the paper's (0: its MDP): with this probability an
    # episode offers only as many blocks as the oracle's design for its gap needs; the others
    # stay in staging, marked unavailable in the observation. It makes designs that need
    # more blocks fail, so that the policy must search for cheaper ones.
    block_budget_prob: float = 0.0

    # Blocks of several lengths (ours, beyond the paper; None: the scene's blocks, the
    # paper's): each episode draws every block's length uniformly from these, independently.
    # The gaps stay in units of SceneConfig.block_length. `MIXED_LENGTHS` is the set of
    # `--block-sizes mixed`.
    block_length_choices: tuple[float, ...] | None = None

    reset_token: float = -1.0  # fills the 12 configuration entries of a block in reset state

    y_grid: ActionGrid = field(default_factory=lambda: ActionGrid(-0.35, 0.005, 141))
    z_grid: ActionGrid = field(default_factory=lambda: ActionGrid(0.025, 0.005, 61))
    angle_grid: ActionGrid = field(default_factory=lambda: ActionGrid(-90.0, 15.0, 13))

    def __post_init__(self) -> None:
        if not 0 < self.min_gap < self.max_gap:
            raise ValueError(f"TaskConfig needs 0 < min_gap < max_gap, got {self.min_gap}, "
                             f"{self.max_gap}")
        if not self.min_gap <= self.hard_gap < self.max_gap:
            raise ValueError(f"TaskConfig.hard_gap must be in [{self.min_gap}, {self.max_gap}), "
                             f"got {self.hard_gap}")
        check_probability(self.hard_case_prob)
        if self.block_length_choices is not None:
            object.__setattr__(self, "block_length_choices", check_block_lengths(
                self.block_length_choices, name="TaskConfig.block_length_choices"))
        if not 0.0 <= self.block_budget_prob <= 1.0:
            raise ValueError("TaskConfig.block_budget_prob must be in [0, 1], got "
                             f"{self.block_budget_prob}")
        if not isinstance(self.sealed_deck, (bool, np.bool_)):
            raise ValueError(f"TaskConfig.sealed_deck must be true or false, got "
                             f"{self.sealed_deck!r}")
        if self.horizon < 1:
            raise ValueError(f"TaskConfig.horizon must be >= 1, got {self.horizon}")
        if self.center_shift < 0:
            raise ValueError(f"TaskConfig.center_shift must be >= 0, got {self.center_shift}")
        for name, low, high, low_open in _TRAINING_SIGNAL_RANGES:
            value = getattr(self, name)
            if not (is_real(value) and math.isfinite(value)
                    and (value > low if low_open else value >= low) and value <= high):
                valid = (f">= {low}" if high == math.inf
                         else f"in {'(' if low_open else '['}{low}, {high}]")
                raise ValueError(f"TaskConfig.{name} must be a finite number {valid}, "
                                 f"got {value!r}")


# Valid ranges of the training-only signals: (field, low, high, low excluded). The noise
# stops at one block thickness and one angle bin: beyond, a placement error is another task.
_TRAINING_SIGNAL_RANGES = (
    ("c_level", 0.0, math.inf, False),
    ("level_tolerance", 0.0, 0.1, True),
    ("c_flat_shaped", 0.0, math.inf, False),
    ("flat_shaped_scale", 0.0, 1.0, True),
    ("placement_noise_m", 0.0, 0.05, False),
    ("placement_noise_deg", 0.0, 15.0, False),
    ("support_margin_m", 0.0, 0.06, False),  # 6 cm: half a block, as far in as a centre gets
)


def is_real(value) -> bool:
    """A real number, Python's or numpy's; a bool is not one here."""
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, bool))


def check_block_length(length, name: str = "block length") -> float:
    """`length` as a float, if it is a whole number of BLOCK_LENGTH_STEP in BLOCK_LENGTH_RANGE
    (see there why); else one ValueError naming the value and the valid range."""
    low, high = BLOCK_LENGTH_RANGE
    steps = length / BLOCK_LENGTH_STEP if is_real(length) else math.nan
    if not (math.isfinite(steps) and low - 1e-9 <= length <= high + 1e-9
            and abs(steps - round(steps)) < 1e-6):
        raise ValueError(f"{name} must be a multiple of {BLOCK_LENGTH_STEP} m in [{low}, {high}] "
                         f"m (longer than a block is thick, no longer than a cliff is wide; "
                         f"whole centimetres keep deck ends on the 5 mm grid), got {length!r}")
    return round(round(steps) * BLOCK_LENGTH_STEP, GRID_DECIMALS)


def check_block_lengths(lengths, count: int | None = None,
                        name: str = "block lengths") -> tuple[float, ...]:
    """`lengths` as a tuple of valid lengths (`check_block_length`), `count` of them if given."""
    if isinstance(lengths, (str, bytes)) or not hasattr(lengths, "__len__"):
        raise ValueError(f"{name} must be a sequence of lengths in metres, got {lengths!r}")
    if count is not None and len(lengths) != count:
        raise ValueError(f"{name} must give one length per block: {count}, got "
                         f"{len(lengths)} ({list(lengths)})")
    if not lengths:
        raise ValueError(f"{name} must not be empty")
    return tuple(check_block_length(length, name) for length in lengths)


def check_probability(p: float) -> float:
    if not (is_real(p) and 0.0 <= p <= 1.0):
        raise ValueError(f"hard-case probability must be in [0, 1], got {p!r}")
    return float(p)


def override(config, **changes):
    """`dataclasses.replace` that names the unknown field instead of a TypeError traceback."""
    known = {f.name for f in fields(config)}
    unknown = sorted(set(changes) - known)
    if unknown:
        raise ValueError(f"unknown {type(config).__name__} field(s) {unknown}; "
                         f"valid: {sorted(known)}")
    return replace(config, **changes)


def paper_mdp(task: TaskConfig) -> TaskConfig:
    """`task` as the paper's MDP: TaskConfig's defaults of TRAINING_ONLY_FIELDS (its reward
    weights, no block budget), what every evaluation judges a policy by."""
    paper = TaskConfig()
    return replace(task, **{name: getattr(paper, name) for name in TRAINING_ONLY_FIELDS})
