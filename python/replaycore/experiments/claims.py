"""The thesis's chapter-5 claims as tests over a results tree, each with a verdict.

Every claim is a set of *comparisons* (buffer A above buffer B in one per-run statistic, over
some environments) and of *conditions* (statements about the runs themselves, such as "a
majority of the seeds reach a positive return"). A comparison is an exact one-sided
permutation test: the statistic is the Mann-Whitney U of A against B summed over the
environments, and the null distribution permutes the buffer labels within each environment,
so environments on different return scales are never mixed (van Elteren's stratified test, here
computed exactly). With 3 seeds against 3 on one environment the smallest attainable p-value is
1/20 = 0.05, reached only when every seed of A is above every seed of B.

Verdicts, with ``alpha`` = 0.05 for every comparison:

- **inconclusive** while any run the claim needs is missing (``seeds`` finished runs per
  environment and buffer); the comparisons and conditions are still shown, as they stand;
- then **not held** when some condition fails, or some comparison goes the other way with
  p <= alpha / k for the claim's k comparisons (Bonferroni: "some comparison reversed" is a
  union of k tests, so each is held to alpha / k and the claim's false refutations to alpha);
- **held** when every comparison goes the claimed way with p <= alpha and every condition holds
  (an intersection of tests, which needs no correction);
- **inconclusive** otherwise (differences that the seeds cannot resolve).
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass, field
from itertools import combinations
from typing import Callable, Mapping, NamedTuple, Sequence

import numpy as np

from replaycore.experiments.results import Curve
from replaycore.experiments.summary import LAST_EVALUATIONS, area_under_curve, late_return

ALPHA = 0.05
MINIGRID = ("simple-crossing", "lava-easy", "lava-hard")
LAVA = ("lava-easy", "lava-hard")
MINATAR = ("freeway", "breakout", "asterix", "space-invaders", "seaquest")
# Claim 3's "close": within this fraction of the mean of UER's and PER's mean late returns.
CLOSE_FRACTION = 0.25
# Claim 4's "PER ≈ UER": normalised state entropies that differ by at most this much.
ENTROPY_TOLERANCE = 0.02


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


# -- claims -----------------------------------------------------------------------------------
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


@dataclass(frozen=True)
class Comparison:
    """``greater`` above ``lesser`` in ``statistic``, tested over ``envs`` (the claim's)."""

    greater: str
    lesser: str
    statistic: str
    # Compare one statistic of ``greater`` with another of ``lesser`` (claim 5: PER's largest
    # entropy snapshot against USR's training mean); None: the same statistic.
    lesser_statistic: str | None = None


@dataclass
class ComparisonResult:
    comparison: Comparison
    mean_greater: float
    mean_lesser: float
    p_claimed: float  # p-value of the claimed direction
    p_reverse: float  # p-value of the opposite direction
    envs: list[str]


@dataclass
class ConditionResult:
    text: str
    holds: bool | None  # None: no run to decide it yet
    detail: str


@dataclass(frozen=True)
class Claim:
    number: int
    statement: str
    envs: tuple[str, ...] | None  # None: every env of the tree
    buffers: tuple[str, ...]
    comparisons: tuple[Comparison, ...]
    # Each takes {(env, buffer): [RunStats]} and the envs, returns its results.
    conditions: tuple[Callable[[dict, list[str]], list[ConditionResult]], ...] = ()
    reading: str = ""  # how the claim's words become the comparisons and conditions


@dataclass
class ClaimResult:
    claim: Claim
    verdict: str
    envs: list[str]  # the claim's envs that the runs hold
    missing: list[str]  # "(env) (buffer) (k of n seeds finished)" for each incomplete cell of those envs
    not_run: list[str]  # the claim's envs with no run at all
    comparisons: list[ComparisonResult] = field(default_factory=list)
    conditions: list[ConditionResult] = field(default_factory=list)


def _values(groups: dict, env: str, buffer: str, statistic: str) -> list[float]:
    get = STATISTICS[statistic].value
    return [v for v in (get(r) for r in groups.get((env, buffer), [])) if v is not None]


def _majority(buffers: Sequence[str], solve: bool):
    """Condition: a majority of each buffer's seeds has a late return above 0 (``solve``) or
    not (fails), on every env of the claim."""

    def check(groups: dict, envs: list[str]) -> list[ConditionResult]:
        results = []
        for buffer in buffers:
            for env in envs:
                values = _values(groups, env, buffer, "late_return")
                positive = sum(v > 0 for v in values)
                holds = 2 * (positive if solve else len(values) - positive) > len(values) if values else None
                word = "solves" if solve else "fails"
                results.append(
                    ConditionResult(
                        f"{buffer.upper()} {word} {env}",
                        holds,
                        f"{positive} of {len(values)} seeds with a late return above 0 "
                        f"({', '.join(f'{v:.1f}' for v in values)})"
                        if values
                        else "no finished run yet",
                    )
                )
        return results

    return check


def _ter_worse_on_most(groups: dict, envs: list[str]) -> list[ConditionResult]:
    worse = []
    for env in envs:
        ter = _values(groups, env, "ter", "late_return")
        refs = [_values(groups, env, b, "late_return") for b in ("uer", "per")]
        if ter and all(refs) and np.mean(ter) < min(np.mean(r) for r in refs):
            worse.append(env)
    return [
        ConditionResult(
            "TER's mean late return is below both UER's and PER's on most games",
            2 * len(worse) > len(envs),
            f"below both on {len(worse)} of {len(envs)} games ({', '.join(worse) or 'none'})",
        )
    ]


def _close_to_uer_per(groups: dict, envs: list[str]) -> list[ConditionResult]:
    results = []
    for buffer in ("usr", "usar"):
        close: list[str] = []
        far: list[str] = []
        for env in envs:
            mine = _values(groups, env, buffer, "late_return")
            refs = [_values(groups, env, b, "late_return") for b in ("uer", "per")]
            if not mine or not all(refs):
                continue
            reference = float(np.mean([np.mean(r) for r in refs]))
            gap = float(np.mean(mine)) - reference
            if abs(gap) <= CLOSE_FRACTION * abs(reference):
                close.append(f"{env} {gap:+.1f}")
            else:
                far.append(f"{env} {gap:+.1f} (not close)")
        results.append(
            ConditionResult(
                f"{buffer.upper()}'s mean late return is within {CLOSE_FRACTION:.0%} of UER's and PER's on most games",
                2 * len(close) > len(envs),
                f"close on {len(close)} of {len(envs)} games; gap to the UER/PER mean: "
                f"{'; '.join(close + far) or 'none'}",
            )
        )
    return results


def _per_near_uer(groups: dict, envs: list[str]) -> list[ConditionResult]:
    gaps = []
    for env in envs:
        per, uer = (_values(groups, env, b, "entropy_training") for b in ("per", "uer"))
        if per and uer:
            gaps.append((env, float(np.mean(per) - np.mean(uer))))
    holds = all(abs(g) <= ENTROPY_TOLERANCE for _, g in gaps) if gaps else None
    return [
        ConditionResult(
            f"PER ≈ UER: mean training entropies within {ENTROPY_TOLERANCE} on every env",
            holds,
            "; ".join(f"{env}: PER − UER {g:+.3f}" for env, g in gaps) or "no runs",
        )
    ]


def _per_below_usr_everywhere(groups: dict, envs: list[str]) -> list[ConditionResult]:
    reached, details = [], []
    for env in envs:
        usr = _values(groups, env, "usr", "entropy_training")
        per = _values(groups, env, "per", "entropy_max")
        if not usr or not per:
            continue
        level = min(usr)
        reached += [env] * sum(p >= level for p in per)
        details.append(f"{env}: PER's largest {max(per):.3f}, USR's lowest training mean {level:.3f}")
    return [
        ConditionResult(
            "no PER run's entropy, at any snapshot, reaches the training mean of any USR run of its env",
            not reached if details else None,
            "; ".join(details) or "no runs",
        )
    ]


def _pairs(greater: Sequence[str], lesser: Sequence[str], statistic: str) -> tuple[Comparison, ...]:
    return tuple(Comparison(above, below, statistic) for above in greater for below in lesser)


CLAIMS = (
    Claim(
        1,
        "UER and PER fail LavaCrossing hard while USR, USAR and TER solve it.",
        ("lava-hard",),
        ("uer", "per", "ter", "usr", "usar"),
        _pairs(("usr", "usar", "ter"), ("uer", "per"), "late_return"),
        (_majority(("usr", "usar", "ter"), solve=True), _majority(("uer", "per"), solve=False)),
        "A run solves an env when its late return is above 0 (most evaluation episodes reach the "
        "goal); a buffer solves it when a majority of its seeds do.",
    ),
    Claim(
        2,
        "TER learns fastest on MiniGrid, USR and USAR close behind.",
        MINIGRID,
        ("uer", "per", "ter", "usr", "usar"),
        _pairs(("ter",), ("usr", "usar", "uer", "per"), "auc") + _pairs(("usr", "usar"), ("uer", "per"), "auc"),
        (),
        "Learning speed is the area under the evaluation curve; 'close behind' is read as second "
        "and third, ahead of UER and PER. Each comparison pools the three MiniGrid envs.",
    ),
    Claim(
        3,
        "On MinAtar, USR and USAR stay close to UER and PER while TER is worse on most games.",
        MINATAR,
        ("uer", "per", "ter", "usr", "usar"),
        _pairs(("uer", "per"), ("ter",), "late_return"),
        (_ter_worse_on_most, _close_to_uer_per),
        f"'Close' is a mean late return within {CLOSE_FRACTION:.0%} of the mean of UER's and PER's; "
        "'worse' is a mean below both of theirs. Each comparison pools the games.",
    ),
    Claim(
        4,
        "During training, normalised state-sampling entropy orders USR > TER > PER ≈ UER on LavaCrossing.",
        LAVA,
        ("uer", "per", "ter", "usr"),
        (Comparison("usr", "ter", "entropy_training"),) + _pairs(("ter",), ("per", "uer"), "entropy_training"),
        (_per_near_uer,),
        "Each run's entropy is its mean over the replay-counter snapshots of training; each "
        "comparison pools both LavaCrossing envs.",
    ),
    Claim(
        5,
        "PER never reaches near-uniform state sampling.",
        None,
        ("per", "usr"),
        (Comparison("usr", "per", "entropy_training", lesser_statistic="entropy_max"),),
        (_per_below_usr_everywhere,),
        "'Near-uniform' is the level USR, which draws states uniformly, keeps during training: "
        "PER's largest snapshot must stay below USR's training mean.",
    ),
)


def evaluate(claim: Claim, runs: Sequence[RunStats], seeds: int) -> ClaimResult | None:
    """The claim's verdict over ``runs``; None when the runs hold none of its envs."""
    present = sorted({r.env for r in runs})
    envs = [e for e in present if claim.envs is None or e in claim.envs]
    if not envs:
        return None
    groups: dict[tuple[str, str], list[RunStats]] = defaultdict(list)
    for r in runs:
        groups[(r.env, r.buffer)].append(r)
    # Completeness is judged on the claim's envs that the tree holds; the others are listed as
    # not run (a MinAtar tree of three games gives claim 3 a verdict on those three).
    missing = [
        f"{env} {buffer} ({len(groups.get((env, buffer), []))} of {seeds} seeds finished)"
        for env in envs
        for buffer in claim.buffers
        if len(groups.get((env, buffer), [])) < seeds
    ]
    not_run = [e for e in claim.envs or () if e not in envs]
    result = ClaimResult(claim, "inconclusive", envs, missing, not_run)
    for comparison in claim.comparisons:
        lesser_statistic = comparison.lesser_statistic or comparison.statistic
        a = {e: _values(groups, e, comparison.greater, comparison.statistic) for e in envs}
        b = {e: _values(groups, e, comparison.lesser, lesser_statistic) for e in envs}
        used = [e for e in envs if a[e] and b[e]]
        if not used:
            continue
        result.comparisons.append(
            ComparisonResult(
                comparison,
                float(np.mean([v for e in used for v in a[e]])),
                float(np.mean([v for e in used for v in b[e]])),
                stratified_p_value(a, b),
                stratified_p_value(b, a),
                used,
            )
        )
    for condition in claim.conditions:
        result.conditions += condition(groups, envs)
    if missing:
        return result
    refuting_level = ALPHA / max(len(result.comparisons), 1)
    refuted = any(c.p_reverse <= refuting_level for c in result.comparisons) or any(
        c.holds is False for c in result.conditions
    )
    supported = all(c.p_claimed <= ALPHA for c in result.comparisons) and all(
        c.holds is True for c in result.conditions
    )
    result.verdict = "not held" if refuted else "held" if supported else "inconclusive"
    return result


def claims_markdown(results: Sequence[ClaimResult]) -> str:
    """claims.md: the rules in one paragraph, then per claim its verdict, its reading, the runs
    still missing, a table of its comparisons and its conditions with their numbers."""
    lines = [
        "Generated by `replaycore report`. Each comparison is a one-sided exact permutation test "
        f"(Mann-Whitney U summed over the envs, labels permuted within each env); alpha {ALPHA}. "
        "Held: no run missing, every comparison p (claimed) <= alpha and every condition holds. "
        "Not held: no run missing, and a condition fails or some p (reverse) <= alpha / k for k "
        "comparisons. Inconclusive: otherwise.",
        "",
    ]
    for r in results:
        c = r.claim
        scope = f"envs: {', '.join(r.envs)}" + (f"; not run: {', '.join(r.not_run)}" if r.not_run else "")
        lines += [f"### Claim {c.number}: {c.statement}", "", f"**{r.verdict}** ({scope})", ""]
        if c.reading:
            lines += [c.reading, ""]
        if r.missing:
            lines += ["Runs missing: " + "; ".join(r.missing) + ".", ""]
        if r.comparisons:
            lines += [
                "| claimed | statistic | mean | p (claimed) | p (reverse) | envs |",
                "|---|---|---:|---:|---:|---|",
            ]
            for x in r.comparisons:
                k = x.comparison
                statistic = STATISTICS[k.statistic].label
                if k.lesser_statistic:
                    statistic += f" vs {STATISTICS[k.lesser_statistic].label}"
                lines.append(
                    f"| {k.greater.upper()} > {k.lesser.upper()} | {statistic} | "
                    f"{x.mean_greater:.3f} vs {x.mean_lesser:.3f} | {x.p_claimed:.3f} | {x.p_reverse:.3f} | "
                    f"{', '.join(x.envs)} |"
                )
            lines.append("")
        for condition in r.conditions:
            state = {True: "holds", False: "fails", None: "open"}[condition.holds]
            lines.append(f"- {state}: {condition.text}: {condition.detail}")
        if r.conditions:
            lines.append("")
    return "\n".join(lines)


def evaluate_all(runs: Sequence[RunStats], seeds: int | None = None) -> list[ClaimResult]:
    """Every claim the runs' envs address. ``seeds`` None: the largest number of seeds any
    (env, buffer) of the runs has, so a tree's own design says when it is complete."""
    if seeds is None:
        seeds = max(Counter((r.env, r.buffer) for r in runs).values(), default=0)
    return [r for r in (evaluate(claim, runs, seeds) for claim in CLAIMS) if r is not None]
