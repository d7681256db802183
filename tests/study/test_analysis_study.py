"""The empirical MDP, the tabular learner, the offline study and the ``analyze`` command."""

import argparse
import csv

import numpy as np
import pytest

import replaycore as rc
from replaycore.study.analysis import cli
from replaycore.study.analysis.empirical_mdp import EmpiricalMDP
from replaycore.study.analysis.experience import collect_random_experience
from replaycore.study.analysis.qlearning import TabularQLearner
from replaycore.study.analysis.study import STUDY_SAMPLERS, StudyConfig, study_env
from replaycore.study.envs import make_env


def _chain(length=6):
    """States 0..length-1 on a line; action 1 moves right, action 0 stays; the last step
    right from length-2 ends the episode with reward 10, every other step gives -1."""
    rows = []
    for s in range(length - 1):
        rows.append((s, 0, -1.0, s, False))
        last = s == length - 2
        rows.append((s, 1, 10.0 if last else -1.0, s + 1, last))
    s, a, r, s2, term = (np.array(c) for c in zip(*rows))
    start = s == 0
    return EmpiricalMDP(s.astype(np.uint64), s2.astype(np.uint64), a, r, term, start, num_actions=2)


def test_value_iteration_matches_the_closed_form_on_a_chain():
    mdp = _chain()
    gamma = 0.9
    v = mdp.state_values(mdp.optimal_q(gamma, tol=1e-12))
    # From state k the goal is (4 - k) moves right: V = -(1 + ... + gamma^(3-k)) + gamma^(4-k) * 10.
    for k in range(5):
        steps = 4 - k
        expected = -sum(gamma**i for i in range(steps)) + gamma**steps * 10
        assert v[np.flatnonzero(mdp.keys == k)[0]] == pytest.approx(expected, rel=1e-9)
    assert v[np.flatnonzero(mdp.keys == 5)[0]] == 0.0  # no outgoing data
    assert mdp.deterministic


def test_greedy_rollouts_reach_the_goal_only_with_the_right_values():
    mdp = _chain()
    q_star = mdp.optimal_q(0.9)
    assert mdp.greedy_rollouts(q_star, max_steps=10).tolist() == [True]
    assert mdp.greedy_rollouts(q_star, max_steps=4).tolist() == [False]  # needs 5 steps
    assert mdp.greedy_rollouts(np.zeros_like(q_star), max_steps=50).tolist() == [False]  # ties: stay


def test_tabular_learner_converges_to_the_optimal_values():
    mdp = _chain()
    learner = TabularQLearner(mdp.seen, gamma=0.9, step_size=1.0)
    for _ in range(10):  # full sweeps; 5 suffice to propagate along the chain
        learner.update(mdp.state, mdp.action, mdp.reward, mdp.next_state, mdp.terminated)
    np.testing.assert_allclose(learner.state_values(), mdp.state_values(mdp.optimal_q(0.9, tol=1e-12)), atol=1e-9)


def test_duplicates_in_a_batch_are_averaged_and_unseen_actions_never_bootstrap():
    seen = np.array([[True, False], [True, True]])
    learner = TabularQLearner(seen, gamma=1.0, step_size=0.5)
    learner.q[1] = [-3.0, 5.0]
    learner.q[0, 1] = 100.0  # unseen: must not count as state 0's value
    td = learner.update(
        np.array([1, 1]), np.array([0, 0]), np.array([1.0, 3.0]), np.array([0, 0]), np.array([False, False])
    )
    np.testing.assert_allclose(td, [1.0 + 3.0, 3.0 + 3.0])  # V(0) = Q(0, 0) = 0
    assert learner.q[1, 0] == pytest.approx(-3.0 + 0.5 * 5.0)  # one step of the mean TD
    with pytest.raises(ValueError, match="step_size"):
        TabularQLearner(seen, step_size=0.0)


def test_image_and_symbolic_observations_give_the_same_state_partition():
    """With exact hashing, the 40x40x3 image and the symbolic grid key the same states."""
    image_env, symbolic_env = make_env("lava-easy", seed=4), make_env("lava-easy", seed=4, observation="symbolic")
    image = collect_random_experience(image_env, 600, seed=4)
    symbolic = collect_random_experience(symbolic_env, 600, seed=4)
    assert np.array_equal(image.action, symbolic.action)
    image_keys = rc.ExactHash().encode(image.obs)
    symbolic_keys = rc.ExactHash().encode(symbolic.obs)
    pairs = set(zip(image_keys.tolist(), symbolic_keys.tolist()))
    assert len(pairs) == len(set(image_keys.tolist())) == len(set(symbolic_keys.tolist()))


@pytest.fixture(scope="module")
def umaze_study():
    config = StudyConfig(transitions=4000, batches=600, seed=1, evaluations=6)
    return study_env("umaze", list(STUDY_SAMPLERS), config)


def test_umaze_study_orders_state_entropy_as_designed(umaze_study):
    by_sampler = {r.sampler: r for r in umaze_study.results}
    data = umaze_study.data_state_stats.normalized_entropy
    # UER replays the buffer's own state distribution (eq. 4.25): 38,400 draws over 49 states.
    assert by_sampler["uer"].stats["state"].normalized_entropy == pytest.approx(data, abs=0.01)
    assert by_sampler["usr"].stats["state"].normalized_entropy >= 0.99
    assert by_sampler["usar"].stats["state_action"].normalized_entropy >= 0.99
    assert data < 0.95  # random exploration of the U-maze is skewed
    assert by_sampler["uer"].stats["transition"].normalized_entropy >= 0.98


def test_umaze_study_propagates_values_to_the_start(umaze_study):
    by_sampler = {r.sampler: r for r in umaze_study.results}
    assert umaze_study.experience_summary["solvable_starts"] == 1
    for name in ("uer", "usr", "usar", "psr"):
        result = by_sampler[name]
        assert result.goal_rate[0] == 0.0 and result.goal_rate[-1] == 1.0
        assert result.value_error[0] == pytest.approx(1.0)
        assert result.value_error[-1] < 0.05


def test_register_adds_the_analyze_command():
    parser = argparse.ArgumentParser()
    cli.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["analyze", "--env", "umaze", "--samplers", "usr,uer", "--batches", "3"])
    assert args.run is cli.run and args.samplers == ["usr", "uer"] and args.batches == 3
    with pytest.raises(SystemExit):
        parser.parse_args(["analyze", "--samplers", "usr,usasr"])


def test_cli_smoke_run_writes_the_documented_files(tmp_path, capsys):
    out = tmp_path / "out"
    status = cli.main(
        [
            "--envs",
            "umaze,breakout",
            "--transitions",
            "1500",
            "--batches",
            "60",
            "--buffers",
            "uer,per,ter,usr",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert status == 0
    with open(out / "entropy.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == ["env", "sampler", "kind", "entropy", "normalized_entropy"]
    assert len(rows) == 2 * 4 * 3
    assert {(r["env"], r["sampler"], r["kind"]) for r in rows} == {
        (e, s, k)
        for e in ("umaze", "breakout")
        for s in ("uer", "per", "ter", "usr")
        for k in ("transition", "state", "state_action")
    }
    for row in rows:
        assert 0.0 <= float(row["normalized_entropy"]) <= 1.0 + 1e-9 and float(row["entropy"]) >= 0.0
    for path in (
        "summary.md",
        "datasets.csv",
        "propagation.csv",
        "entropy_overview.png",
        "umaze/sorted_frequencies.png",
        "umaze/sorted_frequencies.csv",
        "umaze/propagation.png",
        "umaze/state_maps.png",
        "breakout/sorted_frequencies.png",
        "breakout/propagation.csv",
    ):
        assert (out / path).is_file(), path
    summary = (out / "summary.md").read_text()
    assert "| sampler | T | S | SA |" in summary and "## breakout" in summary
    with open(out / "umaze" / "sorted_frequencies.csv") as handle:
        sorted_rows = list(csv.DictReader(handle))
    assert list(sorted_rows[0]) == ["sampler", "kind", "count", "entries", "first_rank"]
    usr_states = [r for r in sorted_rows if r["sampler"] == "usr" and r["kind"] == "state"]
    counts = [int(r["count"]) for r in usr_states]
    assert counts == sorted(counts, reverse=True) and len(set(counts)) == len(counts)
    assert sum(int(r["count"]) * int(r["entries"]) for r in usr_states) == 60 * 64
    ranks = [int(r["first_rank"]) for r in usr_states]
    assert ranks[0] == 0 and all(b - a == int(r["entries"]) for a, b, r in zip(ranks, ranks[1:], usr_states))


def test_aggregate_combines_runs(tmp_path):
    from replaycore.study.analysis import aggregate

    runs = []
    for seed in (0, 1):
        out = tmp_path / f"seed{seed}"
        cli.main(
            [
                "--env",
                "umaze",
                "--transitions",
                "800",
                "--batches",
                "40",
                "--samplers",
                "uer,usr",
                "--seed",
                str(seed),
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        runs.append(out)
    csv_path, md_path = aggregate.write(runs, tmp_path / "both")
    with open(csv_path) as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == ["env", "sampler", "kind", "runs", "mean", "min", "max"]
    assert len(rows) == 2 * 3 and all(r["runs"] == "2" for r in rows)
    for row in rows:
        assert float(row["min"]) <= float(row["mean"]) <= float(row["max"])
    assert "### umaze" in md_path.read_text()


def test_the_replaycore_command_line_has_analyze():
    from replaycore.study.analysis.study import STUDY_SAMPLERS
    from replaycore.study.cli import build_parser

    args = build_parser().parse_args(["analyze", "--transitions", "10", "--out", "somewhere"])
    assert args.run is cli.run and args.transitions == 10 and str(args.out) == "somewhere"
    assert args.env == ["umaze", "lava-easy", "breakout"]
    assert args.samplers == list(STUDY_SAMPLERS)  # every sampler (tested below: the buffers and the variants)
    # The earlier spellings: --env with names apart, --samplers, and ter-mix for the library's TER.
    earlier = build_parser().parse_args(["analyze", "--env", "umaze", "breakout", "--samplers", "ter-mix,uer"])
    assert (earlier.env, earlier.samplers) == (["umaze", "breakout"], ["ter", "uer"])
    assert build_parser().parse_args(["analyze", "--learning-rate", "0.3"]).step_size == 0.3


def test_the_study_and_its_command_share_one_vocabulary_and_one_set_of_defaults():
    import dataclasses

    import replaycore as rc
    from replaycore.study.analysis.study import STUDY_SAMPLERS, VARIANTS, StudyConfig
    from replaycore.buffers.options import DEFAULTS
    from replaycore.study.cli import build_parser

    # Every library buffer under its own name with its defaults; variants have names of their own.
    assert {name: STUDY_SAMPLERS[name] for name in rc.BUFFERS} == {name: (name, {}) for name in rc.BUFFERS}
    assert set(STUDY_SAMPLERS) == set(rc.BUFFERS) | set(VARIANTS)
    assert VARIANTS["ter-search"] == ("ter", {"mix_ratio": 0.0, "max_predecessors": 3})
    args = build_parser().parse_args(["analyze"])
    for field in dataclasses.fields(StudyConfig):
        if hasattr(args, field.name):
            assert getattr(args, field.name) == field.default, field.name
    assert StudyConfig().gamma == DEFAULTS["gamma"]
    for bad in (True, 1.5, "3"):
        with pytest.raises(TypeError, match="batches: expected an integer"):
            StudyConfig(batches=bad)
    with pytest.raises(ValueError, match="batches: expected an integer >= 1, got 0"):
        StudyConfig(batches=0)
