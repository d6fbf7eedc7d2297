"""Search at design time, step by step: the policy's rollouts judge its own alternatives.

`LookaheadDesigner` improves a deterministic policy by rollout (one step of policy
iteration, done at design time in the teleport simulator). At each of a design's first
`depth` steps it tries the `width` most probable actions of the policy there that lead
to distinct outcomes, counting the staged blocks of one length as one block (they are
interchangeable), follows each with the policy's own design for `rollout_steps` steps, and
scores every state so reached. The best design found (the incumbent) is kept and its next
step is taken; where the incumbent ends at the current state, the step of the alternative
whose rollout reached the best state is taken.
The design returned is never worse, by the score, than the policy's own.

A design may end at any step (a blueprint is its instructions up to there): the episodes of
the paper's MDP run T steps, and the policy's own designs stop changing after their last
block. The score ranks, in order: the bridge stands (the ray test), its deck is flat within
the paper's d, it passes the arm's margin check (run on the `margin_checks` best standing
designs only: it takes seconds), its deck is sealed (no crack the paper's centimetre-apart
rays happen to miss: `BridgeSim.is_sealed`), more of the gap covered (for designs that do
not stand yet), fewer blocks, a deck level within 1 cm, fewer steps. The search goes no
deeper than the last step of an incumbent that is flat and sealed. The simulator is
deterministic (no placement noise at design time), so the played episode ends where the
chosen design did (`tests/test_lookahead.py`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import torch

from bridgecraft.config import TaskConfig
from bridgecraft.designers.policy import PolicyDesigner
from bridgecraft.designers.search import MarginCheck
from bridgecraft.env import BridgeEnv

MAX_WIDTH = 16  # alternatives per step; each costs a rollout
HORIZON = 30  # the paper's T: no design is longer
# Width 4, depth 12 and 10-step rollouts design in under 5 s on 2 cores; width 8 solved no
# more of 30 val hard cases for twice the rollouts, width 2 fewer (docs/results/
# design_quality.md, "Lookahead search").
DEFAULT_WIDTH, DEFAULT_DEPTH, DEFAULT_ROLLOUT_STEPS = 4, 12, 10
# The alternatives vary the block, y and the angle; the drop height z stays the policy's
# choice. Its distribution is the flattest (about 50 of its 61 bins likely) and it changes
# little: the teleport lifts a block clear of what is below, and it settles.
VARIED_BINS = (True, False, True)
# A deck this level ranks above one merely flat within d (the 1 cm of `evaluate`'s
# flat_success_rate_1cm); finer differences do not rank: chasing them added steps that
# only nudged a block already in place.
LEVEL_WITHIN = 0.01  # m


@dataclass(frozen=True)
class Reached:
    """A state the search reached: the actions from the case's start, and how it stands."""

    actions: tuple[tuple[int, ...], ...]
    success: bool
    flat: bool
    sealed: bool  # stands with no crack in its deck wider than the scene's crack_width
    covered: float  # the share of the gap's rays that hit a block at deck height (R_cons)
    blocks: int
    roughness_m: float

    def score(self) -> tuple:
        # Coverage ranks the states that do not stand yet: the search follows the design
        # that spans most of the gap.
        return (self.success, self.flat, self.sealed, self.covered, -self.blocks,
                self.roughness_m < LEVEL_WITHIN, -len(self.actions))


def top_actions(distribution, count: int, varied: tuple[bool, ...],
                groups: list[list[int]] | None = None) -> list[tuple[int, ...]]:
    """The `count` most probable actions (block, y, z, angle) of a factored distribution over
    one observation, most probable first, where the bins of `varied` factors (y, z, angle)
    range over their values and the others are at their most probable value.

    `groups` (default: each object alone; objects in none are left out) are sets of
    interchangeable blocks, such as staged blocks of one length: a group ranks by its members'
    summed probability and is played by its most probable member, the one the deterministic
    policy picks. Ranked one by one, seven staged blocks sharing a placement's probability
    would fill the count with one placement. Where the bins depend on the block, a group's
    bins are its representative's: exact for members with identical tokens, as staged
    blocks of one length have."""
    object_log_probs = distribution.object_log_probs[0].numpy()
    if groups is None:
        groups = [[block] for block in range(len(object_log_probs))]
    classes = []
    for members in groups:
        log_probs = object_log_probs[members]
        # Ties go to the first member, as the policy's argmax does.
        classes.append((float(np.logaddexp.reduce(log_probs)), int(members[np.argmax(log_probs)])))
    classes.sort(key=lambda item: -item[0])
    ranked = []
    for class_log_prob, block in classes[:count]:
        per_bin = [log_probs[0, 0 if log_probs.shape[1] == 1 else block].numpy()
                   for log_probs in distribution.bin_log_probs]
        # The count best joint actions use only each factor's count best values.
        options = [np.argsort(-lp)[:count if vary else 1] for lp, vary in zip(per_bin, varied)]
        for bins in itertools.product(*options):
            log_prob = class_log_prob + sum(lp[b] for lp, b in zip(per_bin, bins))
            ranked.append((float(log_prob), (block, *(int(b) for b in bins))))
    ranked.sort(key=lambda item: -item[0])
    return [action for _, action in ranked[:count]]


class LookaheadDesigner:
    """Rollout search over `policy`'s designs (a deterministic PolicyDesigner) for the
    first `depth` steps of a design: `width` alternatives per step, each followed for
    `rollout_steps` steps of the policy; `margin` is the optional arm's margin check, run on
    the `margin_checks` best standing designs and the policy's own."""

    name = "lookahead"

    def __init__(self, policy: PolicyDesigner, width: int = DEFAULT_WIDTH,
                 depth: int = DEFAULT_DEPTH, rollout_steps: int = DEFAULT_ROLLOUT_STEPS,
                 margin: MarginCheck | None = None,
                 margin_checks: int = 2):
        for name, value, high in (("width", width, MAX_WIDTH), ("depth", depth, HORIZON),
                                  ("rollout steps", rollout_steps, HORIZON)):
            if not 1 <= value <= high:
                raise ValueError(f"lookahead {name} must be in [1, {high}], got {value}")
        if not policy.deterministic:
            raise ValueError("lookahead searches the deterministic policy's designs")
        self.policy, self.width, self.depth = policy, width, depth
        self.rollout_steps, self.margin, self.margin_checks = rollout_steps, margin, margin_checks
        self.own: Reached | None = None  # of the last `start`: the policy's own design
        self.chosen: Reached | None = None
        self.rollout_count = 0  # of the last `start`: the rollouts it ran
        self._actions: list[np.ndarray] = []

    @property
    def observes_sizes(self) -> bool:
        return self.policy.observes_sizes

    def start(self, env: BridgeEnv) -> None:
        if env.task.terminate_on_success:
            # The played episode would end at its first success, short of the chosen design.
            raise ValueError("lookahead plays designs to their chosen end; it needs a task "
                             "with terminate_on_success False (the paper's)")
        self.policy.start(env)
        root = env.get_state()
        self.rollout_count = 0
        standing: dict[tuple, Reached] = {}
        # The policy's own design, to the horizon: the first incumbent.
        incumbent = own = self._rollout(env, root, (), env.task.horizon, standing)
        state, taken = root, ()
        while len(taken) < min(self.depth, env.task.horizon):
            if incumbent.flat and incumbent.sealed and len(incumbent.actions) <= len(taken):
                break  # a flat, sealed bridge: the search goes no deeper than it
            ahead = incumbent.actions[len(taken)] if len(incumbent.actions) > len(taken) else None
            best_alternative = None
            seen = {self._outcome(env, state, ahead)[0]} if ahead is not None else set()
            rolled_out = 0
            for action in self._alternatives(env, state, ahead):
                if rolled_out == self.width:
                    break
                outcome, after = self._outcome(env, state, action)
                if outcome in seen:
                    continue  # the same blocks where another alternative put them
                seen.add(outcome)
                rolled_out += 1
                # Its rollout goes on from the state after it, which counts as reached.
                reached = self._rollout(env, after, (*taken, action), self.rollout_steps - 1,
                                        standing, count_start=True)
                if best_alternative is None or reached.score() > best_alternative.score():
                    best_alternative = reached
            if best_alternative is not None and best_alternative.score() > incumbent.score():
                incumbent = best_alternative
            # The incumbent's next step; where it ends here, the most promising alternative's.
            if ahead is None:
                if best_alternative is None or len(best_alternative.actions) <= len(taken):
                    break
                step = best_alternative.actions[len(taken)]
            else:
                step = incumbent.actions[len(taken)]
            env.set_state(state)
            env.step(np.array(step, dtype=np.int64))
            state, taken = env.get_state(), (*taken, step)
        self.own, self.chosen = own, self._with_margin(incumbent, own, standing, env)
        env.set_state(root)
        self._actions = [np.array(a, dtype=np.int64) for a in self.chosen.actions]

    def act(self, observation: np.ndarray) -> np.ndarray | None:
        return self._actions.pop(0) if self._actions else None

    def _alternatives(self, env: BridgeEnv, state: dict,
                      ahead: tuple[int, ...] | None) -> list[tuple[int, ...]]:
        """The policy's 2 x width most probable actions from `state`, each kind of block
        (a placed block, or the staged blocks of one length: those are interchangeable)
        counted once and played by its most probable member, with `ahead` (the incumbent's
        next action, whose continuation is known) left out; `start` rolls out the first
        width of them with distinct outcomes."""
        env.set_state(state)
        observation = torch.from_numpy(env.current_observation()).unsqueeze(0)
        with torch.no_grad():
            distribution = self.policy.policy(observation)[0]
        lengths, placed = env.episode_scene.lengths, env.sim.active
        kinds: dict = {}
        for block in range(env.blocks_available):  # no cliff token, nothing past the budget
            kind = block if placed[block] else ("staged", lengths[block])
            kinds.setdefault(kind, []).append(block)
        ranked = top_actions(distribution, 2 * self.width, VARIED_BINS, list(kinds.values()))
        if ahead is None:
            return ranked
        # `ahead` may name another staged block of its kind than the group's representative.
        kind_of = {block: kind for kind, members in kinds.items() for block in members}
        ahead_key = (kind_of.get(ahead[0]), *ahead[1:])
        return [a for a in ranked if (kind_of[a[0]], *a[1:]) != ahead_key]

    @staticmethod
    def _outcome(env: BridgeEnv, state: dict, action: tuple[int, ...]) -> tuple[bytes, dict]:
        """Where the blocks come to rest after `action` from `state`, to the millimetre, and
        the state after it."""
        env.set_state(state)
        env.step(np.array(action, dtype=np.int64))
        return np.round(env.sim.data.qpos, 3).tobytes(), env.get_state()

    def _rollout(self, env: BridgeEnv, state: dict, taken: tuple, steps: int,
                 standing: dict[tuple, Reached], count_start: bool = False) -> Reached:
        """From `state` (reached by `taken`), the policy for `steps` steps (or to the
        horizon); the best state on the way, `state` itself among them if `count_start` or
        where no step is left (the empty valley of a case's start is no design)."""
        self.rollout_count += 1
        env.set_state(state)
        observation = env.current_observation()
        best = None
        if count_start or steps == 0 or env.step_count >= env.task.horizon:
            best = self._reached(env, taken, standing)
        actions = list(taken)
        for _ in range(steps):
            if env.step_count >= env.task.horizon:
                break
            action = tuple(int(v) for v in self.policy.act(observation))
            observation, *_ = env.step(np.array(action, dtype=np.int64))
            actions.append(action)
            reached = self._reached(env, tuple(actions), standing)
            if best is None or reached.score() > best.score():
                best = reached
        return best

    @staticmethod
    def _reached(env: BridgeEnv, actions: tuple, standing: dict[tuple, Reached]) -> Reached:
        """The env's state, reached by `actions`, judged; kept in `standing` if it stands."""
        reached = Reached(actions, *LookaheadDesigner._judge(env))
        if reached.success:
            standing[actions] = reached
        return reached

    @staticmethod
    def _judge(env: BridgeEnv) -> tuple[bool, bool, bool, float, int, float]:
        covered = env.sim.coverage()
        success = bool(covered.all())
        roughness = env.sim.roughness() if success else float("inf")
        flat = success and roughness < TaskConfig().flat_tolerance
        sealed = success and env.sim.is_sealed()
        return (success, flat, sealed, float(covered.mean()), int(env.sim.active.sum()),
                roughness)

    def _with_margin(self, incumbent: Reached, own: Reached, standing: dict[tuple, Reached],
                     env: BridgeEnv) -> Reached:
        """The first design the margin check passes of the `margin_checks` best standing
        ones and the policy's own (`own`), in the module's order; the incumbent where none
        does or no check is given. The policy's own design is always checked, so that the
        search does not swap a design the arm builds for one of the same standing and
        flatness that it does not."""
        if self.margin is None or not incumbent.success:
            return incumbent
        case, scene = env.case, env.episode_scene
        ranked = sorted(standing.values(), key=Reached.score, reverse=True)
        candidates = ranked[:self.margin_checks]
        if own.success and own not in candidates:
            candidates.append(own)
        for reached in candidates:
            if (reached.success, reached.flat) != (incumbent.success, incumbent.flat):
                continue  # the margin check ranks below standing and flatness
            instructions = [env.decode(np.array(a)) for a in reached.actions]
            if self.margin(instructions, scene, case.gap, case.center):
                return reached
        return incumbent
