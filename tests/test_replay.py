"""One replay of a blueprint in the teleport simulator, on a compiled model reused across
replays: it must give the physics of a fresh simulator, bit for bit."""

from dataclasses import replace

import numpy as np
import pytest
from policy_designs import LEANING_CENTER, LEANING_GAP, LEANING_STRUCTURE

from bridgecraft.config import SceneConfig
from bridgecraft.design import design
from bridgecraft.sim import BridgeSim
from bridgecraft.sim import replay as replay_lib
from bridgecraft.sim import scene as scene_lib
from bridgecraft.sim.replay import prepared_sim, replay

SCENE = SceneConfig()


def _fresh(instructions, scene, gap, center=0.0, perturbations=None):
    """The replay as every check wrote it before: a new simulator, then `place`."""
    sim = BridgeSim(scene, gap=gap, center=center)
    results = []
    for index, instruction in enumerate(instructions):
        dy, dz, dangle = (perturbations or {}).get(index, (0.0, 0.0, 0.0))
        results.append(sim.place(instruction.block, instruction.y + dy, instruction.z + dz,
                                 instruction.angle + dangle))
    return sim, results


def _assert_same(reused, results, fresh, fresh_results):
    assert results == fresh_results
    assert reused.block_poses().tobytes() == fresh.block_poses().tobytes()
    assert reused.active.tolist() == fresh.active.tolist()
    assert reused.get_state() == fresh.get_state()  # physics state and friction
    assert reused.is_success() == fresh.is_success()


def _cases(scene):
    cases = [(design(gap, 0.0, scene), gap, 0.0, None) for gap in (0.10, 0.22, 0.32)]
    cases.append((design(0.22, 0.03, scene), 0.22, 0.03, {1: (0.003, 0.0, -2.0)}))
    cases.append((LEANING_STRUCTURE, LEANING_GAP, LEANING_CENTER, {3: (0.0, 0.002, 2.0)}))
    return cases


@pytest.mark.parametrize("scene", [SCENE, replace(SCENE, friction_noise=0.1)],
                         ids=["default", "friction-noise"])
def test_a_replay_on_a_reused_sim_is_a_replay_on_a_fresh_one_bit_for_bit(scene):
    reused = BridgeSim(scene, gap=0.25, center=0.05, seed=7)  # other cliffs, other friction
    for instructions, gap, center, perturbations in _cases(scene):
        # Reused after another replay, with the other one's blocks still in the valley.
        done = replay(instructions, scene, gap, center, perturbations, sim=reused)
        assert done.sim is reused
        fresh, fresh_results = _fresh(instructions, scene, gap, center, perturbations)
        _assert_same(reused, done.results, fresh, fresh_results)
        # The scene's shared sim, which every replay without `sim` uses.
        shared = replay(instructions, scene, gap, center, perturbations)
        _assert_same(shared.sim, shared.results, fresh, fresh_results)


def test_a_prepared_sim_is_a_fresh_sim():
    sim = BridgeSim(SCENE, gap=0.25, seed=3)
    for instruction in design(0.25, 0.0, SCENE):
        sim.place(instruction.block, instruction.y, instruction.z, instruction.angle)
    prepared, fresh = prepared_sim(SCENE, 0.32, 0.01, sim), BridgeSim(SCENE, 0.32, 0.01)
    assert prepared.get_state() == fresh.get_state()
    for name in ("geom_pos", "geom_friction", "geom_contype", "geom_conaffinity",
                 "body_gravcomp", "site_pos"):
        assert getattr(prepared.model, name).tobytes() == getattr(fresh.model, name).tobytes()


def test_replays_of_one_scene_compile_one_model(monkeypatch):
    compiled = []

    def counting_build_model(config):
        compiled.append(config)
        return build_model(config)

    build_model = scene_lib.build_model
    monkeypatch.setattr(scene_lib, "build_model", counting_build_model)
    scene = replace(SCENE, friction=0.6)  # not cached by another test
    for gap in (0.10, 0.22, 0.32):
        replay(design(gap, 0.0, scene), scene, gap)
    assert len(compiled) == 1


def test_a_sim_of_another_scene_is_refused():
    with pytest.raises(ValueError, match="different SceneConfig"):
        replay([], SCENE, 0.2, sim=BridgeSim(replace(SCENE, friction=0.7)))


def test_an_empty_replay_leaves_every_block_in_staging():
    done = replay([], SCENE, 0.2)
    assert done.results == [] and not done.sim.active.any()
    assert np.array_equal(done.sim.block_poses(), BridgeSim(SCENE, 0.2).block_poses())


def test_the_shared_sim_is_kept_per_scene():
    assert replay_lib._shared_sim(SCENE) is replay_lib._shared_sim(SceneConfig())
