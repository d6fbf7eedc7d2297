"""`bridgecraft design`: one designer, chosen by name, on one gap."""

from __future__ import annotations

from pathlib import Path

from bridgecraft.commands.files import check_picture_paths, save_design_pictures
from bridgecraft.config import SceneConfig
from bridgecraft.designers import Designer, DesignOutcome, make_designer, run_design
from bridgecraft.designers.models import check_policy_fits, default_designer


def policy_checkpoint(checkpoint: Path | None) -> Path:
    """`checkpoint`, or the shipped model without one; ValueError where the file is missing."""
    if checkpoint is None:
        from bridgecraft.designers import policy

        try:
            checkpoint = policy.shipped_model_path()
        except FileNotFoundError as error:
            raise ValueError(str(error)) from None
        if not checkpoint.is_file():
            raise ValueError(f"the shipped model {checkpoint} is missing; pass --checkpoint "
                             f"PATH or --designer oracle")
    if not checkpoint.is_file():
        raise ValueError(f"--checkpoint {checkpoint} does not exist")
    return checkpoint


def designer_name(name: str | None, scene: SceneConfig, checkpoint: Path | None = None) -> str:
    """`--designer`'s value, or without one the default for `scene`'s blocks (the policy
    where a shipped model fits them, else the oracle); ValueError where the policy is named
    for blocks it cannot design for (`designers/models.py`)."""
    if name is None:
        if checkpoint is None:
            return default_designer(scene)
        name = "policy"  # a checkpoint is a policy's
    if name == "policy":
        check_policy_fits(scene.unit_blocks, checkpoint, hint="use --designer oracle")
    return name


def named_designer(name: str, checkpoint: Path | None = None, stochastic: bool = False,
                   seed: int = 0, search: int = 0, lookahead: int = 0) -> Designer:
    """The designer `--designer name` means; only the policy takes the other arguments. With
    `search` K > 0, the best of the policy's deterministic design and K - 1 stochastic ones
    (sampled with seeds seed + 1 ... seed + K - 1), the arm's margin check among the criteria
    (`designers/search.py`). With `lookahead` W > 0, the rollout search over up to W of the
    deterministic policy's most probable actions with distinct outcomes per step
    (`designers/lookahead.py`)."""
    for flag, value in (("--search", search), ("--lookahead", lookahead)):
        if value and (name != "policy" or stochastic):
            given = "--stochastic" if name == "policy" else f"--designer {name}"
            raise ValueError(f"{flag} applies to the deterministic policy only, got {given}")
    if search and lookahead:
        raise ValueError("--search and --lookahead are two searches: give one")
    if name != "policy":
        return make_designer(name)
    checkpoint = policy_checkpoint(checkpoint)
    if not (search or lookahead):
        return make_designer("policy", checkpoint=checkpoint, stochastic=stochastic, seed=seed)
    from bridgecraft.design.robustness import robust

    if lookahead:
        from bridgecraft.designers.lookahead import LookaheadDesigner

        return LookaheadDesigner(make_designer("policy", checkpoint=checkpoint),
                                 width=lookahead, margin=robust)
    from bridgecraft.designers.search import SearchDesigner

    # One loaded policy serves every proposal (proposal 0 runs first and loads it): only the
    # sampling and its seed change.
    deterministic = make_designer("policy", checkpoint=checkpoint)
    samples: dict[int, Designer] = {}

    def propose(k: int) -> Designer:
        if k == 0:
            return deterministic
        if k not in samples:
            samples[k] = make_designer("policy", checkpoint=checkpoint, stochastic=True,
                                       seed=seed + k)
            samples[k].policy = deterministic.policy  # loaded by proposal 0's episode
        return samples[k]

    return SearchDesigner(propose, candidates=search, margin=robust, seed=seed)


def design(width: float, designer: str | None = "policy", checkpoint: Path | None = None,
           stochastic: bool = False, center: float = 0.0, seed: int = 0,
           image: Path | None = None, video: Path | None = None,
           search: int = 0, scene: SceneConfig | None = None,
           lookahead: int = 0) -> DesignOutcome:
    """A design episode of `designer` (None: the default for the blocks, `designer_name`)
    on a gap of `width` at `center` with the blocks of `scene` (default the paper's), with
    its pictures written where asked (checked first, so that bad input writes nothing)."""
    check_picture_paths(image, video)
    scene = scene if scene is not None else SceneConfig()
    if (search or lookahead) and designer is None:
        designer = "policy"  # the searches search the policy's designs
    name = designer_name(designer, scene, checkpoint)
    outcome = run_design(width, named_designer(name, checkpoint, stochastic, seed, search,
                                               lookahead),
                         center=center, seed=seed, record=bool(image or video), scene=scene)
    save_design_pictures(outcome, image, video)
    return outcome
