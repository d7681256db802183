"""The claims of the chapter-5 report: the exact stratified permutation test against scipy's
exact Mann-Whitney test and against brute-force enumeration, and each interval rule on runs
built to hold, to fail and to be undecided."""

from itertools import combinations, product

import numpy as np
import pytest

pytest.importorskip("rliable")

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


REPS = 500  # bootstrap resamples: enough for these separated or overlapping cases


def outcomes(result):
    return {t.test.text(): t.outcome for t in result.tests}


def test_claim_1_holds_when_the_uniform_state_samplers_and_ter_solve_and_the_others_fail():
    result = evaluate(
        CLAIM["1"], lava_hard([-300] * 3, [-310] * 3, [250, 260, 270], [300, 290, 280], [200, 210, 220]), 3, REPS
    )
    assert result.verdict == "held"
    assert set(outcomes(result).values()) == {"supports"} and len(result.tests) == 11
    assert [round(t.p_exact, 6) for t in result.tests if t.p_exact is not None] == [0.05] * 6
    # Every seed of USR above every seed of UER: P(USR > UER) is 1 in every resample.
    first = next(t for t in result.tests if t.test.text() == "USR > UER")
    assert (first.estimate.estimate, first.estimate.low, first.estimate.high) == (1.0, 1.0, 1.0)


def test_claim_1_is_not_held_when_uer_solves_lava_hard():
    uer = [300, 290, 295, 305, 299]
    rows = lava_hard(uer, [-310] * 5, [250] * 5, [280, 281, 282, 283, 284], [200] * 5)
    result = evaluate(CLAIM["1"], rows, 5, REPS)
    assert result.verdict == "not held"
    contradicted = sorted(text for text, outcome in outcomes(result).items() if outcome == "contradicts")
    # UER's IQM is far above 0, and every seed of UER is above every seed of USR, USAR and TER.
    assert contradicted == ["TER > UER", "UER fails (IQM < 0)", "USAR > UER", "USR > UER"]


def test_a_missing_seed_leaves_the_claim_inconclusive_however_clear_the_rest():
    complete = lava_hard([-300] * 3, [-310] * 3, [250, 260, 270], [300, 290, 280], [200, 210, 220])
    result = evaluate(CLAIM["1"], complete[:-1], 3, REPS)  # USAR seed 2 missing
    assert result.verdict == "inconclusive" and result.missing == ["lava-hard usar (2 of 3 seeds finished)"]
    assert set(outcomes(result).values()) == {"supports"}  # shown as they stand


def test_overlapping_seeds_leave_the_claim_inconclusive():
    # USAR's seeds and PER's interleave, and USAR's IQM interval reaches below 0.
    result = evaluate(
        CLAIM["1"], lava_hard([-300] * 3, [-310, 5, -300], [250] * 3, [300] * 3, [-305, 200, 210]), 3, REPS
    )
    assert result.verdict == "inconclusive"
    assert outcomes(result)["USAR > PER"] == "open" and outcomes(result)["USAR solves (IQM > 0)"] == "open"


def test_claim_2_reads_lava_hard_and_2b_every_minigrid_env():
    rows = []
    for env in ("simple-crossing", "lava-easy", "lava-hard"):
        for buffer, auc in (("uer", 0), ("per", 100), ("ter", -100), ("usr", 50), ("usar", 40)):
            rows += runs(env, buffer, [0, 0, 0], auc=[auc + seed for seed in range(3)])
    verdicts = {r.claim.number: r for r in evaluate_all(rows, reps=REPS)}
    assert verdicts["2"].envs == ["lava-hard"] and verdicts["2"].verdict == "not held"
    wide = verdicts["2b"]
    per = next(t for t in wide.tests if t.test.text() == "TER > PER")
    assert per.envs == ["lava-easy", "lava-hard", "simple-crossing"] and per.outcome == "contradicts"
    assert per.p_exact == pytest.approx(1.0) and per.estimate.high == 0.0
    assert wide.verdict == "not held"


def test_claim_4_and_5_read_the_state_entropies():
    rows = []
    for env in ("lava-easy", "lava-hard"):
        for buffer, entropy in (("uer", 0.92), ("per", 0.93), ("ter", 0.95), ("usr", 0.98)):
            rows += [RunStats(env, buffer, s, 0.0, 0.0, entropy + s / 1000, entropy + 0.01) for s in range(3)]
    verdicts = {r.claim.number: r for r in evaluate_all(rows, reps=REPS)}
    assert sorted(verdicts) == ["1", "2", "2b", "4", "5"]  # every claim on these envs; claim 3 is MinAtar's
    assert verdicts["4"].verdict == "held" and verdicts["5"].verdict == "held"
    # PER's largest snapshot above USR's training mean in every run: claim 5 is contradicted.
    reached = [r if r.buffer != "per" else RunStats(r.env, "per", r.seed, 0, 0, 0.93, 0.99) for r in rows]
    assert evaluate(CLAIM["5"], reached, 3, REPS).verdict == "not held"
    # UER and PER far apart changes nothing: the claim does not compare them.
    apart = [r if r.buffer != "uer" else RunStats(r.env, "uer", r.seed, 0, 0, 0.88, 0.89) for r in rows]
    assert evaluate(CLAIM["4"], apart, 3, REPS).verdict == "held"


def test_claim_3_reads_closeness_as_an_equivalence_margin_and_ters_shortfall():
    games = ("breakout", "asterix", "space-invaders")
    rows = []
    for game in games:
        for buffer, late in (("uer", 10), ("per", 10.4), ("ter", 2), ("usr", 10.5), ("usar", 9.5)):
            rows += runs(game, buffer, [late + seed / 10 for seed in range(3)])
    result = evaluate(CLAIM["3"], rows, 3, REPS)
    assert result.not_run == ["freeway", "seaquest"] and not result.missing  # judged on the games run
    assert set(outcomes(result).values()) == {"supports"}
    assert result.verdict == "held"
    # USAR at half of UER's and PER's returns: its ratio interval lies outside 1 +- 0.25.
    far = [
        r if r.buffer != "usar" else RunStats(r.env, "usar", r.seed, 5.0 + r.seed / 10, 5.0, None, None) for r in rows
    ]
    result = evaluate(CLAIM["3"], far, 3, REPS)
    usar = next(t for t in result.tests if t.test.text() == "USAR within 25% of UER")
    assert usar.outcome == "contradicts" and usar.refuting.high < 0.75
    assert result.verdict == "not held"
    # USR at 1.2 times UER with seeds that spread: the interval straddles the margin, so it is open.
    spread = [
        r if r.buffer != "usr" else RunStats(r.env, "usr", r.seed, [8.0, 12.0, 16.0][r.seed], 0, None, None)
        for r in rows
    ]
    result = evaluate(CLAIM["3"], spread, 3, REPS)
    assert outcomes(result)["USR within 25% of UER"] == "open" and result.verdict == "inconclusive"


def test_each_env_needs_the_seeds_its_own_buffers_have():
    rows = lava_hard([-300] * 5, [-310] * 5, [250] * 5, [300] * 5, [200] * 4)  # USAR: 4 of 5
    for buffer in ("uer", "per", "ter", "usr", "usar"):
        rows += runs("lava-easy", buffer, [1.0, 2.0, 3.0])
    by_number = {r.claim.number: r for r in evaluate_all(rows, reps=REPS)}
    assert by_number["1"].missing == ["lava-hard usar (4 of 5 seeds finished)"]
    assert by_number["2b"].missing == ["lava-hard usar (4 of 5 seeds finished)"]  # lava-easy's 3 are complete
