"""A policy for blocks of several lengths (issue 49, part 3): a run whose task draws lengths
trains on BridgeSizes-v0's tokens, and its model designs and is evaluated with them; the
paper's runs keep the paper's tokens."""

import numpy as np
import pytest

from bridgecraft.agents.checkpoint import file_sees_sizes, load_policy
from bridgecraft.agents.evaluate import run_episodes
from bridgecraft.agents.policy import BlueprintPolicy, PolicyConfig, sees_sizes
from bridgecraft.agents.rollout import ParallelEnvs
from bridgecraft.agents.train import make_policy, train
from bridgecraft.agents.train_config import TrainConfig
from bridgecraft.config import MIXED_LENGTHS, SceneConfig, TaskConfig
from bridgecraft.designers.episode import run_design
from bridgecraft.designers.models import check_policy_fits
from bridgecraft.designers.policy import PolicyDesigner
from bridgecraft.env.observation import LENGTH_COLUMN, OBJECT_DIM, SIZED_OBJECT_DIM
from bridgecraft.env.tasks import Case

TINY = dict(num_envs=2, n_steps=4, n_minibatches=1, n_epochs=1, ppg_aux_epochs=1,
            checkpoint_every=1, workers=0, total_steps=10**9, eval_every=100, eval_episodes=2)
MIXED_TASK = {"block_length_choices": list(MIXED_LENGTHS)}


def test_a_task_drawing_lengths_trains_a_policy_with_sized_tokens():
    sized = make_policy(TrainConfig(task=MIXED_TASK))
    assert sized.config.object_dim == SIZED_OBJECT_DIM and sees_sizes(sized)
    fixed = make_policy(TrainConfig(scene={"block_lengths": [0.08, 0.16] + [0.12] * 5}))
    assert sees_sizes(fixed)  # fixed lengths other than l: the tokens show them too
    paper = make_policy(TrainConfig())
    assert paper.config.object_dim == OBJECT_DIM and not sees_sizes(paper)
    envs = ParallelEnvs(2, 0, SceneConfig(), TrainConfig(task=MIXED_TASK).task_config())
    try:
        obs = envs.reset(seed=0)
        assert obs.shape == (2, 9, SIZED_OBJECT_DIM) == (2, *envs.observation_shape)
        # The blocks' lengths, drawn from the choices; 0 for the two cliffs.
        drawn = np.round(obs[:, :7, LENGTH_COLUMN].astype(float), 2)
        assert set(drawn.ravel()) <= set(MIXED_LENGTHS)
        assert np.all(obs[:, 7:, LENGTH_COLUMN] == 0)
    finally:
        envs.close()


def test_the_length_column_is_scaled_as_positions_are():
    policy = BlueprintPolicy(PolicyConfig(num_y=10, num_z=10, num_angle=4, length_scale=20.0,
                                          object_dim=SIZED_OBJECT_DIM))
    scale = policy.extractor.input_scale
    assert scale[0] == 20.0 and scale[LENGTH_COLUMN] == 20.0 and scale[12] == 1.0


@pytest.fixture(scope="module")
def sized_model(tmp_path_factory):
    run = tmp_path_factory.mktemp("sized_run")
    train(TrainConfig(task=MIXED_TASK, **TINY), run, progress=False, max_iterations=1)
    return run / "model.pt"


@pytest.mark.slow
def test_a_sized_model_designs_and_evaluates_with_its_tokens(sized_model):
    assert file_sees_sizes(sized_model)
    check_policy_fits(False, sized_model)  # blocks of several lengths: not refused
    lengths = (0.08, 0.16, 0.12, 0.12, 0.08, 0.16, 0.12)
    seen = []

    class Watching(PolicyDesigner):
        """The policy designer, keeping what the policy was shown."""

        def act(self, observation):
            seen.append(observation)
            return super().act(observation)

    designer = Watching(checkpoint=sized_model)
    run_design(0.2, designer, scene=SceneConfig().with_lengths(lengths))
    assert seen[0].shape == (9, SIZED_OBJECT_DIM)
    np.testing.assert_allclose(seen[0][:7, LENGTH_COLUMN], lengths, rtol=1e-6)
    # The paper's blocks too: the env shows each block's 0.12 m.
    seen.clear()
    run_design(0.2, designer)
    np.testing.assert_allclose(seen[0][:7, LENGTH_COLUMN], 0.12, rtol=1e-6)
    # The evaluation's envs show the case's lengths: a wrong width would fail in the policy.
    policy = load_policy(sized_model)
    records = run_episodes(policy, [Case(0.3, 0.0, (0.08,) * 7)], SceneConfig(), TaskConfig())
    assert len(records[0]["instructions"]) == TaskConfig().horizon


@pytest.mark.slow
def test_a_paper_model_is_still_refused_for_mixed_blocks(tmp_path):
    run = tmp_path / "paper_run"
    train(TrainConfig(**TINY), run, progress=False, max_iterations=1)
    assert not file_sees_sizes(run / "model.pt")
    with pytest.raises(ValueError, match="sees no block sizes"):
        check_policy_fits(False, run / "model.pt")
