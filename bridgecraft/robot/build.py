"""Build a blueprint with the arm: perceive, grasp, carry, place, release, retreat, settle.

The blueprint is first replayed in the design simulator, which tells for every instruction
where the block really went (a teleport into another body is lifted clear there, so the arm
must put the block down at the lifted height, not push it into the structure) and which
instructions were reset actions. Then, for each instruction that puts a block into the
valley, the arm takes a block that its camera sees in the staging row to be as long as the
designed block (`staged`), grasps it top-down (`moves`), carries it along a collision-free
RRT-Connect path and lowers it to the target along the grasp's approach axis, held
whichever way the box's symmetries allow (`grasps`); every skill takes the block to be of
the designed length. A pillar the sideways hand cannot reach is stood up elsewhere first
(`pillars`). A deck is aimed to touch the decks already in place, and the cracks the bridge
camera still sees are pushed shut (`cracks`). The built scene is judged with the same
ray-cast success test as the design simulator (`report`).
"""

from __future__ import annotations

import contextlib
import time

import numpy as np

from bridgecraft.blueprint import Instruction, check_blocks, kind_of
from bridgecraft.config import SceneConfig
from bridgecraft.robot.arm import MotionError
from bridgecraft.robot.context import BuildContext
from bridgecraft.robot.cracks import Cracks, deck_joints
from bridgecraft.robot.grasps import design_rotation
from bridgecraft.robot.moves import Moves
from bridgecraft.robot.params import BUILD_PARAMS, BuildParams
from bridgecraft.robot.pillars import PillarPlacer
from bridgecraft.robot.report import (
    BuildReport,
    Placement,
    judge_build,
    placement_error,
    seen_lengths,
)
from bridgecraft.robot.staged import length_margin, seen_length, take_block
from bridgecraft.sim.replay import replay


def effective_targets(instructions: list[Instruction], scene: SceneConfig, gap: float,
                      center: float) -> list[tuple[Instruction, float, bool]]:
    """(instruction, z the block really went to, was it a reset action) in the design sim."""
    check_blocks(instructions, scene.num_blocks)
    results = replay(instructions, scene, gap, center).results
    return [(instruction, instruction.z + result.lifted, result.reset_action)
            for instruction, result in zip(instructions, results)]


class _Forwarded:
    """A Builder attribute that lives on one of its parts (the shared context or a skill):
    reading or assigning it on the builder reads or assigns it there. The build's state and
    single skill steps stay reachable as builder attributes, as they were before the skills
    were split out; tests set up the state and stub single steps through them. The skills
    hold the arm and the parameters from their construction: assign those on the context
    before the skills are made, not on a built Builder."""

    def __init__(self, part: str, name: str | None = None):
        self.part, self.name = part, name

    def __set_name__(self, owner: type, attribute: str) -> None:
        self.name = self.name or attribute

    def __get__(self, builder, owner=None):
        if builder is None:
            return self
        return getattr(getattr(builder, self.part), self.name)

    def __set__(self, builder, value) -> None:
        setattr(getattr(builder, self.part), self.name, value)


class Builder:
    """Builds blueprints in a fresh robot scene of `gap` centred at `center`."""

    arm = _Forwarded("context")
    camera = _Forwarded("context")
    bridge_camera = _Forwarded("context")
    physical = _Forwarded("context")
    pillars = _Forwarded("context")
    occupied_spots = _Forwarded("context")
    joints = _Forwarded("context")
    region = _Forwarded("context", "staging_region")
    square_section = _Forwarded("context")
    pick = _Forwarded("moves")
    place = _Forwarded("moves")
    staged_blocks = _Forwarded("moves")
    _go_home = _Forwarded("moves", "go_home")
    _slide = _Forwarded("moves", "slide")
    abutted_target = _Forwarded("cracks")
    close_crack = _Forwarded("cracks")
    close_last_cracks = _Forwarded("cracks")
    _deck_intervals = _Forwarded("cracks", "deck_intervals")
    _top_intervals = _Forwarded("cracks", "top_intervals")
    _crack_next_to = _Forwarded("cracks", "crack_next_to")
    _push = _Forwarded("cracks", "push")
    _stand_ins = _Forwarded("pillar_placer", "stand_ins")
    _cliff_top_spots = _Forwarded("pillar_placer", "cliff_top_spots")
    _slide_turn = _Forwarded("pillar_placer", "slide_turn")

    def __init__(self, scene: SceneConfig, gap: float, center: float = 0.0, seed: int = 0,
                 record: bool = False, params: BuildParams | None = None):
        self.scene, self.gap, self.center = scene, gap, center
        self.params = BUILD_PARAMS if params is None else params
        self.context = BuildContext.for_scene(scene, gap, center, self.params, seed, record)
        self.moves = Moves(self.context)
        self.cracks = Cracks(self.context, self.moves)
        self.pillar_placer = PillarPlacer(self.context, self.moves)
        # How far a staged block's seen length may be off the designed one's (`staged`).
        self.length_margin = length_margin(scene.lengths, self.params.length_tolerance)

    def build(self, instructions: list[Instruction]) -> BuildReport:
        start = time.perf_counter()
        self.joints = deck_joints(instructions, self.scene, self.params)
        # The staging row as the camera sees it before anything moves: for the report's
        # length errors only (each pick looks again).
        seen = seen_lengths(self.arm, self.staged_blocks())
        placements = []
        for index, (instruction, z, reset) in enumerate(
                effective_targets(instructions, self.scene, self.gap, self.center)):
            placements.append(self._execute(index, instruction, z, reset))
        final_cracks = self.close_last_cracks()
        # Out of the way of the judging rays; if no path home exists the arm stays put.
        with contextlib.suppress(MotionError):
            self.arm.move_to(self.arm.home)
        report = judge_build(self.arm, self.scene, self.gap, self.center, placements,
                             time.perf_counter() - start, seen)
        report.final_cracks_closed_m = final_cracks
        return report

    def _execute(self, index: int, instruction: Instruction, z: float, reset: bool) -> Placement:
        block, arm = instruction.block, self.arm
        length = self.scene.length_of(block)  # the designed block's
        if reset:
            status = ("skipped: a reset action on a block in staging is a no-op"
                      if block not in self.physical else
                      "skipped: removing a block from the structure is not supported")
            return Placement(index, block, status, length_m=length)
        if block in self.physical:
            return Placement(index, block, "skipped: moving a block that is already in the "
                                           "structure is not supported", length_m=length)
        target = np.array([0.0, instruction.y, z])
        target_rotation = design_rotation(instruction.angle)
        placement = Placement(index, block, "placed", target.tolist(), length_m=length)
        planned_before = len(arm.log.planning_times)
        try:
            # Home first: out of the cameras' view, and every pick starts from the same
            # configuration (IK seeded there finds the same arm posture each time).
            self._go_home()
            target = self.abutted_target(target, instruction.angle, length)
            placement.target = target.tolist()
            # Of the staged blocks seen to be as long as the designed one, the one nearest
            # to the arm's current grasp position: short moves.
            staged = self.staged_blocks()
            here, _ = arm.grasp_pose()
            estimate = take_block(staged, length, self.length_margin, here)
            placement.measured_length_m = seen_length(estimate)
            physical = self.moves.identify(estimate)
            self.context.lengths[physical] = length
            self.pick(estimate, physical, length)
            self.place_block(target, target_rotation, instruction.angle)
            if instruction.kind == "pillar":
                self.pillars.append(float(target[1]))
            try:
                placement.crack_closed_m = self.close_crack(target, instruction.angle, length)
            except MotionError as error:
                placement.status = f"placed (crack not closed: {error})"
            self.physical[block] = physical
            placement.position_error_m, placement.angle_error_deg = placement_error(
                arm, physical, target, target_rotation)
        except MotionError as error:
            placement.status = f"failed: {error}"
            if arm.held is not None:  # put down what it holds, wherever it is safe
                arm.let_go()
        placement.planning_times_s = arm.log.planning_times[planned_before:]
        return placement

    def place_block(self, target: np.ndarray, target_rotation: np.ndarray,
                    angle: float) -> None:
        """Place the held block; a pillar the hand cannot reach sideways where it belongs
        is stood up further from the cliff and slid there, or else carried upright from a
        cliff top (`carry_upright`)."""
        block = self.arm.held_block
        try:
            self.place(target, target_rotation)
            return
        except MotionError as error:
            if kind_of(angle) != "pillar":
                raise
            direct_error = error
        stand_in = self.pillar_placer.stand_in(target, target_rotation)
        if stand_in is None:
            try:
                self.carry_upright(target, target_rotation)
                return
            except MotionError as carry_error:
                raise MotionError(f"{direct_error}; nor stood up within "
                                  f"{self.params.stand_in_range} m of it to slide it there; "
                                  f"nor carried upright: {carry_error}") from carry_error
        self.pillar_placer.slide_into_place(stand_in, target, block)

    def carry_upright(self, target: np.ndarray, target_rotation: np.ndarray) -> None:
        """Stand the held pillar up on a cliff top and lower it in from above
        (`PillarPlacer.carry_upright`)."""
        self.pillar_placer.carry_upright(target, target_rotation)
