"""The claims of the chapter-5 report: the exact stratified permutation test against scipy's
exact Mann-Whitney test and against brute-force enumeration, and each verdict rule on runs
built to hold, to fail and to be undecided."""

from itertools import combinations, product

import numpy as np
import pytest

from replaycore.experiments.claims import CLAIMS, RunStats, evaluate, evaluate_all, stratified_p_value

scipy_stats = pytest.importorskip("scipy.stats")


def doubled_u(a, b):
    return sum(2 * (x > y) + (x == y) for x in a for y in b)


def brute_force_p(a, b):
    """P(sum of U >= observed) over every relabelling within every stratum, enumerated."""
    strata = sorted(set(a) & set(b))
    observed = sum(doubled_u(a[s], b[s]) for s in strata)
    per_stratum = []
    for s in strata:
        pooled = list(a[s]) + list(b[s])
        per_stratum.append(
            [
                doubled_u([pooled[i] for i in chosen], [pooled[i] for i in range(len(pooled)) if i not in chosen])
                for chosen in map(set, combinations(range(len(pooled)), len(a[s])))
            ]
        )
    totals = [sum(values) for values in product(*per_stratum)]
    return sum(t >= observed for t in totals) / len(totals)


@pytest.mark.parametrize("sizes", [(3, 3), (4, 5), (2, 6)])
@pytest.mark.parametrize("seed", range(4))
def test_one_stratum_is_the_exact_mann_whitney_test(sizes, seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(0.5, 1, sizes[0]), rng.normal(0, 1, sizes[1])
    expected = scipy_stats.mannwhitneyu(a, b, alternative="greater", method="exact").pvalue
    assert stratified_p_value({"env": a}, {"env": b}) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_several_strata_with_ties_match_brute_force_enumeration(seed):
    rng = np.random.default_rng(seed)
    # Rounded values make ties within and across the groups.
    a = {"x": rng.integers(0, 4, 3).tolist(), "y": rng.integers(0, 4, 3).tolist(), "z": rng.integers(0, 4, 2).tolist()}
    b = {"x": rng.integers(0, 4, 3).tolist(), "y": rng.integers(0, 4, 2).tolist(), "z": rng.integers(0, 4, 3).tolist()}
    assert stratified_p_value(a, b) == pytest.approx(brute_force_p(a, b), rel=1e-12)


def test_complete_separation_gives_the_smallest_p_values():
    low, high = [1.0, 2.0, 3.0], [10.0, 11.0, 12.0]
    assert stratified_p_value({"e": high}, {"e": low}) == pytest.approx(1 / 20)  # C(6, 3) labelings
    assert stratified_p_value({"e": low}, {"e": high}) == 1.0
    three = {e: high for e in "abc"}, {e: low for e in "abc"}
    assert stratified_p_value(*three) == pytest.approx(1 / 20**3)
    assert stratified_p_value({"a": high}, {"b": low}) == 1.0  # no stratum holds both groups


def runs(env, buffer, late, auc=None, entropy=None):
    return [
        RunStats(env, buffer, seed, float(v), float(v if auc is None else auc[seed]), entropy, entropy)
        for seed, v in enumerate(late)
    ]


CLAIM = {claim.number: claim for claim in CLAIMS}


def lava_hard(uer, per, ter, usr, usar):
    return [
        *runs("lava-hard", "uer", uer),
        *runs("lava-hard", "per", per),
        *runs("lava-hard", "ter", ter),
        *runs("lava-hard", "usr", usr),
        *runs("lava-hard", "usar", usar),
    ]


def test_claim_1_holds_when_the_uniform_state_samplers_and_ter_solve_and_the_others_fail():
    result = evaluate(CLAIM[1], lava_hard([-300] * 3, [-310] * 3, [250, 260, 270], [300, 290, 280], [200, 210, 220]), 3)
    assert result.verdict == "held"
    assert [round(c.p_claimed, 6) for c in result.comparisons] == [0.05] * 6
    assert all(c.holds for c in result.conditions)


def test_claim_1_is_not_held_when_uer_solves_lava_hard():
    result = evaluate(CLAIM[1], lava_hard([300, 290, -300], [-310] * 3, [250] * 3, [-300, 280, 290], [200] * 3), 3)
    assert result.verdict == "not held"
    failed = [c.text for c in result.conditions if c.holds is False]
    assert failed == ["UER fails lava-hard"]


def test_a_missing_seed_leaves_the_claim_inconclusive_however_clear_the_rest():
    complete = lava_hard([-300] * 3, [-310] * 3, [250, 260, 270], [300, 290, 280], [200, 210, 220])
    result = evaluate(CLAIM[1], complete[:-1], 3)  # USAR seed 2 missing
    assert result.verdict == "inconclusive" and result.missing == ["lava-hard usar (2 of 3 seeds finished)"]
    # Counted complete (a tree of 2 seeds), it is still undecided: 2 seeds of USAR against 3 of
    # UER separate completely at p = 1/C(5, 2) = 0.1 at best.
    two = evaluate(CLAIM[1], complete[:-1], 2)
    assert two.verdict == "inconclusive" and not two.missing
    usar = [c.p_claimed for c in two.comparisons if c.comparison.greater == "usar"]
    assert usar == [pytest.approx(0.1)] * 2


def test_overlapping_seeds_leave_the_claim_inconclusive():
    # Every condition holds but USAR's seeds and PER's interleave: not resolved by 3 seeds.
    result = evaluate(CLAIM[1], lava_hard([-300] * 3, [-310, 5, -300], [250] * 3, [300] * 3, [-5, 200, 210]), 3)
    assert all(c.holds for c in result.conditions)
    assert result.verdict == "inconclusive"


def test_claim_2_is_not_held_when_per_learns_faster_than_ter_everywhere():
    rows = []
    for env in ("simple-crossing", "lava-easy", "lava-hard"):
        for buffer, auc in (("uer", 0), ("per", 100), ("ter", -100), ("usr", 50), ("usar", 40)):
            rows += runs(env, buffer, [0, 0, 0], auc=[auc + seed for seed in range(3)])
    result = evaluate(CLAIM[2], rows, 3)
    per = next(c for c in result.comparisons if (c.comparison.greater, c.comparison.lesser) == ("ter", "per"))
    assert per.p_reverse == pytest.approx(1 / 20**3) and per.envs == ["lava-easy", "lava-hard", "simple-crossing"]
    assert result.verdict == "not held"


def test_claim_4_and_5_read_the_state_entropies():
    rows = []
    for env in ("lava-easy", "lava-hard"):
        for buffer, entropy in (("uer", 0.92), ("per", 0.93), ("ter", 0.95), ("usr", 0.98)):
            rows += [RunStats(env, buffer, s, 0.0, 0.0, entropy + s / 1000, entropy + 0.01) for s in range(3)]
    verdicts = {r.claim.number: r for r in evaluate_all(rows)}
    assert sorted(verdicts) == [1, 2, 4, 5]  # every claim on these envs; claim 3 is MinAtar's
    assert verdicts[4].verdict == "held"
    assert verdicts[5].verdict == "held"
    # PER's largest snapshot at USR's level: the condition of claim 5 fails.
    reached = [r if r.buffer != "per" else RunStats(r.env, "per", r.seed, 0, 0, 0.93, 0.99) for r in rows]
    assert evaluate(CLAIM[5], reached, 3).verdict == "not held"
    # PER and UER 0.05 apart: "PER ≈ UER" fails.
    apart = [r if r.buffer != "uer" else RunStats(r.env, "uer", r.seed, 0, 0, 0.88, 0.89) for r in rows]
    assert evaluate(CLAIM[4], apart, 3).verdict == "not held"


def test_claim_3_reads_closeness_and_ters_shortfall_per_game():
    games = ("breakout", "asterix", "space-invaders")
    rows = []
    for game in games:
        for buffer, late in (("uer", 10), ("per", 12), ("ter", 2), ("usr", 10.5), ("usar", 9.5)):
            rows += runs(game, buffer, [late + seed / 10 for seed in range(3)])
    result = evaluate(CLAIM[3], rows, 3)
    assert result.not_run == ["freeway", "seaquest"] and not result.missing  # judged on the games run
    assert all(c.holds for c in result.conditions)
    assert all(c.p_claimed == pytest.approx(1 / 20**3) for c in result.comparisons)
    assert result.verdict == "held"
    # USAR at half of UER's and PER's returns: not close, so the claim is not held.
    far = [r if r.buffer != "usar" else RunStats(r.env, "usar", r.seed, 5.0, 5.0, None, None) for r in rows]
    result = evaluate(CLAIM[3], far, 3)
    usar = next(c for c in result.conditions if c.text.startswith("USAR"))
    assert usar.holds is False and "(not close)" in usar.detail
    assert result.verdict == "not held"
