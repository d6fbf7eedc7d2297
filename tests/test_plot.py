"""Learning curves: which runs form one curve, and both figure sets from progress files."""

import csv
import json

import pytest

from bridgecraft.agents.plot import FIGURE_SETS, plot_runs, run_label


def fake_run(path, config, columns, rows=6):
    path.mkdir(parents=True)
    (path / "config.json").write_text(json.dumps(
        {"algo": "ppg", "arch": "shared", "length_scale": 20, **config}))
    with (path / "progress.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=["iteration", "env_steps", *columns])
        writer.writeheader()
        for i in range(1, rows + 1):
            # Evaluations are periodic: every other row leaves them empty.
            writer.writerow({"iteration": i, "env_steps": 1000 * i,
                             **{c: (i / rows if c.startswith("episode") or i % 2 == 0 else "")
                                for c in columns}})
    return path


def test_runs_differing_in_reward_or_memory_are_separate_curves(tmp_path):
    quality = {"task": {"c_mat": 1.0, "c_level": 0.5, "level_tolerance": 0.01}}
    paper = run_label(fake_run(tmp_path / "a", {"seed": 0}, []))
    assert paper == run_label(fake_run(tmp_path / "b", {"seed": 1}, []))  # seeds: one curve
    level = run_label(fake_run(tmp_path / "c", quality, []))
    memory = run_label(fake_run(tmp_path / "d", {**quality, "memory_reset_prob": 0.5}, []))
    assert len({paper, level, memory}) == 3
    assert "c_level=0.5" in level and "level_tolerance" not in level
    assert memory.endswith("memory 0.5")


def test_design_quality_figures_from_new_and_old_runs(tmp_path):
    new_columns = [key for key, *_ in FIGURE_SETS["design-quality"]]
    old_columns = [key for key, *_ in FIGURE_SETS["paper"]]  # no design-quality columns
    runs = [fake_run(tmp_path / "new", {"memory_reset_prob": 0.5}, new_columns),
            fake_run(tmp_path / "old", {}, old_columns)]
    for figures in FIGURE_SETS:
        out = plot_runs(runs, tmp_path / f"{figures}.png", figures=figures)
        assert out.stat().st_size > 10_000


def test_unknown_figure_set_is_refused(tmp_path):
    run = fake_run(tmp_path / "run", {}, [])
    with pytest.raises(ValueError, match="figures must be one of .*'quality'"):
        plot_runs([run], tmp_path / "x.png", figures="quality")


def test_a_task_field_at_its_default_or_a_length_draw_labels_as_expected(tmp_path):
    explicit = run_label(fake_run(tmp_path / "a", {"task": {"c_mat": 0.1}}, []))
    assert explicit == run_label(fake_run(tmp_path / "b", {}, []))  # 0.1 is the paper's
    sized = run_label(fake_run(tmp_path / "c", {"task": {"block_length_choices":
                                                         [0.08, 0.12, 0.16]}}, []))
    assert sized.endswith("block_length_choices=[0.08,0.12,0.16]")
