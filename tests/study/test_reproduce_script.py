"""scripts/reproduce_chapter5.sh, the chapter-5 grid's runner, with a stand-in `replaycore` on
PATH that records its arguments: every phase issues the sweeps, collects and reports that
docs/reproduction.md describes, and an unknown phase is refused."""

import os
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

from replaycore.study.cli import build_parser
from paths import ROOT

SCRIPT = ROOT / "scripts" / "reproduce_chapter5.sh"
pytestmark = pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")


def run(tmp_path, *phases, workers=None):
    log = tmp_path / "calls.txt"
    fake = tmp_path / "bin" / "replaycore"
    fake.parent.mkdir(parents=True, exist_ok=True)
    tree = tmp_path / "scratch_tree.txt"
    # A report of an absolute path (the scratch tree) also records that tree's buffers, which
    # of its PER runs were configured with batch-normalised weights, and (every such report)
    # its run folders.
    fake.write_text(
        "#!/usr/bin/env bash\n"
        f'printf "%q " "$@" >> {shlex.quote(str(log))}\necho >> {shlex.quote(str(log))}\n'
        'if [ "$1" = report ] && [ "${2:0:1}" = / ]; then\n'
        f'  (cd "$2" && printf "%s\\n" */* && grep -l \'"weight_normalization": "batch"\' */per/*/config.json || true) > {shlex.quote(str(tree))}\n'
        f'  (cd "$2" && printf "%s\\n" */*/*) >> {shlex.quote(str(tmp_path / "scratch_seeds.txt"))}\n'
        "fi\n"
    )
    fake.chmod(0o755)
    # `python` records its arguments too, so the report phase's copy into docs/ leaves the
    # repository alone.
    python = fake.parent / "python"
    python.write_text(
        f'#!/usr/bin/env bash\nprintf "%q " python "$@" >> {shlex.quote(str(log))}\necho >> {shlex.quote(str(log))}\n'
    )
    python.chmod(0o755)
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
    grid = [c for c in sweeps if option(c, "--out") in ("results/minigrid", "results/minatar")]
    assert all(option(c, "--workers") == "3" for c in sweeps)
    assert all(option(c, "--protocol") == "cpu" and "--set" not in c for c in grid)
    # Every (env, buffer) of the grid is swept with three seeds (lava-hard five), into its tree.
    covered = {
        (env, buffer, option(c, "--out"), len(seeds(c)))
        for c in grid
        for env in option(c, "--envs").split(",")
        for buffer in option(c, "--buffers").split(",")
    }
    buffers = ("uer", "per", "ter", "usr", "usar")
    for env in ("simple-crossing", "lava-easy"):
        assert {(env, b, "results/minigrid", 3) for b in buffers} <= covered
    assert {("lava-hard", b, "results/minigrid", 5) for b in buffers} <= covered
    for env in ("freeway", "breakout", "asterix", "space-invaders", "seaquest"):
        assert {(env, b, "results/minatar", 3) for b in buffers} <= covered
    # lava-hard runs 500k steps, its pilots (UER and USR, seed 0) first.
    hard = [c for c in grid if "lava-hard" in option(c, "--envs")]
    assert all(option(c, "--steps") == "500000" for c in hard)
    assert option(hard[0], "--buffers") == "uer,usr" and seeds(hard[0]) == [0]
    # The time-out ablation: the TER code's semantics on lava-hard, UER and USR, seed 1 (beside
    # the grid's seed-1 runs), in a tree of its own.
    (ablation,) = [c for c in sweeps if "timeout_is_terminal=true" in c]
    assert option(ablation, "--out") == "results/ablations/timeout-terminal"
    assert option(ablation, "--buffers") == "uer,usr" and seeds(ablation) == [1]
    assert option(ablation, "--steps") == "500000"
    # Schaul et al.'s PER: PER and TER under cpu-schaul, on the three MiniGrid envs and the
    # three first MinAtar games, with no other setting changed.
    schaul = [c for c in sweeps if option(c, "--out") == "results/ablations/per-schaul"]
    assert all(option(c, "--protocol") == "cpu-schaul" and "--set" not in c for c in schaul)
    assert all(option(c, "--buffers") == "per,ter" and seeds(c) == [0, 1, 2] for c in schaul)
    assert ",".join(option(c, "--envs") for c in schaul) == (
        "simple-crossing,lava-easy,lava-hard,breakout,asterix,space-invaders"
    )
    (clip,) = [c for c in sweeps if option(c, "--out") == "results/ablations/per-clip-on-scaled-error"]
    assert option(clip, "--protocol") == "cpu-schaul" and seeds(clip) == [0, 1]
    assert build_parser().parse_args(clip).overrides == [
        'buffer_options={"per":{"eps":0.01}}',
        "priority_error_max=1",
        "weight_normalization=batch",
    ]
    # Claim 1 under the TER code's time-out semantics: every buffer on lava-hard, five seeds, 500k
    # steps, then UER's learning floor on simple-crossing, all under cpu-timeout-terminal.
    terminal = [c for c in sweeps if option(c, "--out") == "results/timeout-terminal"]
    assert all(option(c, "--protocol") == "cpu-timeout-terminal" and "--set" not in c for c in terminal)
    assert [(option(c, "--envs"), option(c, "--buffers"), seeds(c)) for c in terminal] == [
        ("lava-hard", "uer,per,ter,usr,usar", [0, 1, 2, 3, 4]),
        ("simple-crossing", "uer", [0, 1, 2]),
    ]
    assert option(terminal[0], "--steps") == "500000"
    collected = {c[1] for c in calls if c[0] == "collect"}
    assert collected == {
        "results/timeout-terminal",
        "results/minigrid",
        "results/minatar",
        "results/ablations/timeout-terminal",
        "results/ablations/per-schaul",
        "results/ablations/per-clip-on-scaled-error",
    }
    reports = [c for c in calls if c[0] == "report"]
    assert [(c[1], option(c, "--out")) for c in reports[:2]] == [
        ("results/minigrid", "results/reports/minigrid"),
        ("results/minatar", "results/reports/minatar"),
    ]
    # The Schaul ablation reads scratch trees (the grid's runs, its PER and TER replacing the
    # grid's), removed once each report is written.
    merged = reports[2:4]
    assert [option(c, "--out") for c in merged] == [
        "results/reports/per-schaul-minigrid",
        "results/reports/per-schaul-minatar",
    ]
    # The trees the page cites besides the grid, each reported whole (the time-outs-terminal
    # grid only once one of its runs has finished).
    assert [(c[1], option(c, "--out")) for c in reports[4:] if c[1] != "results/timeout-terminal"] == [
        ("results/n-step-3/minigrid", "results/reports/n-step-minigrid"),
        ("results/psr/minigrid", "results/reports/psr-minigrid"),
        ("results/protocol-search/lr3e-4", "results/reports/floor-lr3e-4"),
        ("results/protocol-search/lr1e-3", "results/reports/floor-lr1e-3"),
    ]
    assert all(not Path(c[1]).exists() for c in merged)
    listed = (tmp_path / "scratch_tree.txt").read_text().split()  # the last one: MinAtar's
    repo = SCRIPT.parents[1]
    for game in ("breakout", "asterix", "space-invaders"):
        expected = {p.name for p in (repo / "results/minatar" / game).iterdir() if p.is_dir()}
        expected |= {p.name for p in (repo / "results/ablations/per-schaul" / game).glob("*") if p.is_dir()}
        assert {
            entry.split("/")[1] for entry in listed if entry.startswith(f"{game}/") and entry.count("/") == 1
        } == expected
    # Its PER runs are the ablation's: none has batch-normalised weights.
    assert not [entry for entry in listed if entry.endswith("config.json")]
    # Both scratch trees hold seeds 0-2 of every buffer, as the ablation has, although the
    # grid has five lava-hard seeds.
    runs = (tmp_path / "scratch_seeds.txt").read_text().split()
    assert any(run.startswith("lava-hard/uer/") for run in runs)
    assert {run.split("/")[2] for run in runs} == {"seed_0", "seed_1", "seed_2"}
    # The time-outs-terminal grid's claims need its 5 planned seeds, on lava-hard alone.
    (grid,) = [c for c in reports if c[1] == "results/timeout-terminal"]
    assert option(grid, "--envs") == "lava-hard" and option(grid, "--seeds") == "5"
    assert option(grid, "--out") == "results/reports/timeout-terminal-grid"
    plot, floor = [c for c in calls if c[0] == "plot"]
    # Its learning floor: UER on simple-crossing under both time-out settings.
    assert floor[1:3] == ["results/minigrid/simple-crossing/uer", "results/timeout-terminal/simple-crossing/uer"]
    assert option(floor, "--out") == "results/reports/timeout-terminal-floor" and option(floor, "--threshold") == "300"
    assert plot[1:4] == [
        "results/minigrid/lava-hard/uer/seed_1",
        "results/minigrid/lava-hard/usr/seed_1",
        "results/ablations/timeout-terminal",
    ]
    assert option(plot, "--out") == "results/reports/timeout-terminal"
    assert option(plot, "--threshold") == "300"  # "first step >= 300": the step it solved lava-hard
    # Then the files docs/reproduction.md links are copied into docs/figures/reproduction/.
    assert calls[-1] == ["python", "scripts/docs_figures.py", "reproduction"]


def test_phases_run_alone_and_an_unknown_phase_is_refused(tmp_path):
    done, calls = run(tmp_path, "report")
    assert done.returncode == 0 and [c[0] for c in calls if c[0] != "report"] == ["plot", "plot", "python"]
    assert [c[0] for c in calls[:5]] == ["report"] * 4 + ["plot"]
    done, calls = run(tmp_path / "unknown", "lava")
    assert done.returncode == 2 and not calls
    assert "unknown phase 'lava'" in done.stderr
