"""Evaluate a policy on a fixed, seeded set of cases.

Every case runs the full horizon; an episode succeeds when a bridge stands at its last step.
Metrics: success rate, also by bridge size (the oracle's minimum number of blocks for the
gap); mean blocks in the valley at the end; over solved cases, the excess over the oracle's
minimum for that gap, the share built with at most that many (the oracle's design is not
always the minimum: the policy builds some with fewer), how many blocks were used for each
bridge size, the flatness term R_flat, the deck's total height variation in metres and the
share of decks flat within the paper's tolerance d (whatever reward the policy was trained
with); over all cases, the share solved with a deck flat within d, and within 1 cm, also by
bridge size, the share solved with a sealed deck (no crack wider than the scene's
crack_width, which the paper's centimetre-apart rays can miss: `BridgeSim.is_sealed`), and
the share solved with a design that passes the arm's margin check
(`robust_rate`, `design/robustness.py`); and the two emergent behaviours the paper shows,
as rates per episode: *corrections* (a block already standing in the valley is placed
again somewhere else in the valley) and *removals* (a block in the valley is sent back to
staging by a reset action).
A diagnostic option offers each case only the oracle's number of blocks.
Cases come from the `test` split (the documented figures) or the `val` split (for choices
made while developing); `bridgecraft.env.tasks.SPLIT_STREAMS` defines both.
"""

from __future__ import annotations

import numpy as np
import torch

from bridgecraft.agents.policy import BlueprintPolicy, sees_sizes
from bridgecraft.config import SceneConfig, TaskConfig, paper_mdp
from bridgecraft.design import min_blocks_or_none
from bridgecraft.design.robustness import robust
from bridgecraft.env import BridgeEnv, case_set
from bridgecraft.env.tasks import EVAL_EPISODES, Case, check_split

# A deck this flat reads as level by eye; the paper's d = 0.1 m of total variation over the
# gap allows a visible ramp (a solved ramp of 0.2 m is not flat, one of 0.09 m is).
FLAT_DECK_1CM_M = 0.01


def run_episodes(policy: BlueprintPolicy, cases: list[Case], scene: SceneConfig,
                 task: TaskConfig, deterministic: bool = True, seed: int = 0,
                 oracle_budget: bool = False) -> list[dict]:
    """All cases in lockstep, the policy batched over them, each with its blocks (a case
    that draws its blocks' lengths has them in `Case.lengths`). With `oracle_budget`, each
    case offers only the oracle's number of blocks (all where the oracle has no design)."""
    torch.manual_seed(seed)
    minimum = [min_blocks_or_none(c.gap, c.center, c.scene_of(scene), task) for c in cases]
    envs = [BridgeEnv(scene, task, observe_sizes=sees_sizes(policy)) for _ in cases]
    obs = []
    for i, (env, case, least) in enumerate(zip(envs, cases, minimum)):
        options = {"gap": case.gap, "center": case.center}
        if case.lengths is not None:
            options["block_lengths"] = case.lengths
        if oracle_budget and least is not None:
            options["blocks_available"] = least
        obs.append(env.reset(seed=seed + i, options=options)[0])
    obs = np.stack(obs)
    records = [{"gap": c.gap, "center": c.center, "lengths": c.lengths,
                "min_blocks": least, "return": 0.0,
                "corrections": 0, "removals": 0, "instructions": []}
               for c, least in zip(cases, minimum)]
    for _ in range(task.horizon):
        actions = policy.act(torch.from_numpy(obs), deterministic=deterministic)[0].numpy()
        next_obs = []
        for env, action, record in zip(envs, actions, records):
            block = int(action[0])
            was_in_valley = bool(env.sim.active[block])
            observation, reward, _, _, info = env.step(action)
            record["return"] += reward
            record["instructions"].append(env.decode(action))
            if was_in_valley:
                if info["reset_action"]:
                    record["removals"] += 1
                else:
                    record["corrections"] += 1
            record.update(success=info["success"], blocks_used=info["blocks_used"],
                          flatness=info["reward_terms"]["flatness"])
            next_obs.append(observation)
        obs = np.stack(next_obs)
    for env, record in zip(envs, records):
        record["roughness_m"] = env.sim.roughness()  # of the final state
        record["sealed"] = bool(record["success"]) and env.sim.is_sealed()
    return records


def _by_min_blocks(records: list[dict]) -> dict[str, list[dict]]:
    """The records grouped by the oracle's minimum ("none" where it has no design, last)."""
    groups: dict[str, list[dict]] = {}
    for record in sorted(records, key=lambda r: (r["min_blocks"] is None, r["min_blocks"] or 0)):
        key = "none" if record["min_blocks"] is None else str(record["min_blocks"])
        groups.setdefault(key, []).append(record)
    return groups


def success_by_min_blocks(records: list[dict]) -> dict[str, dict]:
    """{minimum blocks (or "none" where the oracle has no design): episodes, success rate}."""
    return {key: {"episodes": len(group),
                  "success_rate": float(np.mean([bool(r["success"]) for r in group]))}
            for key, group in _by_min_blocks(records).items()}


def flat_success_rate(records: list[dict], tolerance: float) -> float:
    """The share of all the episodes (solved or not) that end with a standing bridge whose
    deck's total height variation is under `tolerance` metres."""
    return float(np.mean([bool(r["success"]) and r["roughness_m"] < tolerance
                          for r in records]))


def flat_success_by_min_blocks(records: list[dict], tolerance: float) -> dict[str, dict]:
    """{minimum blocks (or "none"): episodes, flat_success_rate, flat_success_rate_1cm}."""
    return {key: {"episodes": len(group),
                  "flat_success_rate": flat_success_rate(group, tolerance),
                  "flat_success_rate_1cm": flat_success_rate(group, FLAT_DECK_1CM_M)}
            for key, group in _by_min_blocks(records).items()}


def blocks_used_by_min_blocks(records: list[dict]) -> dict[str, dict[str, int]]:
    """{the oracle's minimum: {blocks used: solved episodes}}, over solved episodes."""
    counts: dict[str, dict[str, int]] = {}
    for record in sorted(records, key=lambda r: (r["min_blocks"] or 0, r["blocks_used"])):
        if record["success"] and record["min_blocks"] is not None:
            row = counts.setdefault(str(record["min_blocks"]), {})
            row[str(record["blocks_used"])] = row.get(str(record["blocks_used"]), 0) + 1
    return counts


def summarise(records: list[dict]) -> dict:
    solved = [r for r in records if r["success"]]
    paper_tolerance = TaskConfig().flat_tolerance  # d of the paper's reward
    excess = [r["blocks_used"] - r["min_blocks"] for r in solved if r["min_blocks"] is not None]
    return {
        "episodes": len(records),
        "success_rate": len(solved) / len(records),
        "success_by_min_blocks": success_by_min_blocks(records),
        "mean_blocks_used": float(np.mean([r["blocks_used"] for r in records])),
        "mean_excess_blocks": float(np.mean(excess)) if excess else None,
        "minimal_material_rate": float(np.mean([e <= 0 for e in excess])) if excess else None,
        "blocks_used_by_min_blocks": blocks_used_by_min_blocks(records),
        "mean_flatness": float(np.mean([r["flatness"] for r in solved])) if solved else None,
        "mean_roughness_m": float(np.mean([r["roughness_m"] for r in solved])) if solved else None,
        "flat_deck_rate": (float(np.mean([r["roughness_m"] < paper_tolerance for r in solved]))
                           if solved else None),
        "flat_success_rate": flat_success_rate(records, paper_tolerance),
        "flat_success_rate_1cm": flat_success_rate(records, FLAT_DECK_1CM_M),
        "flat_success_by_min_blocks": flat_success_by_min_blocks(records, paper_tolerance),
        "sealed_success_rate": (float(np.mean([r["sealed"] for r in records]))
                                if all("sealed" in r for r in records) else None),
        "robust_rate": (float(np.mean([r["robust"] for r in records]))
                        if all("robust" in r for r in records) else None),
        "mean_return": float(np.mean([r["return"] for r in records])),
        "correction_rate": float(np.mean([r["corrections"] > 0 for r in records])),
        "removal_rate": float(np.mean([r["removals"] > 0 for r in records])),
    }


def evaluate(policy: BlueprintPolicy, scene: SceneConfig | None = None,
             task: TaskConfig | None = None, cases: str = "hard",
             episodes: int = EVAL_EPISODES, seed: int = 0, deterministic: bool = True,
             oracle_budget: bool = False, split: str = "test", margins: bool = True) -> dict:
    """The policy in the paper's MDP, whatever it trained on, on the case set `seed` of
    `split` (test, seed 0: the documented figures); `oracle_budget` (a diagnostic, not the
    paper's test) offers each case only the oracle's number of blocks. The episodes' env
    and torch seeds are `seed` (+ the case's index) in either split: the cases differ.
    `margins` runs the arm's margin check (`design/robustness.py`) on every solved design:
    `robust_rate` (None without it) is the share of cases solved with a design that passes."""
    check_split(split)
    scene = scene if scene is not None else SceneConfig()
    task = paper_mdp(task if task is not None else TaskConfig())
    chosen = case_set(episodes, seed, scene, task, cases, split)
    records = run_episodes(policy, chosen, scene, task, deterministic, seed, oracle_budget)
    if margins:
        for record in records:
            blocks = Case(record["gap"], record["center"], record["lengths"]).scene_of(scene)
            record["robust"] = bool(record["success"]) and robust(
                record["instructions"], blocks, record["gap"], record["center"])
    return {"cases": cases, "split": split, "seed": seed, "deterministic": deterministic,
            "oracle_budget": oracle_budget, **summarise(records)}
