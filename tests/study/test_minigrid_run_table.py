"""scripts/minigrid_run_table.py: one row per finished run, and the page's tables are its output."""

import json

import pytest
from paths import ROOT, script


@pytest.fixture(scope="module")
def run_table():
    return script("minigrid_run_table")


def _run(folder, buffer, seed, returns, episodes, done=True, protocol="cpu"):
    run = folder / "lava-hard" / buffer / f"seed_{seed}"
    run.mkdir(parents=True)
    config = {"buffer": buffer, "env": "lava-hard", "seed": seed, "protocol": protocol, "config": {}}
    (run / "config.json").write_text(json.dumps(config))
    rows = "".join(f"{10_000 * (i + 1)},{value}\n" for i, value in enumerate(returns))
    (run / "metrics.csv").write_text("step,eval_return\n" + rows)
    (run / "episodes.csv").write_text(
        "step,episode,return,length\n" + "".join(f"{s},{i},{r},1\n" for i, (s, r) in enumerate(episodes))
    )
    if done:
        (run / "done.json").write_text("{}")


def test_one_row_per_finished_run_in_the_table_order(run_table, tmp_path):
    # Seven evaluations: the late return is the mean of the last five (-10, 300, 310, 5, 0).
    _run(tmp_path, "usr", 0, [-300, 50, -10, 300, 310, 5, 0], [(10_000, 5), (30_000, -1), (40_000, 2), (50_000, -3)])
    _run(tmp_path, "uer", 1, [-300, -200], [(5_000, -1)])
    _run(tmp_path, "uer", 0, [1, 2], [], done=False)  # unfinished: left out
    lines = run_table.table([tmp_path], 300, 20_000).splitlines()
    assert lines[0].endswith("| first evaluation ≥ 300 | training episodes from 20k reaching the goal |")
    assert lines[2:] == [
        "| `cpu` | UER | 1 | -250.0 | -200.0 | -200.0 (20k) | never | none ended |",
        "| `cpu` | USR | 0 | 121.0 | 0.0 | 310.0 (50k) | 40k | 33.3 % |",
    ]
    with pytest.raises(ValueError, match="roots: expected finished runs"):
        run_table.table([tmp_path / "lava-hard" / "uer" / "seed_0"], 300, 0)


def test_the_pages_tables_are_the_scripts_output(run_table):
    page = (ROOT / "docs" / "reproduction.md").read_text()
    grid = run_table.table([ROOT / "results/timeout-terminal/lava-hard"], 300, 300_000)
    floor = run_table.table(
        [ROOT / "results/minigrid/simple-crossing/uer", ROOT / "results/timeout-terminal/simple-crossing"], 300, 0
    )
    assert grid in page and floor in page
