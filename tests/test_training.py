"""Training machinery: bootstrap at the time limit, worker-independence, checkpoints,
exact resume, the learning test, bad input and the CLI."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from bridgecraft.agents.ablation import VARIANTS, format_table, schedule, table_row
from bridgecraft.agents.checkpoint import load_policy, load_policy_and_tasks, save_model
from bridgecraft.agents.evaluate import evaluate
from bridgecraft.agents.rollout import ParallelEnvs, collect
from bridgecraft.agents.train import _portable, make_policy, train
from bridgecraft.agents.train_config import TrainConfig
from bridgecraft.cli import main
from bridgecraft.config import TaskConfig

TINY = dict(num_envs=4, n_steps=8, n_minibatches=2, n_epochs=1, ppg_aux_epochs=1,
            checkpoint_every=1, workers=0, total_steps=10**9, eval_every=2, eval_episodes=2)
TIMING = ("wall_clock_s", "collect_env_steps_per_s", "update_samples_per_s",
          "train_env_steps_per_s", "eval_s")
EVALUATION = ("eval_split", "eval_hard_success", "eval_mean_return", "eval_mean_blocks_used",
              "eval_minimal_material_rate", "eval_flat_deck_rate", "eval_flat_success_rate",
              "eval_sealed_success_rate", "eval_robust_rate", "eval_s")


class ConstantValuePolicy:
    """Always the reset action for block 0, value 2.0."""

    def act(self, obs):
        n = obs.shape[0]
        actions = torch.tensor([[0, 0, 20, 6]]).repeat(n, 1)  # y = -0.35: outside the valley
        return actions, torch.zeros(n), torch.full((n,), 2.0)

    def value(self, obs):
        return torch.full((obs.shape[0],), 2.0)


def test_time_limit_bootstraps_from_the_last_state():
    task = TaskConfig(horizon=3)
    envs = ParallelEnvs(2, 0, task=task)
    obs = envs.reset(0)
    rollout, _, episodes, _ = collect(envs, ConstantValuePolicy(), obs, 7, gamma=0.9)
    expected = torch.tensor([0, 0, 1.8, 0, 0, 1.8, 0]).repeat(2, 1).T  # gamma * V at t = T
    torch.testing.assert_close(rollout.rewards, expected)
    torch.testing.assert_close(rollout.dones, (expected > 0).float())
    assert len(episodes) == 4 and all(e["length"] == 3 for e in episodes)


def test_experience_does_not_depend_on_worker_count():
    torch.manual_seed(0)
    policy = make_policy(TrainConfig())
    results = []
    for workers in (0, 2):
        envs = ParallelEnvs(4, workers)
        torch.manual_seed(1)
        rollout = collect(envs, policy, envs.reset(7), 5, 0.97)[0]
        envs.close()
        results.append(rollout)
    torch.testing.assert_close(results[0].obs, results[1].obs)
    torch.testing.assert_close(results[0].rewards, results[1].rewards)


def test_model_save_load_gives_identical_outputs(tmp_path):
    torch.manual_seed(0)
    policy = make_policy(TrainConfig(autoregressive=True))
    save_model(policy, tmp_path / "m.pt")
    loaded = load_policy(tmp_path / "m.pt", 141, 61, 13)
    obs = torch.from_numpy(np.stack([ParallelEnvs(1, 0).reset(s)[0] for s in range(3)]))
    d1, v1, _ = policy(obs)
    d2, v2, _ = loaded(obs)
    torch.testing.assert_close(v1, v2)
    torch.testing.assert_close(d1.object_log_probs, d2.object_log_probs)
    torch.load(tmp_path / "m.pt", weights_only=True)  # plain tensors and containers only


def progress_rows(run_dir):
    with open(run_dir / "progress.csv") as handle:
        return [{k: v for k, v in row.items() if k not in TIMING}
                for row in csv.DictReader(handle)]


@pytest.mark.parametrize("algo, workers", [
    ("ppg", 0), pytest.param("ppo", 2, marks=pytest.mark.slow)])
def test_resume_continues_exactly(tmp_path, algo, workers):
    config = TrainConfig(algo=algo, **{**TINY, "workers": workers})
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    train(config, straight, progress=False, max_iterations=4)
    train(config, resumed, progress=False, max_iterations=2)
    saved = torch.load(resumed / "checkpoint.pt", weights_only=True)
    assert saved["iteration"] == 2 and saved["env_steps"] == 64
    summary = train(None, resumed, resume=True, progress=False, max_iterations=4)
    assert summary["iteration"] == 4 and summary["env_steps"] == 128
    assert progress_rows(straight) == progress_rows(resumed)
    a = torch.load(straight / "checkpoint.pt", weights_only=True)
    b = torch.load(resumed / "checkpoint.pt", weights_only=True)
    for key in a["policy"]:
        torch.testing.assert_close(a["policy"][key], b["policy"][key], rtol=0, atol=0)
    assert a["curriculum"] == b["curriculum"]


def test_a_branch_record_names_its_snapshot_relative_to_the_working_directory(tmp_path,
                                                                              monkeypatch):
    # Committed records must name the same file in every clone; outside paths are absolute.
    monkeypatch.chdir(tmp_path)
    assert _portable(tmp_path / "runs" / "a" / "checkpoint.pt") == "runs/a/checkpoint.pt"
    assert _portable(Path("runs/a/checkpoint.pt")) == "runs/a/checkpoint.pt"
    outside = tmp_path.parent / "elsewhere" / "checkpoint.pt"
    assert _portable(outside) == str(outside.resolve())
    assert _portable(Path("../elsewhere/checkpoint.pt")) == str(outside.resolve())


@pytest.mark.slow
def test_a_branch_from_a_snapshot_goes_on_as_the_run_would(tmp_path, monkeypatch):
    config = TrainConfig(**{**TINY, "snapshot_every": 2})
    straight, branched = tmp_path / "straight", tmp_path / "branched"
    train(config, straight, progress=False, max_iterations=4)
    snapshots = sorted(p.name for p in (straight / "snapshots").iterdir())
    assert snapshots == ["checkpoint_0002.pt", "checkpoint_0004.pt"]
    # The same configuration: the branch repeats the straight run's iterations 3 and 4.
    train(config, branched, progress=False, max_iterations=4,
          branch_from=straight / "snapshots" / "checkpoint_0002.pt")
    assert progress_rows(branched) == progress_rows(straight)
    a = torch.load(straight / "checkpoint.pt", weights_only=True)
    b = torch.load(branched / "checkpoint.pt", weights_only=True)
    for key in a["policy"]:
        torch.testing.assert_close(a["policy"][key], b["policy"][key], rtol=0, atol=0)
    # A lower curriculum ceiling is taken; the networks' shape is not allowed to change.
    capped = TrainConfig(**{**TINY, "snapshot_every": 2, "curriculum_max": 0.5})
    monkeypatch.chdir(tmp_path)  # as training runs from the repository root
    train(capped, tmp_path / "capped", progress=False, max_iterations=3,
          branch_from=straight / "snapshots" / "checkpoint_0002.pt")
    assert TrainConfig.load(tmp_path / "capped" / "config.json").curriculum_max == 0.5
    history = json.loads((tmp_path / "capped" / "branched_from.json").read_text())
    assert (history["iteration"], history["train_config"]["curriculum_max"]) == (2, 1.0)
    assert history["snapshot"] == "straight/snapshots/checkpoint_0002.pt"
    # A branch of that branch keeps the whole history.
    train(capped, tmp_path / "again", progress=False, max_iterations=4,
          branch_from=tmp_path / "capped" / "checkpoint.pt")
    history = json.loads((tmp_path / "again" / "branched_from.json").read_text())
    assert (history["iteration"], history["branched_from"]["iteration"]) == (3, 2)
    with pytest.raises(ValueError, match="lr: 0.00025 -> 0.001"):  # restored with Adam's state
        train(TrainConfig(**{**TINY, "lr": 1e-3}), tmp_path / "faster", progress=False,
              max_iterations=3, branch_from=straight / "snapshots" / "checkpoint_0002.pt")
    with pytest.raises(ValueError, match="feature_dim: 64 -> 32"):
        train(TrainConfig(**{**TINY, "feature_dim": 32}), tmp_path / "wider", progress=False,
              max_iterations=3, branch_from=straight / "snapshots" / "checkpoint_0002.pt")
    # The reward's weights and the block budget may change (a shaped fine-tune); the rest of
    # the task may not.
    shaped = TrainConfig(**{**TINY, "task": {"flat_tolerance": 0.3, "block_budget_prob": 0.5}})
    train(shaped, tmp_path / "shaped", progress=False, max_iterations=3,
          branch_from=straight / "snapshots" / "checkpoint_0002.pt")
    assert TrainConfig.load(tmp_path / "shaped" / "config.json").task_config().flat_tolerance == 0.3
    # ... and is judged in the paper's MDP.
    assert load_policy_and_tasks(tmp_path / "shaped" / "checkpoint.pt")[2] == TaskConfig()
    with pytest.raises(ValueError, match="task: {} -> {'horizon': 20}"):
        train(TrainConfig(**{**TINY, "task": {"horizon": 20}}), tmp_path / "shorter",
              progress=False, max_iterations=3,
              branch_from=straight / "snapshots" / "checkpoint_0002.pt")


@pytest.mark.slow
def test_a_staged_run_is_the_run_branched_at_its_stage(tmp_path):
    # The one-command schedule equals the hand-made branch: 2 iterations of the first task,
    # then the second task from the snapshot (32 env steps per iteration).
    second = {"c_cons": 0.5}  # changes every step's reward, so the stage must show
    tiny = {**TINY, "eval_every": 0}  # else a run stopped early evaluates at its end
    # In worker processes, which the stage restarts (experience is the same as in-process).
    staged = TrainConfig(**{**tiny, "workers": 2,
                            "stages": [{"from_steps": 64, "task": second}]})
    train(staged, tmp_path / "staged", progress=False, max_iterations=4)
    train(TrainConfig(**{**tiny, "snapshot_every": 2}), tmp_path / "first", progress=False,
          max_iterations=2)
    train(TrainConfig(**{**tiny, "task": second}), tmp_path / "branched", progress=False,
          max_iterations=4, branch_from=tmp_path / "first" / "snapshots" / "checkpoint_0002.pt")
    rows = progress_rows(tmp_path / "staged")
    assert [row.pop("stage") for row in rows] == ["0", "0", "1", "1"]
    assert rows == progress_rows(tmp_path / "branched")
    # ... which differs from the first task's run after the stage.
    train(TrainConfig(**tiny), tmp_path / "unstaged", progress=False, max_iterations=4)
    unstaged = progress_rows(tmp_path / "unstaged")
    assert rows[:2] == unstaged[:2] and rows[2] != unstaged[2]
    a = torch.load(tmp_path / "staged" / "checkpoint.pt", weights_only=True)
    b = torch.load(tmp_path / "branched" / "checkpoint.pt", weights_only=True)
    for key in a["policy"]:
        torch.testing.assert_close(a["policy"][key], b["policy"][key], rtol=0, atol=0)
    # Resumed inside the second stage, it goes on there.
    train(staged, tmp_path / "resumed", progress=False, max_iterations=3)
    train(None, tmp_path / "resumed", resume=True, progress=False, max_iterations=4)
    assert progress_rows(tmp_path / "resumed") == progress_rows(tmp_path / "staged")
    # A branch inside the stage that changes what the stage sets would never train with it.
    with pytest.raises(ValueError, match=r"c_cons \(stage 1\); change the stage instead"):
        train(TrainConfig(**{**staged.to_dict(), "task": {"c_cons": 2.0}}), tmp_path / "lost",
              progress=False, max_iterations=4, branch_from=tmp_path / "staged" / "checkpoint.pt")


@pytest.mark.parametrize("stages, message", [
    ("sealed", "stages must be a list of"),
    ([{"from_steps": 64}], "stage 1 must be"),
    ([{"from_steps": 0, "task": {}}],
     r"stage 1: from_steps must be a multiple of num_envs \* n_steps \(32\) in \(0, 100\)"),
    ([{"from_steps": 70, "task": {}}], r"multiple of num_envs \* n_steps \(32\).*got 70"),
    ([{"from_steps": True, "task": {}}], "got True"),
    ([{"from_steps": 64, "task": {}}, {"from_steps": 64, "task": {}}],
     r"stage 2: from_steps must be a multiple .* in \(64, 100\)"),
    ([{"from_steps": 64, "task": "sealed_deck"}], "stage 1: task must be a dict"),
    ([{"from_steps": 64, "task": {"horizon": 20}}], r"training-only task fields .*\['horizon'\]"),
    ([{"from_steps": 32, "task": {}}, {"from_steps": 64, "task": {"support_margin_m": 0.5}}],
     r"stage 2: .*support_margin_m must be .* in \[0.0, 0.06\], got 0.5"),
])
def test_bad_stages_are_refused_with_the_valid_range(stages, message):
    with pytest.raises(ValueError, match=message):
        TrainConfig(**{**TINY, "total_steps": 100, "stages": stages})


def test_evaluation_during_training_changes_nothing_else(tmp_path):
    train(TrainConfig(**TINY), tmp_path / "with", progress=False, max_iterations=2)
    train(TrainConfig(**{**TINY, "eval_every": 0}), tmp_path / "without", progress=False,
          max_iterations=2)
    with_eval, without = progress_rows(tmp_path / "with"), progress_rows(tmp_path / "without")
    assert [r["eval_hard_success"] for r in with_eval] == ["", with_eval[1]["eval_hard_success"]]
    assert 0 <= float(with_eval[1]["eval_hard_success"]) <= 1
    assert [{k: v for k, v in r.items() if k not in EVALUATION} for r in with_eval] == without
    a = torch.load(tmp_path / "with" / "checkpoint.pt", weights_only=True)
    b = torch.load(tmp_path / "without" / "checkpoint.pt", weights_only=True)
    for key in a["policy"]:
        torch.testing.assert_close(a["policy"][key], b["policy"][key], rtol=0, atol=0)


def test_resume_of_an_older_log_adds_the_new_columns(tmp_path):
    train(TrainConfig(**{**TINY, "eval_every": 0}), tmp_path, progress=False, max_iterations=1)
    config = json.loads((tmp_path / "config.json").read_text())
    saved = torch.load(tmp_path / "checkpoint.pt", weights_only=True)
    saved["train_config"]["eval_every"] = 1
    torch.save(saved, tmp_path / "checkpoint.pt")
    train(None, tmp_path, resume=True, progress=False, max_iterations=2)
    rows = progress_rows(tmp_path)
    assert len(rows) == 2 and rows[0]["eval_hard_success"] == ""
    assert rows[1]["eval_hard_success"] != "" and config["eval_every"] == 0


def test_new_run_refuses_an_existing_one(tmp_path):
    config = TrainConfig(**TINY)
    train(config, tmp_path, progress=False, max_iterations=1)
    with pytest.raises(ValueError, match="already holds a run"):
        train(config, tmp_path, progress=False, max_iterations=1)


def test_bad_training_input():
    with pytest.raises(ValueError, match="algo must be 'ppg' or 'ppo', got 'a2c'"):
        TrainConfig(algo="a2c")
    with pytest.raises(ValueError, match="unknown training option"):
        TrainConfig.from_dict({"learning_rate": 1.0})
    with pytest.raises(ValueError, match="unknown TaskConfig field"):
        TrainConfig(task={"horizon_steps": 3})
    with pytest.raises(ValueError, match="does not exist"):
        load_policy("/nonexistent/model.pt")


def test_checkpoint_of_another_observation_size_is_refused(tmp_path):
    payload = {"format": 1, "policy_config": {"num_y": 141, "num_z": 61, "num_angle": 13,
                                              "object_dim": 17}, "policy": {}}
    torch.save(payload, tmp_path / "other.pt")
    with pytest.raises(ValueError, match=r"17-D object tokens; the envs have 14 \(the paper's\) "
                                         r"or 15 \(with block lengths\)"):
        load_policy(tmp_path / "other.pt")
    (tmp_path / "junk.pt").write_text("not a checkpoint")
    with pytest.raises(ValueError, match="is not a bridgecraft checkpoint"):
        load_policy(tmp_path / "junk.pt")


NARROW = {"min_gap": 0.5, "max_gap": 0.75, "hard_gap": 0.7, "horizon": 4}


@pytest.mark.slow
def test_ppg_learns_narrow_gaps(tmp_path):
    """From scratch, ~70 s on 2 cores: one block bridges every gap of [0.5 l, 0.75 l]."""
    config = TrainConfig(algo="ppg", num_envs=16, n_steps=32, n_minibatches=4, n_epochs=4,
                         lr=1e-3, curriculum=False, task=NARROW, seed=0, workers=2,
                         total_steps=60 * 16 * 32, checkpoint_every=100, eval_every=0)
    # The untrained weights from a fixed seed: from whatever RNG state the tests run before
    # it in the same worker left, one draw solved 0.88 of these gaps untrained.
    torch.manual_seed(config.seed)
    untrained = evaluate(make_policy(config), config.scene_config(), config.task_config(),
                         cases="all", episodes=50, seed=123)
    train(config, tmp_path, progress=False)
    trained = evaluate(load_policy(tmp_path / "model.pt"), config.scene_config(),
                       config.task_config(), cases="all", episodes=50, seed=123)
    assert trained["success_rate"] >= 0.5, trained
    assert trained["success_rate"] >= untrained["success_rate"] + 0.4


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "bridgecraft.cli", *args],
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_cli_train_evaluate_design_plot(tmp_path):
    run = tmp_path / "run"
    sets = [f"--set={k}={json.dumps(v)}" for k, v in TINY.items() if k != "workers"]
    result = run_cli("train", "--algo", "ppo", "--arch", "dual", "--out", str(run),
                     "--max-iterations", "2", "--workers", "0", "--no-progress", *sets)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["iteration"] == 2
    assert json.loads((run / "config.json").read_text())["arch"] == "dual"
    evaluation = run_cli("evaluate", "--checkpoint", str(run / "model.pt"), "--episodes", "3",
                         "--json")
    figures = json.loads(evaluation.stdout)
    for key in ("episodes", "success_rate", "mean_blocks_used", "mean_excess_blocks",
                "mean_flatness"):
        assert key in figures
    assert figures["episodes"] == 3
    design = run_cli("design", "--width", "0.2", "--designer", "policy", "--checkpoint",
                     str(run / "checkpoint.pt"), "--json")
    assert design.returncode == 0, design.stderr
    out = json.loads(design.stdout)
    assert out["designer"] == "policy" and len(out["instructions"]) == 30
    plot = run_cli("plot", str(run), "--out", str(tmp_path / "curves.png"))
    assert plot.returncode == 0, plot.stderr
    assert (tmp_path / "curves.png").stat().st_size > 10_000


@pytest.mark.parametrize("args, message", [
    (["train", "--algo", "a2c", "--out", "x"], "invalid choice: 'a2c'"),
    (["train", "--out", "/tmp/none-such-run", "--resume"], "no checkpoint.pt in"),
    (["train", "--out", "x", "--set", "n_epochs"], "--set expects FIELD=VALUE"),
    (["train", "--out", "x", "--branch-from", "/none/checkpoint_0025.pt"],
     "checkpoint /none/checkpoint_0025.pt does not exist"),
    (["train", "--out", "x", "--resume", "--branch-from", "y.pt"], "drop --config/--set/"),
    (["train", "--out", "x", "--update-threads", "0"],
     f"--update-threads must be in [1, {os.cpu_count()}], got 0"),
    (["ablation", "--out", "x", "--variants", "a2c"], "unknown variant(s) ['a2c']"),
    (["ablation", "--out", "/none/x", "--report-only"], "is not a directory of runs"),
    (["train", "--out", "x", "--set", "epochs=3"], "unknown training option(s) ['epochs']"),
    (["evaluate", "--checkpoint", "/none/model.pt"], "does not exist"),
    (["design", "--width", "0.2", "--checkpoint", "/none/model.pt"], "does not exist"),
])
def test_cli_bad_training_input(args, message, capsys):
    # In process: `main` is what the console script runs, and a refusal that escaped it as
    # an exception would fail here with its traceback.
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_ablation_schedule_puts_ppg_shared_seeds_first():
    order = schedule(["a", "b", "c"], [0, 1])
    assert order == [("a", 0), ("a", 1), ("b", 0), ("c", 0), ("b", 1), ("c", 1)]


def test_ablation_table_means_only_finished_seeds():
    runs = [{"run": "ppg_shared_s0", "finished": True, "env_steps": 5_000_000,
             "budget": 5_000_000, "success_rate": 0.86},
            {"run": "ppg_shared_s1", "finished": False, "env_steps": 2_359_296,
             "budget": 5_000_000, "success_rate": 0.1}]
    row = table_row("ppg_shared", runs)
    assert (row["mean"], row["std"], row["seeds"]) == (0.86, None, 1)  # one seed: no spread
    markdown = format_table({"episodes": 100, "rows": [row]})
    assert ("| ppg_shared | 0.803 ± 0.091 | 0.860 | 1 | 5e+06 (5e+06) | "
            "ppg_shared_s1: 0.100 at 2.36e+06 |") in markdown
    only_unfinished = table_row("ppg_shared", runs[1:])
    assert only_unfinished["mean"] is None and only_unfinished["seeds"] == 0
    assert "| none finished | 0 |" in format_table({"episodes": 100, "rows": [only_unfinished]})


@pytest.mark.slow
def test_cli_ablation_runs_every_variant_and_writes_the_table(tmp_path):
    sets = [f"--set={k}={json.dumps(v)}" for k, v in TINY.items() if k != "total_steps"]
    result = run_cli("ablation", "--out", str(tmp_path), "--total-steps", "32", "--seeds", "0",
                     "--episodes", "2", "--no-progress", *sets)
    assert result.returncode == 0, result.stderr
    table = json.loads((tmp_path / "table.json").read_text())
    assert [r["variant"] for r in table["rows"]] == list(VARIANTS)
    for row in table["rows"]:
        assert row["seeds"] == 1 and 0 <= row["mean"] <= 1
        assert row["runs"][0]["finished"] and row["runs"][0]["env_steps"] == 32
    no_cl = json.loads((tmp_path / "ppg_shared_no_cl_s0" / "config.json").read_text())
    assert no_cl["curriculum"] is False and no_cl["algo"] == "ppg"
    markdown = (tmp_path / "table.md").read_text()
    assert "0.803 ± 0.091" in markdown and "ppo_dual" in markdown
    assert (tmp_path / "curves.png").stat().st_size > 10_000
    again = run_cli("ablation", "--out", str(tmp_path), "--seeds", "0", "--episodes", "2",
                    "--report-only")  # finished runs are not trained again
    assert again.returncode == 0, again.stderr
    assert "ppg_shared_no_cl" in again.stdout


def test_a_branchs_config_file_changes_only_the_fields_it_names(tmp_path):
    from bridgecraft.cli import _train_config, build_parser

    (tmp_path / "change.json").write_text(json.dumps({"curriculum_max": 0.91}))
    args = build_parser().parse_args(["train", "--out", "x", "--config",
                                      str(tmp_path / "change.json")])
    source = TrainConfig(total_steps=123, length_scale=20.0).to_dict()
    branch = _train_config(args, base=source)
    assert (branch.curriculum_max, branch.total_steps, branch.length_scale) == (0.91, 123, 20.0)
    assert _train_config(args).total_steps == TrainConfig().total_steps  # a new run: defaults


@pytest.mark.slow
def test_memory_resets_restart_episodes_and_resume_exactly(tmp_path):
    config = TrainConfig(**{**TINY, "n_steps": 16, "memory_reset_prob": 0.5, "memory_keep": 2})
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    train(config, straight, progress=False, max_iterations=4)
    train(config, resumed, progress=False, max_iterations=2)
    train(None, resumed, resume=True, progress=False, max_iterations=4)
    rows = progress_rows(straight)
    assert rows == progress_rows(resumed)
    assert sum(int(row["memory_restarted_episodes"]) for row in rows) > 0
    a = torch.load(straight / "checkpoint.pt", weights_only=True)
    b = torch.load(resumed / "checkpoint.pt", weights_only=True)
    for key in a["policy"]:
        torch.testing.assert_close(a["policy"][key], b["policy"][key], rtol=0, atol=0)
    assert len(a["envs"][0]["memory"]["states"]) > 0


def test_bad_memory_reset_options_are_refused_with_the_range():
    with pytest.raises(ValueError, match=r"memory_reset_prob must be in \[0, 1\), got 1.5"):
        TrainConfig(memory_reset_prob=1.5)


@pytest.mark.parametrize("preset", sorted(Path(__file__).parent.parent.glob("configs/*.json")))
def test_every_committed_preset_loads(preset):
    config = TrainConfig.load(preset)
    assert config.total_steps <= 10_000_000  # the design-quality budget
