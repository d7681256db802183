"""From a sweep to the report: settings-aware grouping, ``collect`` and ``report``."""

import csv
import json
import shutil

import numpy as np
import pytest

from replaycore.study.analysis.distributions import describe
from replaycore.study.cli import main
from replaycore.study.dqn.replay_counts import load_replay_counts
from replaycore.study.experiments.report import code_of
from replaycore.study.experiments.results import Curve, seed_bands

STEPS = np.array([0, 10])


def curve(buffer, seed, returns, **settings):
    return Curve("e", buffer, seed, STEPS, np.asarray(returns, dtype=float), True, settings)


def test_runs_that_differ_in_more_than_the_seed_are_not_averaged():
    curves = [
        curve("usr", 0, [0, 2], **{"config.lr": 0.1}),
        curve("usr", 1, [0, 4], **{"config.lr": 0.1}),
        curve("usr", 0, [0, 8], **{"config.lr": 0.2}),
        curve("uer", 0, [0, 1], **{"config.lr": 0.1}),
    ]
    bands = {(b.buffer, b.variant): b for b in seed_bands(curves)}
    assert set(bands) == {("usr", "lr=0.1"), ("usr", "lr=0.2"), ("uer", "lr=0.1")}
    np.testing.assert_array_equal(bands[("usr", "lr=0.1")].mean, [0, 3])
    assert bands[("usr", "lr=0.1")].seeds == (0, 1) and bands[("usr", "lr=0.2")].seeds == (0,)
    # One setting per env: nothing to tell apart, no variant.
    assert [b.variant for b in seed_bands(curves[:2])] == [""]


def test_an_integer_and_an_equal_float_are_one_setting():
    # An older config.json says priority_error_max 1, a newer one 1.0: the runs are averaged
    # together, and the PER and TER bands carry no variant.
    curves = [
        curve("per", 0, [0, 2], **{"config.priority_error_max": 1}),
        curve("per", 1, [0, 4], **{"config.priority_error_max": 1.0}),
        curve("ter", 0, [0, 1], **{"config.priority_error_max": 1.0}),
    ]
    bands = seed_bands(curves)
    assert [(b.buffer, b.variant, len(b.seeds)) for b in bands] == [("per", "", 2), ("ter", "", 1)]


def test_a_variant_names_only_the_settings_its_runs_have():
    # PER's eps is absent from UER's runs: UER's label names what it has, not "eps=None", and
    # eps, read by PER's runs alone, holds one value among them, so it tells no band apart.
    curves = [
        curve("per", 0, [0, 1], **{"config.eps": 0.01, "config.lr": 0.1}),
        curve("uer", 0, [0, 1], **{"config.lr": 0.2}),
        curve("per", 0, [0, 1], **{"config.eps": 0.02, "config.lr": 0.1}),
    ]
    assert {b.buffer: b.variant for b in seed_bands(curves[:2])} == {"per": "lr=0.1", "uer": "lr=0.2"}
    assert sorted(b.variant for b in seed_bands(curves) if b.buffer == "per") == [
        "eps=0.01, lr=0.1",
        "eps=0.02, lr=0.1",
    ]


def test_plot_warns_when_an_env_holds_several_settings(tmp_path, capsys):
    import json

    for name, lr in (("a", 0.1), ("b", 0.2)):
        run = tmp_path / name
        run.mkdir()
        (run / "config.json").write_text(json.dumps({"env": "e", "buffer": "uer", "seed": 0, "config": {"lr": lr}}))
        (run / "metrics.csv").write_text("step,eval_return\n10,1.0\n")  # one evaluation: drawn as a marker
        (run / "done.json").write_text("{}")
    assert main(["plot", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path)]) == 0  # two sweeps
    captured = capsys.readouterr()
    assert "2 different settings" in captured.err and "lr=0.1 | lr=0.2" in captured.err
    assert "uer (lr=0.1)" in captured.out and "uer (lr=0.2)" in captured.out
    assert main(["report", str(tmp_path), "--out", str(tmp_path / "report")]) == 2
    assert "expected one setting per environment and buffer" in capsys.readouterr().err
    assert not (tmp_path / "report").exists()
    for name in ("a", "b"):
        (tmp_path / name / "done.json").unlink()  # unfinished runs are not reported
    assert main(["report", str(tmp_path), "--out", str(tmp_path / "report")]) == 2
    assert "no finished run" in capsys.readouterr().err


def test_report_takes_buffers_of_different_settings_and_says_how_they_differ(tmp_path, capsys):
    # One buffer's ablation beside another buffer's grid runs: one setting per (env, buffer).
    for buffer, lr in (("uer", 0.1), ("per", 0.2), ("usr", 0.1)):
        for seed in (0, 1):
            run = tmp_path / "e" / buffer / f"seed_{seed}"
            run.mkdir(parents=True)
            config = {"env": "e", "buffer": buffer, "seed": seed, "config": {"lr": lr}}
            (run / "config.json").write_text(json.dumps(config))
            (run / "metrics.csv").write_text(f"step,eval_return\n10,{seed}.0\n20,{lr * 10 + seed}\n")
            (run / "done.json").write_text("{}")
    assert main(["report", str(tmp_path), "--out", str(tmp_path / "report")]) == 0
    # Without collect's sampling.csv the sampling figures are skipped, in one line saying why.
    skipped = [line for line in capsys.readouterr().err.splitlines() if line.startswith("report:")]
    assert skipped == [
        f"report: no sampling_<env>.png or sorted_<env>.png for e: they need the sampling.csv that "
        f"`replaycore collect {tmp_path} --out DIR` writes; report DIR"
    ]
    assert not (tmp_path / "report" / "sampling_e.png").exists()
    note = "Settings differ between buffers: e uer, usr (lr=0.1); e per (lr=0.2)."
    summary = (tmp_path / "report" / "summary.md").read_text()
    assert summary.startswith(note)
    rows = {
        line.split("|")[1].strip(): line
        for line in summary.splitlines()
        if line.startswith("| uer") or line.startswith("| per")
    }
    assert "2.5 [2.0, 3.0]" in rows["per"] and "1.5 [1.0, 2.0]" in rows["uer"]  # final mean [min, max]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    pytest.importorskip("torch")
    out = tmp_path_factory.mktemp("sweep")
    args = [
        "sweep",
        "--envs",
        "umaze",
        "--buffers",
        "uer,usr",
        "--seeds",
        "2",
        "--workers",
        "1",
        "--out",
        str(out),
        "--protocol",
        "cpu",
        "--steps",
        "600",
        "--set",
        "learning_starts=100",
        "--set",
        "eval_every=200",
        "--set",
        "eval_episodes=1",
        "--set",
        "checkpoint_every=200",
    ]
    assert main(args) == 0
    return out


def test_collect_keeps_the_small_files_and_reduces_the_counters(sweep, tmp_path, capsys):
    results = tmp_path / "results"
    assert main(["collect", str(sweep), "--out", str(results)]) == 0
    assert "4 new run(s)" in capsys.readouterr().err
    run, source = results / "umaze" / "usr" / "seed_1", sweep / "umaze" / "usr" / "seed_1"
    assert sorted(p.name for p in run.iterdir()) == [
        "config.json",
        "done.json",
        "episodes.csv",
        "metrics.csv",
        "provenance.json",
        "sampling.csv",
        "sorted_counts.csv",
        "speed.json",
    ]
    assert (run / "metrics.csv").read_text() == (source / "metrics.csv").read_text()
    with open(run / "sampling.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert sorted({int(r["step"]) for r in rows}) == [200, 400, 600]  # checkpoints, then the end
    step, counts, _ = load_replay_counts(source / "replay_counts" / "final.npz")
    final_state = next(r for r in rows if r["step"] == "600" and r["kind"] == "state")
    stats = describe(counts["state"], "state")
    assert int(final_state["entries"]) == stats.entries and int(final_state["samples"]) == stats.samples
    assert float(final_state["normalized_entropy"]) == pytest.approx(stats.normalized_entropy, abs=1e-6)
    # The run-length-encoded sorted counts expand back to the sorted counters.
    with open(run / "sorted_counts.csv", newline="") as handle:
        state_rows = [r for r in csv.DictReader(handle) if r["kind"] == "state"]
    expanded = np.repeat([int(r["count"]) for r in state_rows], [int(r["entries"]) for r in state_rows])
    np.testing.assert_array_equal(expanded, np.sort(counts["state"])[::-1])
    # Collecting again adds nothing; a different run at the same place is refused.
    assert main(["collect", str(sweep), "--out", str(results)]) == 0
    assert "0 new run(s)" in capsys.readouterr().err
    (run / "done.json").write_text("{}")
    assert main(["collect", str(sweep), "--out", str(results)]) == 2
    assert "holds another run" in capsys.readouterr().err


def test_collect_in_place_only_adds_the_reduced_files(sweep, tmp_path, capsys):
    runs = tmp_path / "runs"
    shutil.copytree(sweep, runs)
    assert main(["collect", str(runs), "--out", str(runs)]) == 0
    assert "4 new run(s)" in capsys.readouterr().err
    run = runs / "umaze" / "uer" / "seed_0"
    assert (run / "sampling.csv").exists() and (run / "sorted_counts.csv").exists()
    assert (run / "replay_counts" / "final.npz").exists() and (run / "model.pt").exists()  # left as they were
    assert main(["collect", str(runs), "--out", str(runs)]) == 0
    assert "0 new run(s)" in capsys.readouterr().err


def test_report_writes_the_figures_and_tables(sweep, tmp_path, capsys):
    results, out = tmp_path / "results", tmp_path / "report"
    assert main(["collect", str(sweep), "--out", str(results)]) == 0
    assert main(["report", str(results), "--out", str(out)]) == 0
    assert "report: no sampling" not in capsys.readouterr().err  # collect wrote what they need
    runs = (out / "runs.md").read_text().splitlines()
    # header, rule, 4 runs, a blank line and the CPU time of the runs
    assert len(runs) == 2 + 4 + 2 and runs[2].startswith("| umaze | uer | 0 | 600 |")
    # collect kept provenance.json: each run names the code it ran, as its raw run does.
    raw = code_of(sweep / "umaze" / "uer" / "seed_0")
    assert raw != "unrecorded" and runs[2].rstrip().endswith(f"| {raw} |")
    cpu = [
        json.loads((sweep / "umaze" / b / f"seed_{s}" / "speed.json").read_text())["cpu_seconds"]
        for b in ("uer", "usr")
        for s in (0, 1)
    ]
    assert (
        runs[-1] == f"CPU time of the 4 runs with a speed.json: {sum(cpu):,.0f} s ({sum(cpu) / 3600:.1f} core-hours)."
    )
    for name in (
        "curves_umaze.png",
        "sampling_umaze.png",
        "sorted_umaze.png",
        "seeds_auc.png",
        "seeds_late_return.png",
    ):
        assert (out / name).stat().st_size > 5000, name
    table = (out / "summary.md").read_text()
    assert "### umaze" in table and "| uer | 2 | 600 |" in table and "| usr | 2 | 600 |" in table
    with open(out / "summary.csv", newline="") as handle:
        rows = {r["buffer"]: r for r in csv.DictReader(handle)}
    # USR draws states uniformly: its state-sampling entropy is above UER's.
    assert float(rows["usr"]["state_entropy_end"]) > float(rows["uer"]["state_entropy_end"])
    # Of the chapter-5 claims only claim 5 (PER's state sampling, on any env) addresses the
    # U-maze, and it waits for PER's runs.
    claims = (out / "claims.md").read_text()
    assert claims.count("### Claim") == 1 and "### Claim 5" in claims
    assert "**inconclusive**" in claims and "umaze per (0 of 2 seeds finished)" in claims


def test_report_restricts_to_the_named_envs(sweep, tmp_path, capsys):
    results, out = tmp_path / "results", tmp_path / "report"
    assert main(["collect", str(sweep), "--out", str(results)]) == 0
    # A second env in the tree: one run of UER, relabelled.
    other = results / "simple-crossing" / "uer" / "seed_0"
    shutil.copytree(results / "umaze" / "uer" / "seed_0", other)
    config = json.loads((other / "config.json").read_text())
    (other / "config.json").write_text(json.dumps({**config, "env": "simple-crossing"}))
    assert main(["report", str(results), "--out", str(out), "--envs", "umaze"]) == 0
    assert (out / "curves_umaze.png").exists() and not (out / "curves_simple-crossing.png").exists()
    assert "simple-crossing" not in (out / "summary.md").read_text() + (out / "runs.md").read_text()
    assert "4 runs with a speed.json" in (out / "runs.md").read_text()
    capsys.readouterr()
    # Without --envs both are reported; an env with no finished run there is refused by name.
    assert main(["report", str(results), "--out", str(tmp_path / "all")]) == 0
    assert (tmp_path / "all" / "curves_simple-crossing.png").exists()
    assert main(["report", str(results), "--out", str(tmp_path / "bad"), "--envs", "umaze,breakout"]) == 2
    error = capsys.readouterr().err
    assert "envs:" in error and "got breakout" in error and "simple-crossing, umaze" in error


def test_report_seeds_sets_what_each_claim_needs(sweep, tmp_path, capsys):
    # A grid still running: the tree's 2 UER and USR seeds are all it has, but 5 are planned.
    results = tmp_path / "results"
    assert main(["collect", str(sweep), "--out", str(results)]) == 0
    assert main(["report", str(results), "--out", str(tmp_path / "planned"), "--seeds", "5"]) == 0
    claims = (tmp_path / "planned" / "claims.md").read_text()
    assert "umaze per (0 of 5 seeds finished)" in claims and "umaze usr (2 of 5 seeds finished)" in claims
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:
        main(["report", str(results), "--out", str(tmp_path / "bad"), "--seeds", "0"])
    assert exit_info.value.code == 2 and "--seeds: expected a positive integer, got '0'" in capsys.readouterr().err


def test_runs_name_the_code_they_ran_and_the_report_notes_several_versions(tmp_path):
    from replaycore.study.experiments.report import code_note, code_of

    old, clean, resumed = (tmp_path / name for name in ("old", "clean", "resumed"))
    for run in (old, clean, resumed):
        run.mkdir()
    entry = {"from_step": 0, "replaycore": "0.1.0", "git_commit": "a" * 40, "git_clean": True}
    (clean / "provenance.json").write_text(json.dumps([entry]))
    later = {**entry, "from_step": 50_000, "git_commit": "b" * 40, "git_clean": False}
    (resumed / "provenance.json").write_text(json.dumps([entry, later]))
    assert code_of(old) == "unrecorded"
    assert code_of(clean) == "aaaaaaaaaa"
    assert code_of(resumed) == "aaaaaaaaaa then bbbbbbbbbb+changes"
    assert code_note([clean]) == ""
    assert code_note([old, clean, clean]).startswith("Runs from 2 code versions")


def test_buffers_with_priorities_are_named_by_their_per_settings(tmp_path):
    import numpy as np

    from replaycore.study.experiments.plots import plot_buffer_panels
    from replaycore.study.experiments.protocols import config_for
    from replaycore.study.experiments.report import buffer_names
    from replaycore.study.experiments.results import Curve, flatten, seed_bands

    def curve(buffer, protocol, seed=0):
        config = config_for(protocol, "breakout", buffer).to_dict()
        own = config["buffer_options"].get(buffer)
        config["buffer_options"] = {buffer: own} if own else {}  # as a run's description reads
        steps = np.array([10_000, 20_000])
        settings = flatten({"config": config, "protocol": protocol})
        return Curve("breakout", buffer, seed, steps, steps / 1e4 + seed, True, settings)

    curves = [curve("uer", "cpu"), curve("per", "cpu"), curve("ter", "cpu-schaul"), curve("usr", "cpu")]
    assert buffer_names(curves) == {
        "uer": "UER",
        "per": "PER (TER code)",
        "ter": "TER (Schaul et al.)",
        "usr": "USR",
    }
    bands = seed_bands(curves + [curve("uer", "cpu", seed=1)])
    path = plot_buffer_panels(bands, tmp_path / "curves.png", names=buffer_names(curves))
    assert path.stat().st_size > 0
    with pytest.raises(ValueError, match="one band per buffer of one environment"):
        plot_buffer_panels(bands + bands[:1], tmp_path / "twice.png")


def test_a_curve_of_a_few_close_returns_keeps_a_readable_y_range():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from replaycore.study.experiments.plots import _keep_a_minimum_span

    figure, axis = plt.subplots()
    axis.plot([10_000, 20_000], [-324.0, -328.0])
    _keep_a_minimum_span(axis)
    low, high = axis.get_ylim()
    assert high - low >= 0.05 * 328 and low < -328 and high > -324
    plt.close(figure)


def test_late_loss_is_the_second_half_mean_and_the_table_divides_by_uers(tmp_path):
    from replaycore.study.experiments.losses import late_loss, loss_markdown
    from replaycore.study.experiments.results import load_curves

    def run(name, buffer, seed, losses):
        path = tmp_path / name
        path.mkdir()
        (path / "config.json").write_text(json.dumps({"env": "e", "buffer": buffer, "seed": seed}))
        rows = "".join(f"{10 * (i + 1)},0.0,{loss}\n" for i, loss in enumerate(losses))
        (path / "metrics.csv").write_text("step,eval_return,loss_mean\n" + rows)
        (path / "done.json").write_text("{}")

    # Steps 10..40: the second half is steps 30 and 40 (step > 20); a blank loss is skipped.
    run("u0", "uer", 0, [9.0, 9.0, 1.0, 3.0])  # late loss 2
    run("u1", "uer", 1, [0.0, 0.0, 4.0, 4.0])  # 4: UER's mean is 3
    run("p0", "per", 0, [5.0, 5.0, 0.3, ""])  # 0.3 = 0.1 x UER's
    run("p1", "per", 1, [5.0, 5.0, 0.6, 0.6])  # 0.2 x
    curves = sorted(load_curves(tmp_path), key=lambda c: (c.buffer != "uer", c.seed))
    assert late_loss(curves[0]) == pytest.approx(2.0)
    assert late_loss(Curve("e", "uer", 0, STEPS, np.zeros(2), True)) is None  # no loss logged
    table = loss_markdown(curves)
    assert "| e | uer | 2 | 1.00 [0.67, 1.33] (3) |" in table
    assert "| e | per | 2 | 0.15 [0.10, 0.20] |" in table
    assert loss_markdown(curves[2:]) == ""  # no UER: nothing to divide by
