"""The results tables in README.md and docs/ are those scripts/results_tables.py generates
from the committed JSON."""

import subprocess
import sys

from script_modules import ROOT
from script_modules import load_script as load

SCRIPT = ROOT / "scripts" / "results_tables.py"


def load_script():
    return load("scripts/results_tables.py")


def test_pages_are_up_to_date():
    result = subprocess.run([sys.executable, str(SCRIPT), "--check"], cwd=ROOT,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_rendering_is_idempotent_and_check_sees_a_stale_table():
    module = load_script()
    cache: dict[str, str] = {}
    page = (ROOT / "docs" / "results" / "table1.md").read_text()
    once = module.render(page, cache)
    assert module.render(once, cache) == once
    stale = once.replace("0.873 ± 0.058", "0.999 ± 0.000")
    assert stale != once and module.render(stale, cache) == once


def test_a_runs_change_from_the_preset_names_the_task_fields_it_changes():
    import json

    module = load_script()
    config = json.loads((ROOT / "configs" / "design_quality_noise.json").read_text())
    assert module.quality_change(config) == "placement_noise_deg 1.0, placement_noise_m 0.002"
    preset = json.loads((ROOT / "configs" / "design_quality.json").read_text())
    assert module.quality_change(preset) == "the preset"
