"""Validation, then test (issue 47): the val split's cases never meet the test split's, the
test split is the case sets of before, periodic evaluations use val, and the flat-bridge
figures over all cases."""

import json

import numpy as np
import pytest
import torch

from bridgecraft.agents.checkpoint import load_policy
from bridgecraft.agents.evaluate import FLAT_DECK_1CM_M, evaluate, summarise
from bridgecraft.agents.train import _evaluate_hard, make_policy, train
from bridgecraft.agents.train_config import TrainConfig
from bridgecraft.cli import build_parser, main
from bridgecraft.commands.training import branch_base
from bridgecraft.config import SceneConfig, TaskConfig
from bridgecraft.env.tasks import SPLITS, case_set, sample_case, split_seed
from bridgecraft.shipped import shipped_model_path

SCENE, TASK = SceneConfig(), TaskConfig()
TINY = dict(num_envs=4, n_steps=8, n_minibatches=2, n_epochs=1, ppg_aux_epochs=1,
            checkpoint_every=1, workers=0, total_steps=10**9, eval_every=1, eval_episodes=2)


def cases_as_before(count, seed, kind):
    """case_set as it was before splits: numpy's generator seeded with the seed itself."""
    rng = np.random.default_rng(seed)
    return [sample_case(rng, SCENE, TASK, 1.0 if kind == "hard" else 0.0)
            for _ in range(count)]


@pytest.mark.parametrize("kind", ["hard", "all"])
def test_the_test_split_is_the_case_set_of_before(kind):
    for seed in (0, 1, 123):
        assert case_set(100, seed, SCENE, TASK, kind, "test") == cases_as_before(100, seed, kind)
    assert case_set(100, 0, SCENE, TASK, kind) == case_set(100, 0, SCENE, TASK, kind, "test")
    # The documented seed-0 hard set's first cases, to the bit, as drawn before splits.
    assert [(c.gap, c.center) for c in case_set(2, 0, SCENE, TASK, "hard", "test")] == [
        (0.33237440565166443, -0.045902647606380534), (0.39759242870403266, 0.04127555772777218)]


def test_val_and_test_case_sets_share_no_case():
    for kind in ("hard", "all"):
        test = {case for seed in range(5) for case in case_set(100, seed, SCENE, TASK, kind)}
        val = {case for seed in range(5)
               for case in case_set(100, seed, SCENE, TASK, kind, "val")}
        assert len(test) == len(val) == 500 and not test & val
    # The generators' seeds are distinct integers: test seed K is K, val seed K is K + 2**32.
    assert split_seed(7, "test") == 7 and split_seed(7, "val") == 7 + 2**32


def test_seeds_that_would_reach_another_split_are_refused():
    with pytest.raises(ValueError, match=r"case seed must be in \[0, 4294967295\].*got "
                                         r"4294967296"):
        case_set(5, 2**32, SCENE, TASK)  # would be val seed 0
    with pytest.raises(ValueError, match="got -1"):
        case_set(5, -1, SCENE, TASK, split="val")
    with pytest.raises(ValueError, match="split must be one of test, val, got 'train'"):
        case_set(5, 0, SCENE, TASK, split="train")


def record(success, roughness, minimum=5):
    return {"success": success, "blocks_used": 5, "min_blocks": minimum,
            "flatness": 0.0, "roughness_m": roughness, "return": 1.0,
            "corrections": 0, "removals": 0}


def test_flat_success_rate_counts_solved_flat_decks_over_all_cases():
    records = [record(True, 0.2),  # a solved ramp: not flat
               record(False, 0.0),  # flat but not standing: not counted
               record(True, 0.05),  # flat within d, not within 1 cm
               record(True, 0.004, minimum=7),  # flat within 1 cm
               record(True, 0.1, minimum=7)]  # d itself is not under d
    summary = summarise(records)
    assert summary["flat_success_rate"] == pytest.approx(2 / 5)
    assert summary["flat_success_rate_1cm"] == pytest.approx(1 / 5)
    assert summary["flat_deck_rate"] == pytest.approx(2 / 4)  # unchanged: over the solved
    assert summary["flat_success_by_min_blocks"] == {
        "5": {"episodes": 3, "flat_success_rate": pytest.approx(1 / 3),
              "flat_success_rate_1cm": 0.0},
        "7": {"episodes": 2, "flat_success_rate": 0.5, "flat_success_rate_1cm": 0.5}}
    assert FLAT_DECK_1CM_M == 0.01


def test_robust_rate_is_the_share_of_cases_solved_with_a_design_that_passes_the_margins():
    records = [{**record(True, 0.0), "robust": True}, {**record(True, 0.2), "robust": False},
               {**record(False, 0.0), "robust": False}]
    assert summarise(records)["robust_rate"] == pytest.approx(1 / 3)
    assert summarise([record(True, 0.0)])["robust_rate"] is None  # not checked


def test_sealed_success_rate_is_the_share_of_cases_solved_with_no_wide_crack():
    records = [{**record(True, 0.0), "sealed": True}, {**record(True, 0.0), "sealed": False},
               {**record(False, 0.0), "sealed": False}, {**record(True, 0.2), "sealed": True}]
    assert summarise(records)["sealed_success_rate"] == pytest.approx(2 / 4)
    assert summarise([record(True, 0.0)])["sealed_success_rate"] is None  # not measured


def test_evaluate_runs_the_margin_check_on_each_solved_design(monkeypatch):
    checked = []

    def margins(instructions, scene, gap, center):
        checked.append((len(instructions), gap))
        return True

    monkeypatch.setattr("bridgecraft.agents.evaluate.robust", margins)
    policy = load_policy(shipped_model_path())
    figures = evaluate(policy, cases="all", episodes=3, seed=0, split="val")
    solved = round(figures["success_rate"] * 3)
    assert len(checked) == solved and all(n == TASK.horizon for n, _ in checked)
    assert figures["robust_rate"] == figures["success_rate"]
    assert evaluate(policy, cases="all", episodes=3, seed=0, split="val",
                    margins=False)["robust_rate"] is None


def test_split_flag_parses_and_bad_values_are_refused(capsys):
    parser = build_parser()
    assert parser.parse_args(["evaluate"]).split == "test"
    assert parser.parse_args(["evaluate", "--split", "val"]).split == "val"
    assert main(["evaluate", "--split", "train"]) == 2
    error = capsys.readouterr().err.strip()
    assert "\n" not in error and "invalid choice: 'train'" in error
    assert all(f"'{split}'" in error for split in SPLITS)
    assert main(["evaluate", "--seed", str(2**32)]) == 2
    assert "case seed must be in [0, 4294967295]" in capsys.readouterr().err
    # The human-readable output names the split and prints the new figures.
    assert main(["evaluate", "--episodes", "1", "--split", "val"]) == 0
    lines = {line.split()[0]: line.split(maxsplit=1)[1]
             for line in capsys.readouterr().out.splitlines()}
    assert lines["split"] == "val"
    assert {"flat_success_rate", "flat_success_rate_1cm",
            "flat_success_by_min_blocks"} <= set(lines)


def test_evaluate_names_its_split_and_the_splits_differ():
    torch.manual_seed(0)
    policy = make_policy(TrainConfig())
    task = TaskConfig(horizon=2)
    test = evaluate(policy, SCENE, task, episodes=2)
    val = evaluate(policy, SCENE, task, episodes=2, split="val")
    assert (test["split"], val["split"]) == ("test", "val")
    assert {"flat_success_rate", "flat_success_rate_1cm",
            "flat_success_by_min_blocks"} <= set(test)
    json.dumps(test)  # the --json output


def test_periodic_evaluation_uses_val(tmp_path, monkeypatch):
    assert TrainConfig().eval_split == "val"
    with pytest.raises(ValueError, match="eval_split must be one of test, val, got 'x'"):
        TrainConfig(eval_split="x")
    seen = []

    def spy(*args, **kwargs):
        seen.append(kwargs["split"])
        return {"split": kwargs["split"], "success_rate": 0.0, "mean_return": 0.0,
                "mean_blocks_used": 0.0, "minimal_material_rate": None,
                "flat_deck_rate": None, "flat_success_rate": None, "sealed_success_rate": None,
                "robust_rate": None}

    monkeypatch.setattr("bridgecraft.agents.train.evaluate", spy)
    config = TrainConfig(**{**TINY, "task": {"horizon": 2}})
    row = _evaluate_hard(make_policy(config), config, threads=1)
    assert seen == ["val"] and row["eval_split"] == "val"
    train(config, tmp_path, progress=False, max_iterations=1)
    assert seen == ["val", "val"]
    assert json.loads((tmp_path / "config.json").read_text())["eval_split"] == "val"


def test_a_run_saved_before_the_split_resumes_on_the_test_cases(tmp_path, monkeypatch):
    seen = []
    real = evaluate

    def spy(*args, **kwargs):
        seen.append(kwargs["split"])
        return real(*args, **kwargs)

    monkeypatch.setattr("bridgecraft.agents.train.evaluate", spy)
    train(TrainConfig(**TINY), tmp_path, progress=False, max_iterations=1)
    saved = torch.load(tmp_path / "checkpoint.pt", weights_only=True)
    del saved["train_config"]["eval_split"]  # as an older version saved it
    torch.save(saved, tmp_path / "checkpoint.pt")
    assert branch_base(tmp_path / "checkpoint.pt")["eval_split"] == "test"  # a branch of it
    train(None, tmp_path, resume=True, progress=False, max_iterations=2)
    assert seen == ["val", "test"]
    assert TrainConfig.from_saved({}).eval_split == "test"
    assert TrainConfig.from_dict({}).eval_split == "val"  # a new run's
