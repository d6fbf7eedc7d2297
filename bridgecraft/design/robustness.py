"""Whether the arm builds a design as designed: the structure still succeeds when each of its
blocks is set down a little off, and the blocks after it are placed as the arm places them.

The design simulator's ray test passes designs that rest on millimetres; the arm sets every
block down a few millimetres and a degree or two off (docs/ROBOT.md). The older check
(`design/tolerance.py`) puts one block off and every later block at its designed pose. That
is not what the arm does, and it fails designs that the arm builds: a deck set down 3 mm
away from its neighbour leaves a crack the rays do not bridge (the arm pushes it shut), and
the next deck, put where it was designed, meets one set down towards it and is lifted onto
it (the arm aims a deck at the neighbour it sees).

Here a structure (one instruction per block, in its building order: `buildable_structure`)
is replayed in the design simulator as the arm builds it (`arm_like_replay`):

- a lying deck at the deck level is aimed so that its ends touch, ABUT_CLEARANCE apart,
  the decks already there that its blueprint joins it to (the arm's `abutted_target`);
- every block is let go at its (aimed) pose plus its placement error, and comes to rest on
  what is there (the teleport lifts it clear of any overlap and physics settles it);
- after a deck is placed, and after the last block, a crack at one of the blueprint's
  joints wider than CRACK_LIMIT is pushed shut (the arm's `close_crack` and
  `close_last_cracks`).

Then it is judged: the ray test, and every lying block's centre of mass SUPPORT_MARGIN inside
the contacts that hold it up (`support_margins`: the planar design simulator keeps a deck
standing that hangs on a neighbour's end face or balances a millimetre inside a cliff's
edge; the arm's decks tip).

`structure_is_robust` is true when the replay passes with no error, and with each error of
PLACEMENT_ERRORS made on each block in turn, the others placed without error (placed as the
arm would, against it). `robust` does the same for a design episode's instructions.
`robust_margin` grades a structure by the largest multiple of the errors it survives. The
check models the arm's errors, not its failures of reach or grasp.

Agreement with the arm's committed builds: `benchmarks/robust_agreement.py`,
docs/robust_agreement.json, docs/ROBOT.md ("Robustness: the margin check").

The few distances of the arm's build it needs are named here and mirror
`bridgecraft/robot/params.py: BuildParams` (the design layer does not import the robot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig
from bridgecraft.design.margins import buildable_structure, corner_holds
from bridgecraft.design.structure import angle_about_x
from bridgecraft.sim import BridgeSim
from bridgecraft.sim.replay import prepared_sim

# Mirrors of the arm's BuildParams (robot/params.py); the why is the arm's.
ABUT_RANGE = 0.012  # m: a deck end this near a new deck's end is its neighbour (abut_range)
ABUT_CLEARANCE = 0.0005  # m the arm leaves between abutting decks (abut_clearance)
CRACK_LIMIT = 0.0012  # m: a wider crack at a joint is pushed shut (crack_limit)
CRACK_MERGE = 0.0012  # m: narrower gaps join two decks into one seen surface (crack_gap_tolerance)
PUSH_ROOM = 0.05  # m beyond a deck's far end that must be free to push it (push_room)
PUSH_TIP_ABOVE_BOTTOM = 0.008  # m from a deck underside up to the fist tip (push_tip_above_bottom)
SEEN_TOP_BAND = 0.004  # m about the deck top height where a top face is seen (top_band)

# A deck balanced nearer its edge than the arm's few millimetres of set-down and push error
# tips: the policy's 0.108 m two-deck design had 1.0 mm and fell; built decks have 8 mm or more.
SUPPORT_MARGIN = 0.005  # m a lying block's centre of mass must be inside what holds it up
SUPPORT_NORMAL = 0.7  # least upward component of a contact normal that holds a block up
# The arm set the policy's 0.396 m leaning block down 1 mm and 1.3 degrees off; holding a
# deck's corner by 2 mm, it slid off when the fingers opened (docs/ROBOT.md).
LEANING_HOLD = 0.002  # m a leaning block resting on a corner must reach past it
DECK_TILT = 3.0  # degrees from lying within which a block's top is a deck top the arm sees
# (along y in m, up in m, turned in degrees) by which one block is set down off its pose:
# either way along the gap, turned either way, and let go from above its resting height.
# The arm's worst error per build is 2-5 mm (docs/robot_builds*.json), along x as well as y;
# on seeds 0-1, +-2 mm passed three designs the arm failed and +-4 mm failed ones it built.
PLACEMENT_ERRORS = ((0.003, 0.0, 0.0), (-0.003, 0.0, 0.0), (0.0, 0.0, 2.0), (0.0, 0.0, -2.0),
                    (0.0, 0.002, 0.0))
MARGIN_SCALES = (0.5, 1.0, 1.5, 2.0, 3.0)  # multiples of PLACEMENT_ERRORS `robust_margin` tries

Error = tuple[float, float, float]
NO_ERROR: Error = (0.0, 0.0, 0.0)


def robust(instructions: list[Instruction], scene: SceneConfig, gap: float,
           center: float = 0.0) -> bool:
    """Whether the arm builds what a design episode's `instructions` leave standing, as
    designed: `structure_is_robust` of their `buildable_structure` (what the arm builds)."""
    structure = buildable_structure(instructions, scene, gap, center)
    return bool(structure) and structure_is_robust(structure, scene, gap, center)


def structure_is_robust(structure: list[Instruction], scene: SceneConfig, gap: float,
                        center: float = 0.0, scale: float = 1.0) -> bool:
    """Whether `structure` (one instruction per block, in building order) succeeds when built
    as the arm builds it (`arm_like_replay`) with no placement error and with each of
    PLACEMENT_ERRORS, times `scale`, made on each block in turn. Stops at the first failure
    (`first_failure`)."""
    return first_failure(structure, scene, gap, center, scale) is None


@dataclass(frozen=True)
class MarginFailure:
    """The first replay of `structure_is_robust` that fails, and which of its tests fails."""

    index: int | None  # the structure's instruction set down off; None: none (no error)
    error: Error
    reason: str  # "ray test", "support" (SUPPORT_MARGIN) or "leaning hold" (LEANING_HOLD)


def first_failure(structure: list[Instruction], scene: SceneConfig, gap: float,
                  center: float = 0.0, scale: float = 1.0) -> MarginFailure | None:
    """Why `structure_is_robust` fails (None: it does not): the first of its replays that
    fails, the one without error first, then each error on each block in turn."""
    replayer = _ArmLikeReplay(structure, scene, gap, center)
    trials = [(None, NO_ERROR)] + [
        (k, tuple(scale * value for value in error))
        for k in range(len(structure)) for error in PLACEMENT_ERRORS]
    for off, error in trials:
        reason = replayer.failure(off, error)
        if reason is not None:
            return MarginFailure(off, error, reason)
    return None


def robust_margin(structure: list[Instruction], scene: SceneConfig, gap: float,
                  center: float = 0.0) -> float:
    """The largest of MARGIN_SCALES at which `structure_is_robust` holds (0.0: not even the
    smallest; the scales are tried in order and the first failure ends the search)."""
    margin = 0.0
    for scale in MARGIN_SCALES:
        if not structure_is_robust(structure, scene, gap, center, scale):
            break
        margin = scale
    return margin


def arm_like_replay(structure: list[Instruction], scene: SceneConfig, gap: float,
                    center: float = 0.0, errors: dict[int, Error] | None = None) -> BridgeSim:
    """The shared sim after `structure` is built as the arm builds it, block k set down off
    by `errors[k]` (see the module's docstring). Valid until the scene's next replay."""
    replayer = _ArmLikeReplay(structure, scene, gap, center)
    return replayer.build(errors or {})


@dataclass(frozen=True)
class _Surface:
    """A stretch of y where deck tops are seen at the deck level, and the decks making it."""

    start: float
    end: float
    blocks: tuple[int, ...]


class _ArmLikeReplay:
    """One structure's arm-like replays on the scene's shared sim. The replay without error
    is kept as a state before each block, so a replay with block k off starts from there."""

    def __init__(self, structure: list[Instruction], scene: SceneConfig, gap: float,
                 center: float):
        self.structure, self.scene, self.gap, self.center = structure, scene, gap, center
        self.half = [length / 2 for length in scene.lengths]  # by block
        self.deck_top = scene.cliff_height + scene.block_thickness
        self.joints = designed_joints(structure, scene)
        self._states: list[dict] | None = None

    # ------------------------------------------------------------------ replays
    def build(self, errors: dict[int, Error]) -> BridgeSim:
        """The whole arm-like replay from fresh cliffs, block k off by `errors[k]`."""
        sim = prepared_sim(self.scene, self.gap, self.center)
        for k in range(len(self.structure)):
            self._place(sim, k, errors.get(k, NO_ERROR))
        self._close_last_cracks(sim)
        return sim

    def failure(self, off: int | None, error: Error) -> str | None:
        """The test (`failed_test`) that the arm-like replay with block `off` off by `error`
        fails (None: it succeeds); `off` None: the replay without error."""
        if self._states is None:
            self._record_states()
        if off is None:
            return self._nominal_failure
        sim = prepared_sim(self.scene, self.gap, self.center)
        sim.set_state(self._states[off])
        self._place(sim, off, error)
        for k in range(off + 1, len(self.structure)):
            self._place(sim, k, NO_ERROR)
        self._close_last_cracks(sim)
        return self.failed_test(sim)

    @staticmethod
    def failed_test(sim: BridgeSim) -> str | None:
        """The first test the replayed state fails (None: none): the ray test, every lying
        block standing with its centre of mass SUPPORT_MARGIN inside what holds it up
        (`support_margins`), every leaning block that rests on a corner reaching
        LEANING_HOLD past it (`leaning_holds`)."""
        if not sim.is_success():
            return "ray test"
        if not all(margin >= SUPPORT_MARGIN for margin in support_margins(sim).values()):
            return "support"
        if not all(hold >= LEANING_HOLD for hold in leaning_holds(sim)):
            return "leaning hold"
        return None

    def _record_states(self) -> None:
        sim = prepared_sim(self.scene, self.gap, self.center)
        self._states = []
        for k in range(len(self.structure)):
            self._states.append(sim.get_state())
            self._place(sim, k, NO_ERROR)
        self._close_last_cracks(sim)
        self._nominal_failure = self.failed_test(sim)

    # ------------------------------------------------------------------ one block
    def _place(self, sim: BridgeSim, k: int, error: Error) -> None:
        """Block k aimed as the arm aims it, let go off by `error`; a deck's crack at a
        designed joint then pushed shut."""
        instruction = self.structure[k]
        dy, dz, dangle = error
        y = instruction.y
        is_deck = self._at_deck_level(instruction.z, instruction.angle)
        if is_deck:
            y, abutted = self._abutted_y(sim, instruction)
            # Aimed to touch a neighbour, the deck comes down against its end face; it cannot
            # be set into it (the teleport would lift it onto the neighbour instead).
            if (dy < 0 and -1 in abutted) or (dy > 0 and 1 in abutted):
                dy = 0.0
        sim.place(instruction.block, y + dy, instruction.z + dz, instruction.angle + dangle)
        if is_deck:
            self._close_crack(sim, instruction)

    def _abutted_y(self, sim: BridgeSim, deck: Instruction) -> tuple[float, set[int]]:
        """The deck's y shifted so that its ends touch the seen deck ends the blueprint
        joins them to (mean of both shifts where both ends have one), and which ends
        (-1 left, +1 right) were aimed at a neighbour."""
        half = self.half[deck.block]
        left_end, right_end = deck.y - half, deck.y + half
        surfaces = self._deck_tops(sim, merge=0.0, skip=deck.block)
        to_left = [s.end + ABUT_CLEARANCE - left_end for s in surfaces
                   if abs(s.end - left_end) < ABUT_RANGE and self._designed_joint(left_end)]
        to_right = [s.start - ABUT_CLEARANCE - right_end for s in surfaces
                    if abs(s.start - right_end) < ABUT_RANGE and self._designed_joint(right_end)]
        if to_left and to_right:
            return deck.y + (to_left[0] + to_right[0]) / 2, {-1, 1}
        if to_left:
            return deck.y + to_left[0], {-1}
        if to_right:
            return deck.y + to_right[0], {1}
        return deck.y, set()

    def _close_crack(self, sim: BridgeSim, deck: Instruction) -> None:
        """The just-placed deck pushed to its neighbour if a crack wider than CRACK_LIMIT
        at a designed joint separates them (left neighbour first, once, as the arm)."""
        own = self._deck_top_of(sim, deck.block)
        if own is None:
            return
        start, end = own
        others = self._deck_tops(sim, merge=0.0, skip=deck.block)
        left = [start - s.end for s in others if 0 < start - s.end < ABUT_RANGE]
        right = [s.start - end for s in others if 0 < s.start - end < ABUT_RANGE]
        if left and left[0] > CRACK_LIMIT and self._designed_joint(start):
            self._shift(sim, (deck.block,), -(left[0] - ABUT_CLEARANCE))
        elif right and right[0] > CRACK_LIMIT and self._designed_joint(end):
            self._shift(sim, (deck.block,), right[0] - ABUT_CLEARANCE)

    def _close_last_cracks(self, sim: BridgeSim) -> None:
        """Cracks at designed joints, CRACK_LIMIT to ABUT_RANGE wide, pushed shut leftmost
        first, re-measured after each: the shorter seen surface beside the crack whose far
        end is free is moved (the arm's `close_last_cracks`)."""
        for _ in range(len(self.structure)):
            surfaces = self._deck_tops(sim, merge=CRACK_MERGE)
            push = None
            for left, right in zip(surfaces, surfaces[1:]):
                width = right.start - left.end
                if not (CRACK_LIMIT < width < ABUT_RANGE
                        and self._designed_joint((left.end + right.start) / 2)):
                    continue
                closing = width - ABUT_CLEARANCE
                sides = sorted([(left.end - left.start, left, closing, left.start, -1.0),
                                (right.end - right.start, right, -closing, right.end, 1.0)],
                               key=lambda side: side[0])
                free = [side for side in sides
                        if self._far_end_free(sim, surfaces, side[1], *side[3:])]
                if free:
                    push = free[0][1:3]
                    break
            if push is None:
                return
            surface, shift = push
            self._shift(sim, surface.blocks, shift)

    def _shift(self, sim: BridgeSim, blocks: tuple[int, ...], shift: float) -> None:
        """Move `blocks` by `shift` along y from where they lie, nearest the move first (a
        push slides them together; the teleport lifts any that would overlap)."""
        poses = sim.block_poses()
        for block in sorted(blocks, key=lambda b: -poses[b, 1] * math.copysign(1.0, shift)):
            pose = sim.block_poses()[block]
            sim.place(block, float(pose[1]) + shift, float(pose[2]), angle_about_x(pose[3:]))

    # ------------------------------------------------------------------ seeing decks
    def _deck_tops(self, sim: BridgeSim, merge: float, skip: int | None = None
                   ) -> list[_Surface]:
        """Seen deck tops at the deck level, left to right, those less than `merge` apart
        joined into one surface (as the camera sees decks that touch)."""
        tops = sorted((interval, block) for block in range(self.scene.num_blocks)
                      if block != skip and (interval := self._deck_top_of(sim, block)))
        surfaces: list[_Surface] = []
        for (start, end), block in tops:
            if surfaces and start - surfaces[-1].end <= merge:
                last = surfaces[-1]
                surfaces[-1] = _Surface(last.start, max(last.end, end), (*last.blocks, block))
            else:
                surfaces.append(_Surface(start, end, (block,)))
        return surfaces

    def _deck_top_of(self, sim: BridgeSim, block: int) -> tuple[float, float] | None:
        """(start, end) in y of the block's top face if it is a deck seen at the deck level."""
        if not sim.active[block]:
            return None
        pose = sim.block_poses()[block]
        angle = angle_about_x(pose[3:])
        if not self._at_deck_level(float(pose[2]), angle):
            return None
        reach = self.half[block] * math.cos(math.radians(angle))
        return float(pose[1]) - reach, float(pose[1]) + reach

    def _at_deck_level(self, z: float, angle: float) -> bool:
        """Lying with its top face where the arm's camera looks for deck tops."""
        return (abs(angle) < DECK_TILT
                and abs(z + self.scene.block_thickness / 2 - self.deck_top) < SEEN_TOP_BAND)

    def _designed_joint(self, y: float) -> bool:
        """Whether the blueprint joins two decks within ABUT_RANGE of y (the arm's
        `designed_joint`; only the deck level is looked at)."""
        return any(abs(joint - y) < ABUT_RANGE for joint in self.joints)

    def _far_end_free(self, sim: BridgeSim, surfaces: list[_Surface], pushed: _Surface,
                      far_end: float, outwards: float) -> bool:
        """No deck top within PUSH_ROOM beyond `far_end`, where the arm's fist comes down,
        and no other block there above the fist's tip (a block leaning on the end face:
        the arm's `far_end_is_free`)."""
        low, high = sorted((far_end + outwards * CRACK_LIMIT, far_end + outwards * PUSH_ROOM))
        if any(s.start < high and s.end > low for s in surfaces):
            return False
        tip = self.scene.cliff_height + PUSH_TIP_ABOVE_BOTTOM
        poses = sim.block_poses()
        for block in range(self.scene.num_blocks):
            if not sim.active[block] or block in pushed.blocks:
                continue
            top = _highest_over(poses[block], self.half[block], self.scene.block_thickness / 2,
                                low, high)
            if top is not None and top > tip:
                return False
        return True


def _highest_over(pose: np.ndarray, half_length: float, half_thickness: float, low: float,
                  high: float) -> float | None:
    """The highest z of a block (its planar rectangle, at `pose`) over y in [low, high], or
    None where it does not reach into that stretch."""
    angle = math.radians(angle_about_x(pose[3:]))
    along = np.array([math.cos(angle), math.sin(angle)]) * half_length
    across = np.array([-math.sin(angle), math.cos(angle)]) * half_thickness
    centre = np.array([float(pose[1]), float(pose[2])])
    corners = [centre + a * along + b * across for a, b in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
    heights = [z for y, z in corners if low <= y <= high]
    # A convex outline's highest point over a stretch is a corner inside it or where an edge
    # crosses one of its two ends.
    for (y0, z0), (y1, z1) in zip(corners, corners[1:] + corners[:1]):
        for y in (low, high):
            if min(y0, y1) <= y <= max(y0, y1) and y0 != y1:
                heights.append(z0 + (z1 - z0) * (y - y0) / (y1 - y0))
    return max(heights) if heights else None


def designed_joints(structure: list[Instruction], scene: SceneConfig) -> list[float]:
    """y where the ends of two decks of `structure` at the deck level meet, CRACK_LIMIT
    apart or less (the arm's `deck_joints`): only those are aimed at and pushed shut; a deck
    held a few millimetres off another by design, aimed to touch it, can tip it."""
    deck_z = scene.cliff_height + scene.block_thickness / 2
    decks = [i for i in structure if i.kind == "deck"
             and abs(i.z - deck_z) < scene.block_thickness / 2]
    half = [length / 2 for length in scene.lengths]
    # Between the two ends that meet (the centres' midpoint, for decks of one length).
    return [(left.y + right.y) / 2 + (half[left.block] - half[right.block]) / 2
            for left in decks for right in decks
            if left.y < right.y
            and abs((right.y - half[right.block]) - (left.y + half[left.block])) <= CRACK_LIMIT]


def support_margins(sim: BridgeSim) -> dict[int, float]:
    """For each block lying in the valley (within DECK_TILT of flat) that rests on something,
    how far (m) its centre of mass is inside the span along y of the contacts that hold it
    up (normals at least SUPPORT_NORMAL upwards); negative where it is outside.

    A deck whose centre of mass is past that span is held by friction on an end face; one a
    millimetre inside it tips when the arm's fingers open or a push nudges it (the shipped
    policy's two-deck designs, docs/results/robot.md). The design simulator keeps both."""
    mujoco.mj_forward(sim.model, sim.data)  # contacts of the state as it is now
    geoms = sim.ids.block_geoms.tolist()
    block_of = {geom: block for block, geom in enumerate(geoms)}
    poses = sim.block_poses()
    held: dict[int, list[float]] = {}
    for contact in sim.data.contact[:sim.data.ncon]:
        upward = contact.frame[2]  # the normal points from geom1 to geom2
        for geom, sign in ((contact.geom2, 1.0), (contact.geom1, -1.0)):
            if geom in block_of and sign * upward >= SUPPORT_NORMAL:
                held.setdefault(block_of[geom], []).append(float(contact.pos[1]))
    margins = {}
    for block, ys in held.items():
        if sim.active[block] and abs(angle_about_x(poses[block, 3:])) < DECK_TILT:
            center = float(poses[block, 1])
            margins[block] = min(center - min(ys), max(ys) - center)
    return margins


def leaning_holds(sim: BridgeSim) -> list[float]:
    """How far (m) each leaning block in the valley reaches past each top corner of a deck
    or pillar that its underside rests on (`corner_holds`, on the settled poses)."""
    poses, standing = sim.block_poses(), []
    for block in range(sim.config.num_blocks):
        if sim.active[block]:
            angle = angle_about_x(poses[block, 3:])
            for grid in (0.0, 90.0):  # within DECK_TILT of lying or upright: that, exactly
                if abs((angle - grid + 90.0) % 180.0 - 90.0) < DECK_TILT:
                    angle = grid
            standing.append(Instruction(block, float(poses[block, 1]), float(poses[block, 2]),
                                        angle))
    supports = [i for i in standing if i.kind != "leaning"]
    return [hold for leaning in standing if leaning.kind == "leaning"
            for hold, _ in corner_holds(leaning, supports, sim.config)]
