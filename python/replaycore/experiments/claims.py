"""The thesis's chapter-5 claims as tests over a results tree, each with a verdict from
interval estimates (:mod:`replaycore.experiments.intervals`: rliable's stratified bootstrap).

Every claim is a set of *tests*, each of one of three kinds, on one per-run statistic pooled
over the claim's environments (a ``(seeds, envs)`` score matrix per buffer):

- a **comparison** "A above B": the probability of improvement P(A > B) (Mann-Whitney U over
  n_a n_b, averaged over the envs) supports it when its interval lies above 0.5 and
  contradicts it when its interval lies below 0.5;
- a **level** "A solves / fails an env": A's interquartile mean (IQM) supports it when its
  interval lies above / below the level, and contradicts it when the interval lies on the
  other side;
- a **closeness** "A within m of B": the IQM of A's scores over B's per-env mean supports it
  when its interval lies inside [1 - m, 1 + m] (an equivalence margin stated with the claim,
  never a point threshold) and contradicts it when the interval lies wholly outside.

A test *supports* its statement at ``LEVEL`` (95 % intervals), and *contradicts* it at
1 - (1 - LEVEL) / k for the claim's k tests (Bonferroni: "some test contradicted" is a union of
k events, so each is held to a k times smaller error and the claim's false refutations to
1 - LEVEL). Verdicts:

- **inconclusive** while any run the claim needs is missing (``seeds`` finished runs per env
  and buffer); the tests are still shown, as they stand;
- then **not held** when some test contradicts its statement;
- **held** when every test supports its statement;
- **inconclusive** otherwise (differences the seeds cannot resolve).

The exact stratified permutation p-value of each comparison (van Elteren's test computed
exactly: the Mann-Whitney U summed over envs, labels permuted within each env) is shown beside
its interval, for readers who think in p-values; it does not decide verdicts.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass, field
from itertools import combinations
from typing import Callable, Mapping, NamedTuple, Sequence, Union

import numpy as np

from replaycore.experiments.intervals import REPS, Interval, improvement_interval, iqm_interval, ratio_interval
from replaycore.experiments.results import Curve
from replaycore.experiments.summary import LAST_EVALUATIONS, area_under_curve, late_return

LEVEL = 0.95  # every supporting interval; a contradicting one is at 1 - (1 - LEVEL) / k
MINIGRID = ("simple-crossing", "lava-easy", "lava-hard")
LAVA = ("lava-easy", "lava-hard")
MINATAR = ("freeway", "breakout", "asterix", "space-invaders", "seaquest")
# Claim 3's "close": the IQM of USR's (USAR's) late return over UER's (PER's) mean, game by
# game, within 1 +- this margin. The thesis gives no number; 25 % is this package's reading.
CLOSE_MARGIN = 0.25
# A run "solves" a MiniGrid env when its late return is above this: most evaluation episodes
# reach the goal (a failing agent scores about -324, a fast one about +310).
SOLVED_RETURN = 0.0


@dataclass(frozen=True)
class RunStats:
    """What the claims read from one finished run."""

    env: str
    buffer: str
    seed: int
    late_return: float  # mean of the last LAST_EVALUATIONS evaluation returns
    auc: float  # area under the evaluation curve divided by its step span (the average return)
    entropy_training: float | None  # normalised state-sampling entropy, mean over the snapshots
    entropy_max: float | None  # ... and its largest snapshot


def run_stats(curves: Sequence[Curve], entropies: dict[tuple[str, str, int], np.ndarray]) -> list[RunStats]:
    """One row per finished curve; ``entropies`` maps (env, buffer, seed) to the run's
    normalised state entropy at each replay-counter snapshot."""
    rows = []
    for c in curves:
        if not c.finished:
            continue
        snapshots = entropies.get((c.env, c.buffer, c.seed))
        if snapshots is not None and len(snapshots) == 0:
            snapshots = None
        rows.append(
            RunStats(
                c.env,
                c.buffer,
                c.seed,
                late_return(c.returns),
                area_under_curve(c.steps, c.returns),
                None if snapshots is None else float(np.mean(snapshots)),
                None if snapshots is None else float(np.max(snapshots)),
            )
        )
    return rows


# -- the test ---------------------------------------------------------------------------------
def _doubled_u(a: Sequence[float], b: Sequence[float]) -> int:
    """2 U: pairs (x in a, y in b) with x > y count 2, ties 1 (integers, so sums stay exact)."""
    return int(sum(2 * (x > y) + (x == y) for x in a for y in b))


def stratified_p_value(a: Mapping[str, Sequence[float]], b: Mapping[str, Sequence[float]]) -> float:
    """Exact one-sided p-value of "A tends to exceed B": P(S >= s) where S is the doubled
    Mann-Whitney U of A against B summed over the strata both hold, under the null that the
    labels are exchangeable within each stratum. The null distribution of S is the convolution
    of each stratum's: each stratum's C(n_a + n_b, n_a) labelings are enumerated once and the
    distributions convolved, so five strata of 3 + 3 seeds cost 5 x 20 labelings, not 20^5.
    Returns 1.0 when no stratum holds both groups."""
    observed, strata = 0, 0
    distribution = Counter({0: 1})
    for stratum in sorted(set(a) & set(b)):
        xs, ys = list(a[stratum]), list(b[stratum])
        if not xs or not ys:
            continue
        strata += 1
        observed += _doubled_u(xs, ys)
        pooled = xs + ys
        local: Counter[int] = Counter()
        for chosen in combinations(range(len(pooled)), len(xs)):
            picked = set(chosen)
            local[
                _doubled_u([pooled[i] for i in chosen], [pooled[i] for i in range(len(pooled)) if i not in picked])
            ] += 1
        merged: Counter[int] = Counter()
        for s, n in distribution.items():
            for t, m in local.items():
                merged[s + t] += n * m
        distribution = merged
    if strata == 0:
        return 1.0
    return sum(n for s, n in distribution.items() if s >= observed) / sum(distribution.values())


# -- statistics -----------------------------------------------------------------------------------
class Statistic(NamedTuple):
    label: str  # in claims.md's tables and the figures' titles
    axis_label: str  # on a figure's axis
    value: Callable[[RunStats], "float | None"]


STATISTICS: dict[str, Statistic] = {
    "late_return": Statistic(
        f"late return (mean of the last {LAST_EVALUATIONS} evaluations)", "late return", lambda r: r.late_return
    ),
    "auc": Statistic("area under the evaluation curve (average return)", "average return", lambda r: r.auc),
    "entropy_training": Statistic(
        "normalised state entropy, training mean", "state entropy", lambda r: r.entropy_training
    ),
    "entropy_max": Statistic(
        "normalised state entropy, largest snapshot", "largest state entropy", lambda r: r.entropy_max
    ),
}


# -- tests ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Comparison:
    """``greater`` above ``lesser`` in ``statistic``: P(greater > lesser) above 0.5."""

    greater: str
    lesser: str
    statistic: str
    # Compare one statistic of ``greater`` with another of ``lesser`` (claim 5: USR's training
    # mean entropy against PER's largest snapshot); None: the same statistic.
    lesser_statistic: str | None = None

    def text(self) -> str:
        return f"{self.greater.upper()} > {self.lesser.upper()}"


@dataclass(frozen=True)
class Level:
    """``buffer``'s IQM of ``statistic`` above ``level`` (``above``) or below it."""

    buffer: str
    statistic: str
    level: float
    above: bool
    word: str  # "solves", "fails"

    def text(self) -> str:
        return f"{self.buffer.upper()} {self.word} (IQM {'>' if self.above else '<'} {self.level:g})"


@dataclass(frozen=True)
class Closeness:
    """``buffer``'s scores over ``reference``'s per-env mean: IQM within 1 +- ``margin``."""

    buffer: str
    reference: str
    statistic: str
    margin: float

    def text(self) -> str:
        return f"{self.buffer.upper()} within {self.margin:.0%} of {self.reference.upper()}"


Test = Union[Comparison, Level, Closeness]


@dataclass
class TestResult:
    test: Test
    estimate: Interval  # at LEVEL
    refuting: Interval  # at 1 - (1 - LEVEL) / k
    outcome: str  # "supports", "contradicts", "open"
    envs: list[str]
    runs: int  # seeds per env in the score matrices
    p_exact: float | None = None  # comparisons: the exact stratified permutation p-value


@dataclass(frozen=True)
class Claim:
    number: str
    statement: str
    envs: tuple[str, ...] | None  # None: every env of the tree
    buffers: tuple[str, ...]
    tests: tuple[Test, ...]
    reading: str = ""  # how the claim's words become the tests
    scope: str = ""  # the protocol the verdict holds under


@dataclass
class ClaimResult:
    claim: Claim
    verdict: str
    envs: list[str]  # the claim's envs that the runs hold
    missing: list[str]  # "(env) (buffer) (k of n seeds finished)" for each incomplete cell of those envs
    not_run: list[str]  # the claim's envs with no run at all
    tests: list[TestResult] = field(default_factory=list)
    # (statistic, env, buffer) -> the IQM of that env's seeds (returns are not pooled across
    # envs: their scales differ)
    iqms: dict[tuple[str, str, str], Interval] = field(default_factory=dict)


def _by_seed(groups: dict, env: str, buffer: str, statistic: str) -> list[float]:
    get = STATISTICS[statistic].value
    rows = sorted(groups.get((env, buffer), []), key=lambda r: r.seed)
    return [v for v in (get(r) for r in rows) if v is not None]


def _matrix(groups: dict, envs: Sequence[str], buffer: str, statistic: str) -> tuple[np.ndarray, list[str]]:
    """``(seeds, envs)`` scores over the envs where the buffer has runs, each env cut to the
    smallest seed count among them (the lowest seeds), so the matrix is rectangular."""
    columns = {e: _by_seed(groups, e, buffer, statistic) for e in envs}
    used = [e for e in envs if columns[e]]
    if not used:
        return np.empty((0, 0)), []
    runs = min(len(columns[e]) for e in used)
    return np.array([columns[e][:runs] for e in used], dtype=float).T, used


def _evaluate_test(test: Test, groups: dict, envs: list[str], k: int, reps: int) -> TestResult | None:
    refuting_level = 1.0 - (1.0 - LEVEL) / k
    if isinstance(test, Level):
        x, used = _matrix(groups, envs, test.buffer, test.statistic)
        if not used:
            return None
        estimate, refuting = (iqm_interval(x, level, reps=reps) for level in (LEVEL, refuting_level))
        supports = estimate.above(test.level) if test.above else estimate.below(test.level)
        contradicts = refuting.below(test.level) if test.above else refuting.above(test.level)
        outcome = "supports" if supports else "contradicts" if contradicts else "open"
        return TestResult(test, estimate, refuting, outcome, used, x.shape[0])
    if isinstance(test, Comparison):
        names = (test.greater, test.statistic), (test.lesser, test.lesser_statistic or test.statistic)
    else:
        names = (test.buffer, test.statistic), (test.reference, test.statistic)
    (x, used_x), (y, used_y) = (_matrix(groups, envs, b, s) for b, s in names)
    used = [e for e in used_x if e in used_y]
    if not used:
        return None
    x, y = x[:, [used_x.index(e) for e in used]], y[:, [used_y.index(e) for e in used]]
    runs = min(x.shape[0], y.shape[0])
    if isinstance(test, Comparison):
        estimate, refuting = (improvement_interval(x, y, level, reps=reps) for level in (LEVEL, refuting_level))
        outcome = "supports" if estimate.above(0.5) else "contradicts" if refuting.below(0.5) else "open"
        a = {e: _by_seed(groups, e, *names[0]) for e in used}
        b = {e: _by_seed(groups, e, *names[1]) for e in used}
        return TestResult(test, estimate, refuting, outcome, used, runs, stratified_p_value(a, b))
    low, high = 1.0 - test.margin, 1.0 + test.margin
    estimate, refuting = (ratio_interval(x, y, level, reps=reps) for level in (LEVEL, refuting_level))
    outcome = "supports" if estimate.within(low, high) else "contradicts" if refuting.outside(low, high) else "open"
    return TestResult(test, estimate, refuting, outcome, used, runs)


def _pairs(greater: Sequence[str], lesser: Sequence[str], statistic: str) -> tuple[Comparison, ...]:
    return tuple(Comparison(above, below, statistic) for above in greater for below in lesser)


_UNDER_CPU = "the cpu protocol: time-outs bootstrapped, a learner tuned on UER, 300k steps (lava-hard 500k)"
_UNDER_MINATAR_CPU = "the cpu protocol: 250k frames, one update every 4 frames"

CLAIMS = (
    Claim(
        "1",
        "UER and PER fail LavaCrossing hard while USR, USAR and TER solve it.",
        ("lava-hard",),
        ("uer", "per", "ter", "usr", "usar"),
        tuple(Level(b, "late_return", SOLVED_RETURN, True, "solves") for b in ("usr", "usar", "ter"))
        + tuple(Level(b, "late_return", SOLVED_RETURN, False, "fails") for b in ("uer", "per"))
        + _pairs(("usr", "usar", "ter"), ("uer", "per"), "late_return"),
        "A buffer solves an env when the IQM of its seeds' late returns is above 0 (most "
        "evaluation episodes reach the goal) and fails it when the IQM is below 0; each of USR, "
        "USAR and TER must also be above each of UER and PER.",
        _UNDER_CPU,
    ),
    Claim(
        "2",
        "TER is able to learn the fastest on LavaCrossing hard (thesis §5.4.1, Figure 5.3).",
        ("lava-hard",),
        ("uer", "per", "ter", "usr", "usar"),
        _pairs(("ter",), ("usr", "usar", "uer", "per"), "auc"),
        "Learning speed is the area under the evaluation curve (the average return over training).",
        _UNDER_CPU,
    ),
    Claim(
        "2b",
        "TER learns fastest on every MiniGrid env, USR and USAR close behind (a wider reading of claim 2).",
        MINIGRID,
        ("uer", "per", "ter", "usr", "usar"),
        _pairs(("ter",), ("usr", "usar", "uer", "per"), "auc") + _pairs(("usr", "usar"), ("uer", "per"), "auc"),
        "Learning speed is the area under the evaluation curve; 'close behind' is read as second "
        "and third, ahead of UER and PER. Each test pools the three MiniGrid envs.",
        _UNDER_CPU,
    ),
    Claim(
        "3",
        "On MinAtar, USR and USAR stay close to UER and PER while TER is worse on most games.",
        MINATAR,
        ("uer", "per", "ter", "usr", "usar"),
        _pairs(("uer", "per"), ("ter",), "late_return")
        + tuple(Closeness(b, r, "late_return", CLOSE_MARGIN) for b in ("usr", "usar") for r in ("uer", "per")),
        f"'Worse' is P(UER > TER) and P(PER > TER) above 0.5 over the games; 'close' is an equivalence "
        f"margin: the IQM of USR's (USAR's) late returns over UER's (PER's) mean, game by game, "
        f"within 1 ± {CLOSE_MARGIN:g}. Each test pools the games.",
        _UNDER_MINATAR_CPU,
    ),
    Claim(
        "4",
        "During training, normalised state-sampling entropy orders USR > TER > PER and UER on "
        "LavaCrossing, UER and PER being heavily skewed.",
        LAVA,
        ("uer", "per", "ter", "usr"),
        (Comparison("usr", "ter", "entropy_training"),) + _pairs(("ter",), ("per", "uer"), "entropy_training"),
        "Each run's entropy is its mean over the replay-counter snapshots of training; each test "
        "pools both LavaCrossing envs. The thesis orders PER and UER only below TER, so they are "
        "not compared with each other.",
        _UNDER_CPU,
    ),
    Claim(
        "5",
        "PER never reaches near-uniform state sampling.",
        None,
        ("per", "usr"),
        (Comparison("usr", "per", "entropy_training", lesser_statistic="entropy_max"),),
        "'Near-uniform' is the level USR, which draws states uniformly, keeps during training: "
        "USR's training-mean entropy must be above PER's largest snapshot.",
    ),
)


def evaluate(
    claim: Claim, runs: Sequence[RunStats], seeds: int | Mapping[str, int], reps: int = REPS
) -> ClaimResult | None:
    """The claim's verdict over ``runs``; None when the runs hold none of its envs. ``seeds``:
    the finished runs each (env, buffer) needs, one number or one per env."""
    present = sorted({r.env for r in runs})
    envs = [e for e in present if claim.envs is None or e in claim.envs]
    if not envs:
        return None
    groups: dict[tuple[str, str], list[RunStats]] = defaultdict(list)
    for r in runs:
        groups[(r.env, r.buffer)].append(r)
    # Completeness is judged on the claim's envs that the tree holds; the others are listed as
    # not run (a MinAtar tree of three games gives claim 3 a verdict on those three).
    needed = {env: seeds if isinstance(seeds, int) else seeds.get(env, 0) for env in envs}
    missing = [
        f"{env} {buffer} ({len(groups.get((env, buffer), []))} of {needed[env]} seeds finished)"
        for env in envs
        for buffer in claim.buffers
        if len(groups.get((env, buffer), [])) < needed[env]
    ]
    not_run = [e for e in claim.envs or () if e not in envs]
    result = ClaimResult(claim, "inconclusive", envs, missing, not_run)
    k = len(claim.tests)
    for test in claim.tests:
        evaluated = _evaluate_test(test, groups, envs, k, reps)
        if evaluated is not None:
            result.tests.append(evaluated)
    statistics = sorted({s for t in claim.tests for s in _statistics_of(t)})
    for statistic in statistics:
        for env in envs:
            for buffer in claim.buffers:
                x, used = _matrix(groups, [env], buffer, statistic)
                if used:
                    result.iqms[(statistic, env, buffer)] = iqm_interval(x, LEVEL, reps=reps)
    if missing:
        return result
    outcomes = [t.outcome for t in result.tests]
    if "contradicts" in outcomes:
        result.verdict = "not held"
    elif len(outcomes) == k and all(o == "supports" for o in outcomes):
        result.verdict = "held"
    return result


def _statistics_of(test: Test) -> tuple[str, ...]:
    if isinstance(test, Comparison) and test.lesser_statistic:
        return (test.statistic, test.lesser_statistic)
    return (test.statistic,)


def claims_markdown(results: Sequence[ClaimResult]) -> str:
    """claims.md: the rules in one paragraph, then per claim its verdict and scope, its reading,
    the runs still missing, a table of its tests, and each buffer's IQM."""
    lines = [
        "Generated by `replaycore report`. Intervals are rliable's stratified-bootstrap percentile "
        f"intervals ({REPS:,} resamples, seeded). A test supports its statement when its "
        f"{LEVEL:.0%} interval lies on the statement's side (P(A > B) above 0.5; an IQM above or "
        "below a level; a ratio inside an equivalence margin), and contradicts it when its "
        f"interval at 1 - {1 - LEVEL:.2f}/k, for the claim's k tests, lies on the other side. Held: no "
        "run missing and every test supports. Not held: no run missing and some test contradicts. "
        "Inconclusive: otherwise. The exact permutation p-value of each comparison is shown, not used.",
        "",
    ]
    for r in results:
        c = r.claim
        scope = f"envs: {', '.join(r.envs)}" + (f"; not run: {', '.join(r.not_run)}" if r.not_run else "")
        under = f", under {c.scope}" if c.scope and r.verdict != "inconclusive" else ""
        lines += [f"### Claim {c.number}: {c.statement}", "", f"**{r.verdict}**{under} ({scope})", ""]
        if c.reading:
            lines += [c.reading, ""]
        if r.missing:
            lines += ["Runs missing: " + "; ".join(r.missing) + ".", ""]
        if r.tests:
            k = len(c.tests)
            lines += [
                f"| test | statistic | estimate [{LEVEL:.0%}] | interval at {1 - (1 - LEVEL) / k:.4g} "
                "| exact p | seeds | outcome |",
                "|---|---|---:|---:|---:|---:|---|",
            ]
            for t in r.tests:
                statistic = STATISTICS[t.test.statistic].label
                if isinstance(t.test, Comparison):
                    kind = "P(A > B)"
                    if t.test.lesser_statistic:
                        statistic += f" vs {STATISTICS[t.test.lesser_statistic].label}"
                elif isinstance(t.test, Level):
                    kind = "IQM"
                else:
                    kind = "IQM ratio"
                p = "" if t.p_exact is None else f"{t.p_exact:.3f}"
                lines.append(
                    f"| {t.test.text()} | {kind} of {statistic} | {t.estimate.text()} | "
                    f"[{t.refuting.low:.2f}, {t.refuting.high:.2f}] | {p} | {t.runs} | {t.outcome} |"
                )
            lines.append("")
        if r.iqms:
            lines += ["IQM [95 %] of each env's seeds:", ""]
            for statistic in dict.fromkeys(key[0] for key in r.iqms):
                for env in r.envs:
                    cells = [
                        f"{buffer.upper()} {interval.text(3 if 'entropy' in statistic else 1)}"
                        for (s, e, buffer), interval in r.iqms.items()
                        if s == statistic and e == env
                    ]
                    if cells:
                        lines.append(f"- {STATISTICS[statistic].axis_label}, {env}: " + "; ".join(cells))
            lines.append("")
    return "\n".join(lines)


def evaluate_all(runs: Sequence[RunStats], seeds: int | None = None, reps: int = REPS) -> list[ClaimResult]:
    """Every claim the runs' envs address. ``seeds`` None: per env, the largest number of seeds
    any buffer of the runs has there (lava-hard 5, the others 3), so a tree's own design says
    when it is complete."""
    per_env: dict[str, int] = {}
    for (env, _), count in Counter((r.env, r.buffer) for r in runs).items():
        per_env[env] = max(per_env.get(env, 0), count)
    needed: int | dict[str, int] = per_env if seeds is None else seeds
    return [r for r in (evaluate(claim, runs, needed, reps) for claim in CLAIMS) if r is not None]
