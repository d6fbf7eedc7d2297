"""CLI smoke tests and bad input: one clear line, exit status 2, no traceback."""

import argparse
import json
import subprocess
import sys

import imageio.v3 as iio
import pytest

from bridgecraft.cli import build_parser, main
from bridgecraft.config import TaskConfig
from bridgecraft.designers import policy


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "bridgecraft.cli", *args], capture_output=True,
                          text=True, timeout=300)


def test_design_json(capsys):
    assert main(["design", "--width", "0.22", "--designer", "oracle", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("width", "designer", "success", "blocks_used", "flatness", "instructions"):
        assert key in out
    assert out["success"] and out["blocks_used"] == 3 and out["designer"] == "oracle"
    assert out["instructions"][0] == {"block": 0, "y": 0.0, "z": 0.06, "angle": 90.0}
    # The finished bridge's reward per step: built (0.05 + 0.1), flat, 3 of 7 blocks used.
    assert out["final_step_reward"] == pytest.approx(
        0.05 + 0.1 + 1.5 * out["flatness"] + 0.1 * (1 - 3 / 7))


@pytest.mark.slow
def test_build_json_says_which_design_the_arm_built(capsys):
    assert main(["build", "--width", "0.075", "--designer", "oracle", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # Only the policy's designs are checked and replaced (designers/choice.py).
    assert out["choice"] == {"designer": "oracle", "source": "own", "tolerant": None,
                             "designs_tried": 1, "design_blocks": 1}
    assert out["success"] and out["blocks_used"] == 1 and len(out["structure"]) == 1


def test_design_writes_image_and_video(tmp_path, capsys):
    image, video = tmp_path / "a" / "b.png", tmp_path / "c.gif"
    assert main(["design", "--width", "0.32", "--designer", "oracle", "--image", str(image),
                 "--video", str(video)]) == 0
    assert "built with 5 blocks" in capsys.readouterr().out
    assert iio.imread(image).shape == (480, 640, 3)
    assert iio.imread(video, index=None).shape[0] == 6  # initial frame + one per instruction


def test_design_mp4(tmp_path):
    video = tmp_path / "d.mp4"
    assert main(["design", "--width", "0.10", "--designer", "oracle", "--video",
                 str(video)]) == 0
    assert video.stat().st_size > 1000


@pytest.mark.parametrize("args, message", [
    (["--width", "0"], "must be in (0, 0.48] m"),
    (["--width", "0.9"], "got 0.9"),
    (["--width", "wide"], "must be a number"),
    (["--width", "0.2", "--designer", "magic"], "unknown designer 'magic'; valid: oracle"),
    (["--width", "0.2", "--image", "x.jpg"], "must end in one of .png"),
    (["--width", "0.2", "--video", "x.avi"], ".gif, .mp4"),
])
def test_bad_input_is_one_line(args, message, tmp_path):
    result = run_cli("design", *args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert "Traceback" not in result.stderr
    assert result.stdout == ""


@pytest.mark.parametrize("args, given", [
    (["--designer", "oracle"], "got --designer oracle"),
    (["--blueprint", "b.json"], "got --blueprint"),
])
def test_as_designed_is_refused_where_nothing_is_checked(args, given, capsys):
    assert main(["build", "--width", "0.2", "--as-designed", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith(f"--as-designed applies to --designer policy only, {given}"), err


def test_build_passes_the_policy_and_the_flag_to_the_choice(monkeypatch, capsys):
    from bridgecraft.designers import choice as design_choice

    seen = []

    def choose(width, center, checkpoint, as_designed, seed, lookahead=0):
        seen.append((width, center, checkpoint, as_designed, seed, lookahead))
        raise ValueError("stop here")  # reported as bad input, before any build

    monkeypatch.setattr(design_choice, "choose_policy_design", choose)
    for flags, as_designed, lookahead in (([], False, 0), (["--as-designed"], True, 0),
                                          (["--lookahead", "4", "--as-designed"], True, 4)):
        assert main(["build", "--width", "0.2", "--center", "0.01", "--seed", "3",
                     *flags]) == 2
        assert seen.pop() == (0.2, 0.01, policy.shipped_model_path(), as_designed, 3,
                              lookahead)
    assert "stop here" in capsys.readouterr().err


@pytest.mark.parametrize("flags, given", [(["--designer", "oracle"], "--designer oracle"),
                                          (["--blueprint", "plan.json"], "--blueprint")])
def test_build_lookahead_searches_the_policy_only(flags, given, capsys):
    assert main(["build", "--width", "0.2", "--lookahead", "4", *flags]) == 2
    assert f"--lookahead applies to --designer policy only, got {given}" in capsys.readouterr().err


def test_bad_path_writes_nothing(tmp_path):
    image = tmp_path / "dir_instead"
    image.mkdir()
    result = run_cli("design", "--width", "0.2", "--image", str(image) + "/", "--json")
    assert result.returncode == 2 and result.stdout == ""


def test_design_uses_the_shipped_model_by_default(capsys):
    assert main(["design", "--width", "0.10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["designer"] == "policy" and len(out["instructions"]) == TaskConfig().horizon


def test_missing_shipped_model_is_one_clear_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(policy, "shipped_model_path", lambda: tmp_path / "gone.pt")
    assert main(["design", "--width", "0.10"]) == 2
    assert "gone.pt is missing; pass --checkpoint PATH or --designer oracle" in (
        capsys.readouterr().err)


@pytest.mark.parametrize("command, designer", [
    ("design", "oracle"), ("design", "policy"), ("build", "oracle"),
])
def test_a_valley_off_the_action_grid_is_refused_for_every_designer(command, designer):
    """The oracle once refused it in its own words and the policy ran a failed episode: now
    the environment refuses it before any designer starts."""
    result = run_cli(command, "--width", "0.22", "--center", "5", "--designer", designer)
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert "center 5.0 m" in lines[0] and "y range [-0.35, 0.35] m" in lines[0]
    assert "center must be in [-0.240, 0.240] m" in lines[0]


def test_a_valley_on_the_grid_edge_is_designed(capsys):
    assert main(["design", "--width", "0.22", "--center", "0.24", "--designer", "oracle",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["center"] == 0.24


@pytest.fixture
def fake_training(monkeypatch):
    """Stands in for the training run: records its configuration."""
    seen = []

    def train(config, out, **kwargs):
        seen.append(config)
        return {"iterations": 0}

    monkeypatch.setattr("bridgecraft.agents.train.train", train)
    return seen


def test_train_workers_0_steps_the_environments_in_process(fake_training, tmp_path, capsys):
    assert main(["train", "--out", str(tmp_path / "run"), "--workers", "0"]) == 0
    assert fake_training.pop().workers == 0
    train = dict(_subparsers(build_parser()))["train"]
    workers = next(a for a in train._actions if "--workers" in a.option_strings)
    assert "0 to step every environment in this process" in workers.help


@pytest.mark.parametrize("workers", ["-1", "33"])
def test_train_workers_out_of_range_is_refused(workers, fake_training, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--out", str(out), "--workers", workers]) == 2
    assert f"--workers must be in [0, 32] (0: in this process; at most --num-envs), got " \
           f"{workers}" in capsys.readouterr().err
    assert not fake_training and not out.exists()


def test_evaluate_without_checkpoint_evaluates_the_shipped_model(capsys):
    assert main(["evaluate", "--episodes", "2", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["checkpoint"] == str(policy.shipped_model_path())
    assert figures["cases"] == "hard"


def _subparsers(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield name, sub
                for subname, subsub in _subparsers(sub):
                    yield f"{name} {subname}", subsub


def test_every_option_of_every_command_has_help():
    missing = [f"{name} {action.option_strings or action.dest}"
               for name, sub in _subparsers(build_parser()) for action in sub._actions
               if not isinstance(action, (argparse._HelpAction, argparse._SubParsersAction))
               and not action.help]
    assert len(list(_subparsers(build_parser()))) == 10
    assert not missing, missing


@pytest.mark.slow
def test_demo_designs_three_and_builds_one(tmp_path, capsys):
    """The README's main job: the shipped policy designs the paper's three bridges (the
    oracle's design is shown beside any that does not stand) and the arm builds the policy's
    own 22 cm design (the oracle's too if that does not stand built)."""
    assert main(["demo", "--out", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    for stem in ("bridge_10cm", "bridge_22cm", "bridge_32cm", "robot_build_22cm"):
        assert {f"{stem}.png", f"{stem}.gif"} <= names
    out = capsys.readouterr().out
    designs = [line for line in out.splitlines() if line.startswith("width")]
    assert sum("policy:" in line for line in designs) == 3
    # One design line per width, and one more for each oracle design shown beside a policy's
    # that does not stand (the arm's fallback to the oracle's design prints no design line).
    fallbacks = out.count("the policy's bridge does not stand; the oracle's:")
    assert out.count("built with") + out.count("FAILED with") == 3 + fallbacks
    assert "BUILT by the arm" in out
    first_build = next(line for line in out.splitlines() if "by the arm" in line)
    assert "(policy's design)" in first_build  # its own design, not a fallback


@pytest.mark.slow
def test_bench_env_smoke():
    result = run_cli("bench", "env", "--seconds", "0.5", "--workers", "1", "--json")
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout)
    for key in ("oracle_env_steps_per_s", "random_env_steps_per_s", "raw_physics_steps_per_s",
                "oracle_mean_settle_steps", "random_mean_settle_steps"):
        assert figures[key] > 0


def test_design_search_plays_the_best_of_the_policys_designs(capsys):
    assert main(["design", "--width", "0.22", "--search", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["designer"] == "search" and out["success"]
    assert len(out["instructions"]) == TaskConfig().horizon


@pytest.mark.parametrize("args, message", [
    (["--search", "2", "--designer", "oracle"], "--search applies to the deterministic policy"),
    (["--search", "2", "--stochastic"], "--search applies to the deterministic policy"),
    (["--search", "65"], "must be in [0, 64], got 65"),
])
def test_bad_search_is_one_line(args, message, capsys):
    assert main(["design", "--width", "0.22", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("args", [
    ["design", "--width", "0.2", "--designer", "oracle", "--seed", "-1"],
    ["build", "--width", "0.2", "--designer", "oracle", "--seed", "-1"],
    ["train", "--out", "never-written", "--seed", "-1"],
    ["ablation", "--out", "never-written", "--seeds", "0", "-1"],
])
def test_a_negative_seed_is_one_line(args, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "must be >= 0, got -1" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "never-written").exists()
