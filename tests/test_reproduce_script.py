"""scripts/reproduce_chapter5.sh, the chapter-5 grid's runner, with a stand-in `replaycore` on
PATH that records its arguments: every phase issues the sweeps, collects and reports that
docs/reproduction.md describes, and an unknown phase is refused."""

import os
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

from replaycore.cli import build_parser

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "reproduce_chapter5.sh"
pytestmark = pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")


def run(tmp_path, *phases, workers=None):
    log = tmp_path / "calls.txt"
    fake = tmp_path / "bin" / "replaycore"
    fake.parent.mkdir(parents=True, exist_ok=True)
    tree = tmp_path / "scratch_tree.txt"
    # A report of an absolute path (the scratch tree) also records that tree's buffers and
    # which of its PER runs were configured with batch-normalised weights.
    fake.write_text(
        "#!/usr/bin/env bash\n"
        f'printf "%q " "$@" >> {shlex.quote(str(log))}\necho >> {shlex.quote(str(log))}\n'
        'if [ "$1" = report ] && [ "${2:0:1}" = / ]; then\n'
        f'  (cd "$2" && printf "%s\\n" */* && grep -l \'"weight_normalization": "batch"\' */per/*/config.json) > {shlex.quote(str(tree))}\n'
        "fi\n"
    )
    fake.chmod(0o755)
    env = {**os.environ, "PATH": f"{fake.parent}{os.pathsep}{os.environ['PATH']}"}
    if workers is not None:
        env["WORKERS"] = str(workers)
    done = subprocess.run(["bash", str(SCRIPT), *phases], env=env, capture_output=True, text=True)
    calls = [shlex.split(line) for line in log.read_text().splitlines()] if log.exists() else []
    return done, calls


def option(call, name):
    return call[call.index(name) + 1]


def seeds(call):
    """The seeds a recorded sweep runs, read by the real command line (``1`` is a count)."""
    return build_parser().parse_args(call).seeds


def test_every_phase_issues_its_sweeps_collects_and_reports(tmp_path):
    done, calls = run(tmp_path, workers=3)
    assert done.returncode == 0, done.stderr
    sweeps = [c for c in calls if c[0] == "sweep"]
    grid = [c for c in sweeps if "--set" not in c]
    assert all(option(c, "--protocol") == "cpu" and option(c, "--workers") == "3" for c in sweeps)
    # Every (env, buffer) of the grid is swept with the three seeds, into its results tree.
    covered = {
        (env, buffer, option(c, "--out"))
        for c in grid
        if seeds(c) == [0, 1, 2]
        for env in option(c, "--envs").split(",")
        for buffer in option(c, "--buffers").split(",")
    }
    for env in ("simple-crossing", "lava-easy", "lava-hard"):
        assert {(env, b, "results/minigrid") for b in ("uer", "per", "ter", "usr", "usar")} <= covered
    for env in ("freeway", "breakout", "asterix", "space-invaders", "seaquest"):
        assert {(env, b, "results/minatar") for b in ("uer", "per", "ter", "usr", "usar")} <= covered
    # lava-hard runs 500k steps, its pilots (UER and USR, seed 0) first.
    hard = [c for c in grid if "lava-hard" in option(c, "--envs")]
    assert all(option(c, "--steps") == "500000" for c in hard)
    assert option(hard[0], "--buffers") == "uer,usr" and seeds(hard[0]) == [0]
    # The ablation: the TER code's time-out semantics on lava-hard, UER and USR, seed 1 (to set
    # beside the grid's seed-1 runs), in a tree of its own.
    (ablation,) = [c for c in sweeps if "timeout_is_terminal=true" in c]
    assert option(ablation, "--out") == "results/ablations/timeout-terminal"
    assert option(ablation, "--buffers") == "uer,usr" and seeds(ablation) == [1]
    assert option(ablation, "--steps") == "500000"
    # PER as the TER code configures it, three seeds: the three MinAtar games and lava-hard.
    per = [c for c in sweeps if option(c, "--out") == "results/ablations/per-ter-code"]
    assert all(option(c, "--buffers") == "per" and seeds(c) == [0, 1, 2] for c in per)
    for call in per:
        settings = build_parser().parse_args(call).overrides
        assert settings == ['buffer_options={"per":{"eps":0.01}}', "priority_error_max=1", "weight_normalization=batch"]
    assert [option(c, "--envs") for c in per] == ["breakout,asterix,space-invaders", "lava-hard"]
    assert option(per[1], "--steps") == "500000"
    collected = {c[1] for c in calls if c[0] == "collect"}
    assert collected == {
        "results/minigrid",
        "results/minatar",
        "results/ablations/timeout-terminal",
        "results/ablations/per-ter-code",
    }
    reports = [c for c in calls if c[0] == "report"]
    assert [(c[1], option(c, "--out")) for c in reports[:3]] == [
        ("results/minigrid", "docs/figures/reproduction/minigrid"),
        ("results/minatar", "docs/figures/reproduction/minatar"),
        ("results/minatar", "docs/figures/reproduction/minatar-freeway-seaquest"),
    ]
    assert "--envs" not in reports[0]
    assert option(reports[1], "--envs") == "breakout,asterix,space-invaders"
    assert option(reports[2], "--envs") == "freeway,seaquest"
    # Claim 3 with the TER code's PER reads a scratch tree, removed once the report is written.
    merged = reports[3]
    assert option(merged, "--envs") == "breakout,asterix,space-invaders"
    assert option(merged, "--out") == "docs/figures/reproduction/minatar-per-ter-code"
    assert not Path(merged[1]).exists()
    listed = (tmp_path / "scratch_tree.txt").read_text().split()
    repo = SCRIPT.parents[1]
    for game in ("breakout", "asterix", "space-invaders"):
        expected = {b for b in ("uer", "ter", "usr", "usar") if (repo / "results/minatar" / game / b).is_dir()}
        if (repo / "results/ablations/per-ter-code" / game / "per").is_dir():
            expected.add("per")
        assert {
            entry.split("/")[1] for entry in listed if entry.startswith(f"{game}/") and entry.count("/") == 1
        } == expected
    # Every PER run in it is the ablation's (the grid's PER configs carry no batch normalisation).
    per_runs = {
        str(p.relative_to(repo / "results/ablations/per-ter-code"))
        for p in (repo / "results/ablations/per-ter-code").glob("*/per/*/config.json")
        if p.parts[-4] in ("breakout", "asterix", "space-invaders")
    }
    assert {entry for entry in listed if entry.endswith("config.json")} == per_runs
    plot, per_plot = [c for c in calls if c[0] == "plot"]
    assert per_plot[1:6] == [
        "results/minatar/breakout/per",
        "results/minatar/asterix/per",
        "results/minatar/space-invaders/per",
        "results/minigrid/lava-hard/per",
        "results/ablations/per-ter-code",
    ]
    assert option(per_plot, "--out") == "docs/figures/reproduction/per-ter-code"
    assert plot[1:4] == [
        "results/minigrid/lava-hard/uer/seed_1",
        "results/minigrid/lava-hard/usr/seed_1",
        "results/ablations/timeout-terminal",
    ]
    assert option(plot, "--out") == "docs/figures/reproduction/timeout-terminal"
    assert option(plot, "--threshold") == "300"  # "first step >= 300": the step it solved lava-hard


def test_phases_run_alone_and_an_unknown_phase_is_refused(tmp_path):
    done, calls = run(tmp_path, "report")
    assert done.returncode == 0 and [c[0] for c in calls] == ["report"] * 4 + ["plot", "plot"]
    done, calls = run(tmp_path / "unknown", "lava")
    assert done.returncode == 2 and not calls
    assert "unknown phase 'lava'" in done.stderr
