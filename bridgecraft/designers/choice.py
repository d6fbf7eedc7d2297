"""Which design the arm builds: the policy's own, unless the arm's placement errors would
bring it down (`bridgecraft/design/tolerance.py`).

Then the policy's stochastic designs are tried, sampling seeds 1 to SAMPLES: of those that
stand and tolerate the errors, the one with the fewest blocks (the lowest seed among equals).
Where none does, the fallback designer's (the oracle's) design, unchecked: the check is a
predictor for the policy's designs, and the arm builds the oracle's flat decks on pillars
(docs/results/robot.md). The design MDP is the paper's throughout: this only picks among designs
made in it, by what the arm can build.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from bridgecraft.blueprint import Instruction
from bridgecraft.config import SceneConfig
from bridgecraft.design.margins import buildable_structure
from bridgecraft.design.tolerance import tolerates_placement_errors
from bridgecraft.designers.episode import DesignOutcome, run_design
from bridgecraft.designers.oracle import OracleDesigner
from bridgecraft.designers.protocol import Designer

SAMPLES = 8  # stochastic designs tried when the designer's own does not tolerate the errors


@dataclass
class ChosenDesign:
    outcome: DesignOutcome  # the design episode
    structure: list[Instruction]  # what the arm builds: its standing structure, holds widened
    tolerant: bool | None  # whether that structure tolerates the arm's errors; None: unchecked
    source: str  # "own", "sample K" or "fallback"
    tried: int  # designs made to choose it

    def to_dict(self) -> dict:
        return {"designer": self.outcome.designer, "source": self.source,
                "tolerant": self.tolerant, "designs_tried": self.tried,
                "design_blocks": self.outcome.blocks_used}


def choose_design(width: float, center: float, designer: Designer,
                  sampler: Callable[[int], Designer] | None = None, samples: int = SAMPLES,
                  fallback: Designer | None = None, scene: SceneConfig | None = None,
                  seed: int = 0) -> ChosenDesign:
    """The design to build on a gap of `width` at `center` (each design episode reset with
    `seed`): `designer`'s own where it tolerates the arm's errors, else the best of the
    designs of `sampler(sample)` for samples 1 to `samples`, else `fallback`'s (unchecked),
    else `designer`'s own as it is. Without samples or a fallback, `designer`'s own,
    unchecked."""
    if samples < 0:
        raise ValueError(f"samples must be >= 0, got {samples}")
    scene = scene if scene is not None else SceneConfig()
    made = []

    def candidate(each: Designer, source: str, check: bool = True) -> ChosenDesign:
        made.append(make_design(width, center, each, source, check, scene, seed))
        return made[-1]

    alternatives = (sampler is not None and samples > 0) or fallback is not None
    chosen = candidate(designer, "own", check=alternatives)  # with none, nothing to check for
    if not chosen.tolerant and sampler is not None:
        sampled = [candidate(sampler(sample), f"sample {sample}")
                   for sample in range(1, samples + 1)]
        tolerant = [each for each in sampled if each.tolerant]
        if tolerant:  # min keeps the first, the lowest seed, among equals
            chosen = min(tolerant, key=lambda each: each.outcome.blocks_used)
    if not chosen.tolerant and fallback is not None:
        chosen = candidate(fallback, "fallback", check=False)
    return replace(chosen, tried=len(made))


def make_design(width: float, center: float, designer: Designer, source: str = "own",
                check: bool = True, scene: SceneConfig | None = None,
                seed: int = 0) -> ChosenDesign:
    """`designer`'s design and the structure the arm would build of it, with whether that
    stands and tolerates the arm's placement errors (None: not `check`ed)."""
    scene = scene if scene is not None else SceneConfig()
    outcome = run_design(width, designer, center=center, seed=seed, scene=scene)
    structure = buildable_structure(outcome.instructions, scene, width, center)
    tolerant = ((outcome.success and tolerates_placement_errors(structure, scene, width, center))
                if check else None)
    return ChosenDesign(outcome, structure, tolerant, source, 1)


def choose_policy_design(width: float, center: float, checkpoint: str | Path,
                         as_designed: bool = False, seed: int = 0,
                         scene: SceneConfig | None = None, lookahead: int = 0) -> ChosenDesign:
    """`choose_design` for the policy of `checkpoint`: its deterministic design (with
    `lookahead` W > 0, the rollout search's over it, `designers/lookahead.py`), else the best
    of its stochastic ones, else the oracle's; or, `as_designed`, that first design."""
    from bridgecraft.designers.policy import PolicyDesigner  # torch only where a policy is used

    own = PolicyDesigner(checkpoint)
    if lookahead:
        from bridgecraft.design.robustness import robust
        from bridgecraft.designers.lookahead import LookaheadDesigner

        own = LookaheadDesigner(own, width=lookahead, margin=robust)
    if as_designed:
        return choose_design(width, center, own, samples=0, seed=seed, scene=scene)
    return choose_design(width, center, own, seed=seed, scene=scene, fallback=OracleDesigner(),
                         sampler=lambda sample: PolicyDesigner(checkpoint, stochastic=True,
                                                               seed=sample))
