"""scripts/usr_collapse_branches.py: a branch that changes nothing is the uninterrupted run,
and the UER branch keeps the trunk's live transitions under their indices."""

import json

import numpy as np
import pytest
from paths import script

pytest.importorskip("torch")
pytest.importorskip("minigrid")

AT, STEPS, EVERY = 5_400, 5_800, 200  # the cpu protocol learns from step 5,000


@pytest.fixture(scope="module")
def branches():
    return script("usr_collapse_branches")


def test_the_unchanged_branch_is_the_uninterrupted_run(branches, tmp_path, one_torch_thread):
    import replaycore as rc
    from replaycore.study.dqn import train

    trunk = branches.trunk(tmp_path, 0, AT, STEPS, EVERY)
    assert json.loads((trunk / "config.json").read_text())["buffer"] == "usr"
    probe_csv = branches.branch(tmp_path, "unchanged", 0, AT, STEPS, EVERY)
    plain = tmp_path / "plain"
    train("lava-hard", "usr", branches._config("usr", STEPS, AT), out_dir=plain, seed=0, progress=False)
    for name in ("metrics.csv", "episodes.csv"):
        assert (probe_csv.parent / name).read_text() == (plain / name).read_text()
    record = json.loads((probe_csv.parent / "config.json").read_text())
    assert record["branch"] == {"of": str(trunk), "at_step": AT, "change": "unchanged"}

    # The UER branch starts from the trunk's live transitions, index for index.
    stored = rc.load(trunk / "checkpoint" / "buffer.rcb")
    branches._switch_buffer_to_uer(trunk, 0)
    switched = rc.load(trunk / "checkpoint" / "buffer.rcb")
    assert switched.name == "uer" and switched.total_added == stored.total_added == AT
    index = np.arange(stored.oldest_index, stored.total_added)
    for a, b in zip(stored.get(index), switched.get(index)):
        np.testing.assert_array_equal(a, b)


def test_the_branch_step_must_lie_inside_the_run(branches, tmp_path):
    with pytest.raises(ValueError, match="at: expected a step between 0 and steps"):
        branches.trunk(tmp_path, 0, 600_000, 500_000, EVERY)


def test_the_table_summarises_each_window_of_a_run(branches, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "episodes.csv").write_text("step,episode,return,length\n10,1,300,10\n20,2,-324,10\n60000,3,5,4\n")
    (run / "metrics.csv").write_text("step,eval_return\n50000,-100\n40000,-200\n100000,7\n")
    (run / "probe.csv").write_text("from_step,q_abs,q_max,loss\n0,1.0,2.0,0.5\n10000,3.0,9.0,0.25\n50000,4.0,4.5,0.1\n")
    lines = branches.table({"r": run}, 0, 100_000).splitlines()
    assert lines[2] == "| r | 0k–50k | 0.50 | -150.0 | 2.00 | 9.00 | 0.3750 |"
    assert lines[3] == "| r | 50k–100k | 1.00 | 7.0 | 4.00 | 4.50 | 0.1000 |"
    assert len(lines) == 4
