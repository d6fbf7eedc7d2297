"""`bridgecraft build`: a design (chosen for the arm, or a blueprint file) built by the
simulated arm."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from bridgecraft.blueprint import Instruction, match_blocks, read_blueprint
from bridgecraft.commands.designing import designer_name, policy_checkpoint
from bridgecraft.commands.files import check_picture_paths, save_build_pictures
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.design.margins import buildable_structure
from bridgecraft.designers import ChosenDesign, choose_design, make_designer
from bridgecraft.designers import choice as design_choice
from bridgecraft.env.tasks import check_valley

if TYPE_CHECKING:  # the report imports the arm (MuJoCo scene, IK): only where a build runs
    from bridgecraft.robot.report import BuildReport


@dataclass
class BuildResult:
    width: float
    choice: ChosenDesign | None  # None: the blueprint came from a file
    instructions: list[Instruction]  # the blueprint
    structure: list[Instruction]  # what the arm built of it
    report: BuildReport

    @property
    def success(self) -> bool:
        return self.report.success

    def to_dict(self) -> dict:
        designed = None if self.choice is None else self.choice.outcome
        return {"width": self.width,
                "designer": None if designed is None else designed.designer,
                "design_success": None if designed is None else designed.success,
                "choice": None if self.choice is None else self.choice.to_dict(),
                "blueprint_instructions": len(self.instructions),
                "structure": [i.to_dict() for i in self.structure],
                **self.report.to_dict()}


def choose_for_arm(width: float, center: float, designer: str, checkpoint: Path | None = None,
                   as_designed: bool = False, seed: int = 0,
                   scene: SceneConfig | None = None, lookahead: int = 0) -> ChosenDesign:
    """The design the arm builds: the policy's own (with `lookahead` W > 0, its rollout
    search's) unless it does not tolerate the arm's placement errors
    (bridgecraft/designers/choice.py); other designers' as designed."""
    scene = scene if scene is not None else SceneConfig()
    if designer != "policy":
        return choose_design(width, center, make_designer(designer), samples=0, seed=seed,
                             scene=scene)
    # Looked up at call time, so that a test can stand in for the choice; the paper's
    # blocks are its default scene, and no search its default designer.
    options = {} if scene == SceneConfig() else {"scene": scene}
    if lookahead:
        options["lookahead"] = lookahead
    return design_choice.choose_policy_design(width, center, policy_checkpoint(checkpoint),
                                              as_designed, seed, **options)


def check_arm_blocks(scene: SceneConfig, structure: list[Instruction]) -> None:
    """The arm takes for each block of `structure` a staged block that its camera sees to be
    of that block's length (`robot/staged.py`); any length in the valid range is grasped
    across its 5 cm width. What it cannot take is a block beyond the staging camera's view:
    ValueError where the blocks it sees have fewer of some length than the structure uses."""
    from bridgecraft.robot.scene import staged_in_view

    seen = [scene.lengths[block] for block in staged_in_view(scene)]
    needed = Counter(scene.lengths[block] for block in {i.block for i in structure})
    for length, count in sorted(needed.items()):
        if seen.count(length) < count:
            raise ValueError(f"the design needs {count} block(s) of {length} m and the arm's "
                             f"staging camera sees {seen.count(length)}: it sees the middle "
                             f"{len(seen)} of the {scene.num_blocks} blocks offered")


def build(width: float, center: float = 0.0, designer: str | None = "policy",
          checkpoint: Path | None = None, blueprint: Path | None = None,
          as_designed: bool = False, seed: int = 0, image: Path | None = None,
          video: Path | None = None, scene: SceneConfig | None = None,
          lookahead: int = 0) -> BuildResult:
    """The arm builds the blueprint file (matched to the blocks of `scene`, default the
    paper's), or else the design chosen for it (`designer` None: the default for the blocks);
    the pictures are written where asked (paths and flags checked first, so that bad input
    writes nothing)."""
    from bridgecraft.robot.build import Builder

    check_picture_paths(image, video)
    scene = scene if scene is not None else SceneConfig()
    if blueprint is None:
        if lookahead and designer is None:
            designer = "policy"  # the search searches the policy's designs, as in `design`
        designer = designer_name(designer, scene, checkpoint)
    for flag, value in (("--as-designed", as_designed), ("--lookahead", lookahead)):
        if value and (blueprint is not None or designer != "policy"):
            given = "--blueprint" if blueprint is not None else f"--designer {designer}"
            raise ValueError(f"{flag} applies to --designer policy only, got {given}")
    # A valley that no designer could bridge is refused for a file's blueprint too: one rule
    # for --center and --width throughout.
    check_valley(width, center, TaskConfig())
    choice = None
    if blueprint is not None:
        # A blueprint that gives its blocks' lengths is built with blocks of those lengths.
        instructions = match_blocks(read_blueprint(blueprint), scene.lengths)
        # The arm builds what the blueprint leaves standing (a policy's moves and removals of
        # blocks already placed are design steps, not construction steps).
        structure = buildable_structure(instructions, scene, width, center)
    else:
        choice = choose_for_arm(width, center, designer, checkpoint, as_designed, seed, scene,
                                lookahead)
        instructions, structure = choice.outcome.instructions, choice.structure
    check_arm_blocks(scene, structure)
    builder = Builder(scene, width, center, seed=seed, record=bool(image or video))
    report = builder.build(structure)
    save_build_pictures(report, image, video)
    return BuildResult(width, choice, instructions, structure, report)
