"""The zero-shot reach benchmark's table: a column per designer it measured."""

from pathlib import Path

from script_modules import load_script

ROOT = Path(__file__).resolve().parents[1]


def figures(search: int, lookahead: int) -> dict:
    rate = {"cases": 5, "success_rate": 0.2}
    searched = {name: {"cases": 5, "success_rate": 0.6}
                for name in load_script("benchmarks/zero_shot_reach.py").searchers(search,
                                                                                   lookahead)}
    return {"search": search, "lookahead": lookahead, "by_blocks": {"9": {
        "bins": [{"bin_l": [3.5, 4.0], "policy": rate, **searched}],
        "headline_3.5_4.5_l": {"policy": rate, **searched}}}}


def test_a_lookahead_run_has_its_column_and_headline():
    table = load_script("benchmarks/zero_shot_reach.py").table(figures(0, 8)).splitlines()
    assert table[0] == "| gap (l) | 9 blocks, policy | 9 blocks, policy + lookahead 8 |"
    assert table[2] == "| 3.5–4 | 20 % | 60 % |"
    assert table[3] == "| **3.5–4.5** | **20 %** | **60 %** |"


def test_both_searches_and_a_run_from_before_lookahead_existed():
    module = load_script("benchmarks/zero_shot_reach.py")
    both = module.table(figures(8, 8)).splitlines()[0]
    assert both.endswith("9 blocks, policy + search 8 | 9 blocks, policy + lookahead 8 |")
    older = figures(8, 0)
    del older["lookahead"]  # docs/results/zero_shot_reach.json has no such key
    assert "lookahead" not in module.table(older)
