"""``replaycore report``: the figures and tables of the finished runs of a results tree
(``replaycore collect``), in the style of the thesis's chapter 5 and Appendix A.

For each environment under RESULTS it writes to OUT:

- ``curves_<env>.png``: the evaluation return of every seed and their mean, one panel per
  buffer with UER's mean in each (Figs 5.1-5.8, one buffer at a time); buffers with priorities
  are named by their PER settings ("PER (TER code)");
- ``sampling_<env>.png``: the normalised entropy of the state-sampling distribution during
  training (each replay-counter snapshot), and the share of samples taken by the 10 % most
  replayed states, mean over seeds with a min-max band;
- ``sorted_<env>.png``: the final sorted state replay counts of every buffer (Appendix A);
- ``seeds_<statistic>.png``: the late return, the area under the curve and the training-mean
  state entropy of every run, one dot per seed, one panel per environment (what claims.md
  compares);

``claims.md``: the thesis's chapter-5 claims that the tree's environments address, each with
its verdict and the tests behind it (:mod:`replaycore.study.experiments.claims`);

``runs.md``: one row per run (final and best evaluation return, the first evaluation at or above
``threshold``, the final mean training return, the CPU seconds; and their total), and
``summary.md`` / ``summary.csv``: per (env, buffer) the final mean return [min, max], the
mean of the last ``LAST_EVALUATIONS`` evaluations (less noisy than the last one alone), the
area under the mean curve, the first step at which the mean reaches ``threshold`` (0 by
default: better than a policy that never scores), and the normalised state-sampling entropy
averaged over the snapshots of training and at the end; then each buffer's weighted training
loss over the second half of training against UER's (:mod:`replaycore.study.experiments.losses`).
"""

from __future__ import annotations

import csv
import json
import math
from collections import Counter, defaultdict
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Collection, Sequence

import numpy as np

from replaycore.study.dqn.config import complete_run_info
from replaycore.study.experiments.claims import STATISTICS, RunStats, claims_markdown, evaluate_all, run_stats
from replaycore.study.dqn.config import TrainConfig
from replaycore.study.experiments.losses import loss_markdown
from replaycore.study.experiments.plots import COLORS, format_steps, plot_buffer_panels
from replaycore.study.experiments.protocols import PRIORITY_SETTINGS_NAMES, priority_settings_of
from replaycore.study.experiments.results import Curve, SeedBand, align, load_curves, seed_bands, unflatten
from replaycore.study.experiments.summary import (
    LAST_EVALUATIONS,
    SummaryRow,
    _buffer_rank,
    first_step_at,
    late_return,
    summarize,
)
from replaycore.study.figures import save_figure


@dataclass(frozen=True)
class SamplingSeries:
    """One run's state-sampling statistics at each replay-counter snapshot."""

    env: str
    buffer: str
    seed: int
    steps: np.ndarray
    normalized_entropy: np.ndarray
    top_decile_share: np.ndarray
    sorted_counts: np.ndarray | None  # final state counts, most replayed first


def _expand(rows: list[dict[str, str]]) -> np.ndarray:
    """Run-length-encoded rows (count, entries) back to the sorted count vector."""
    return np.repeat([int(r["count"]) for r in rows], [int(r["entries"]) for r in rows]).astype(np.int64)


def load_sampling(root: str | Path, kind: str = "state") -> list[SamplingSeries]:
    """The ``sampling.csv`` (and ``sorted_counts.csv``) of every collected run under ``root``."""
    series = []
    for path in sorted(Path(root).rglob("sampling.csv")):
        run = path.parent
        info = complete_run_info(json.loads((run / "config.json").read_text()))
        with open(path, newline="") as handle:
            rows = [r for r in csv.DictReader(handle) if r["kind"] == kind]
        if not rows:
            continue
        sorted_counts = None
        if (run / "sorted_counts.csv").exists():
            with open(run / "sorted_counts.csv", newline="") as handle:
                sorted_counts = _expand([r for r in csv.DictReader(handle) if r["kind"] == kind])
        series.append(
            SamplingSeries(
                info["env"],
                info["buffer"],
                int(info["seed"]),
                np.array([int(r["step"]) for r in rows]),
                np.array([float(r["normalized_entropy"]) for r in rows]),
                np.array([float(r["top_decile_share"]) for r in rows]),
                sorted_counts,
            )
        )
    return series


def _grouped(series: Sequence[SamplingSeries]) -> dict[tuple[str, str], list[SamplingSeries]]:
    groups: dict[tuple[str, str], list[SamplingSeries]] = defaultdict(list)
    for s in series:
        groups[(s.env, s.buffer)].append(s)
    return groups


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# Fewer replay-counter snapshots per run than this, and sampling_<env>.png says why it shows dots.
FEW_SNAPSHOTS = 4


def plot_sampling(series: Sequence[SamplingSeries], env: str, path: Path, names: dict[str, str] | None = None) -> Path:
    """Normalised state entropy and top-decile share during training, one line per buffer
    (``names``: a buffer's legend name, by default its name in capitals)."""
    plt = _pyplot()
    figure, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    groups = _grouped([s for s in series if s.env == env])
    for (_, buffer), members in sorted(groups.items(), key=lambda item: _buffer_rank(item[0][1])):
        for axis, field in zip(axes, ("normalized_entropy", "top_decile_share")):
            steps, table = align([m.steps for m in members], [getattr(m, field) for m in members])
            color = COLORS.get(buffer)
            axis.plot(
                steps,
                table.mean(0),
                color=color,
                marker=".",
                label=f"{(names or {}).get(buffer, buffer.upper())} ({len(members)} seed{'s' if len(members) > 1 else ''})",
            )
            axis.fill_between(steps, table.min(0), table.max(0), color=color, alpha=0.2, linewidth=0)
    axes[0].set_ylabel("normalised state entropy H / log n")
    axes[1].set_ylabel("share of samples, top 10 % of states")
    axes[1].axhline(0.1, color="grey", linewidth=0.8, linestyle=":")  # uniform over states
    for axis in axes:
        axis.set_xlabel("environment steps")
        format_steps(axis)
        axis.grid(alpha=0.3)
    # One legend for both panels, under them, where it covers no curve.
    handles, labels = axes[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize="small", bbox_to_anchor=(0.5, -0.02))
    figure.suptitle(f"{env}: state-sampling distribution during training (mean over seeds, min-max band)")
    snapshots = max((len(m.steps) for members in groups.values() for m in members), default=0)
    if snapshots < FEW_SNAPSHOTS:  # a dot or two per buffer: say why there is no curve
        figure.text(
            0.5,
            0.9,
            f"{snapshots} replay-counter snapshot{'s' if snapshots != 1 else ''} per run (one at each checkpoint "
            "and one at the end): too few for a curve; a longer run or a smaller checkpoint_every draws one",
            ha="center",
            fontsize="small",
            color="dimgray",
        )
    figure.tight_layout(rect=(0, 0.08, 1, 0.88 if snapshots < FEW_SNAPSHOTS else 1))
    return save_figure(figure, path)


def plot_sorted(series: Sequence[SamplingSeries], env: str, path: Path, names: dict[str, str] | None = None) -> Path:
    """Final sorted state replay counts (most replayed first), the lowest seed of each buffer."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(6, 3.6))
    groups = _grouped([s for s in series if s.env == env and s.sorted_counts is not None])
    for (_, buffer), members in sorted(groups.items(), key=lambda item: _buffer_rank(item[0][1])):
        run = min(members, key=lambda m: m.seed)
        counts = run.sorted_counts
        assert counts is not None  # the filter above keeps runs with counts
        axis.plot(
            np.arange(counts.size) / max(counts.size - 1, 1),
            np.maximum(counts, 0.5),
            color=COLORS.get(buffer),
            label=f"{(names or {}).get(buffer, buffer.upper())} (seed {run.seed}, {counts.size} states)",
        )
    axis.set_yscale("log")
    axis.set_xlabel("state rank / number of live states (most replayed first)")
    axis.set_ylabel("times replayed (0 drawn at 0.5)")
    axis.set_title(f"{env}: final state replay counts")
    axis.grid(alpha=0.3)
    axis.legend(fontsize="small")
    figure.tight_layout()
    return save_figure(figure, path)


# The per-run statistics the claims compare, drawn one dot per seed.
SEED_FIGURES = ("late_return", "auc", "entropy_training")


def plot_seeds(runs: Sequence[RunStats], statistic: str, path: Path) -> Path:
    """One panel per env, one column of dots per buffer (a dot per seed, a bar at the mean): the
    spread behind claims.md's comparisons of ``statistic``."""
    plt = _pyplot()
    label, axis_label, get = STATISTICS[statistic]
    envs = sorted({r.env for r in runs})
    # At least wide enough for the two-line title above a single panel.
    figure, axes = plt.subplots(1, len(envs), figsize=(max(3.4 * len(envs), 5.0), 3.6), squeeze=False)
    for axis, env in zip(axes[0], envs):
        buffers = sorted({r.buffer for r in runs if r.env == env}, key=_buffer_rank)
        for x, buffer in enumerate(buffers):
            values = [v for v in (get(r) for r in runs if r.env == env and r.buffer == buffer) if v is not None]
            if not values:
                continue
            color = COLORS.get(buffer)
            offsets = np.linspace(-0.12, 0.12, len(values)) if len(values) > 1 else np.zeros(1)
            axis.scatter(x + offsets, values, color=color, s=22, zorder=3)
            axis.hlines(np.mean(values), x - 0.25, x + 0.25, color=color, linewidth=2)
        axis.set_xticks(range(len(buffers)), [b.upper() for b in buffers])
        axis.set_title(env)
        axis.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel(axis_label)
    figure.suptitle(f"{label}\none dot per seed, bar at the mean", fontsize="medium")
    figure.tight_layout()
    return save_figure(figure, path)


def _mean_range(values: Sequence[float]) -> str:
    if not values:
        return "–"
    return f"{np.mean(values):.3f} [{min(values):.3f}, {max(values):.3f}]"


@dataclass(frozen=True)
class ReportRow:
    """A summary row with what the report adds: the late return and the state entropies."""

    summary: SummaryRow
    late_return: float
    entropy_training: list[float]  # per seed: mean over the snapshots of training
    entropy_end: list[float]  # per seed: at the last snapshot


def report_rows(
    rows: Sequence[SummaryRow], bands: Sequence[SeedBand], series: Sequence[SamplingSeries]
) -> list[ReportRow]:
    groups = _grouped(series)
    late = {(b.env, b.buffer): late_return(b.mean) for b in bands}
    return [
        ReportRow(
            r,
            late[(r.env, r.buffer)],
            [float(m.normalized_entropy.mean()) for m in groups.get((r.env, r.buffer), [])],
            [float(m.normalized_entropy[-1]) for m in groups.get((r.env, r.buffer), [])],
        )
        for r in rows
    ]


def summary_markdown(rows: Sequence[ReportRow]) -> str:
    """The per-env tables of the report."""
    lines: list[str] = []
    for env in sorted({row.summary.env for row in rows}):
        threshold = next(row.summary.threshold for row in rows if row.summary.env == env)
        lines += [
            f"### {env}",
            "",
            f"| buffer | seeds | final step | final return, mean [min, max] | last {LAST_EVALUATIONS} evaluations, "
            f"mean | AUC (mean return) | first step mean >= {threshold:g} | state entropy, training mean | "
            f"state entropy, end |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for row in (row for row in rows if row.summary.env == env):
            r = row.summary
            first = "never" if r.first_step_at_threshold is None else f"{r.first_step_at_threshold:,}"
            lines.append(
                f"| {r.buffer} | {r.seeds} | {r.final_step:,} | {r.final_mean:.1f} [{r.final_min:.1f}, "
                f"{r.final_max:.1f}] | {row.late_return:.1f} | {r.auc:.1f} | {first} | "
                f"{_mean_range(row.entropy_training)} | {_mean_range(row.entropy_end)} |"
            )
        lines.append("")
    return "\n".join(lines)


def code_of(run: Path) -> str:
    """The code a run ran, from its provenance.json: the short commit of each segment (with
    "+changes" when the tree had uncommitted changes), joined by " then " when a resume ran
    other code; "unrecorded" for runs older than provenance.json."""
    path = run / "provenance.json"
    if not path.exists():
        return "unrecorded"
    names: list[str] = []
    for entry in json.loads(path.read_text()):
        commit = entry.get("git_commit")
        name = commit[:10] if commit else f"replaycore {entry.get('replaycore')}"
        if commit and entry.get("git_clean") is False:
            name += "+changes"
        if not names or names[-1] != name:
            names.append(name)
    return " then ".join(names)


def code_note(runs: Sequence[Path]) -> str:
    """A paragraph naming the code versions of ``runs`` when there is more than one ("" if not)."""
    by_code: dict[str, int] = Counter(code_of(run) for run in runs)
    if len(by_code) <= 1:
        return ""
    parts = [f"{code} ({count} run{'s' if count > 1 else ''})" for code, count in sorted(by_code.items())]
    return f"Runs from {len(by_code)} code versions (runs.md names each run's): {'; '.join(parts)}.\n\n"


def runs_markdown(root: Path, threshold: float, envs: Collection[str] | None = None) -> str:
    """One row per run under ``root`` (of ``envs`` only, when given): its own evaluations, not
    a mean over seeds, and the code it ran."""
    lines = [
        "| env | buffer | seed | steps | final eval return | best eval return (step) | "
        f"first eval >= {threshold:g} | final training return (last 100 episodes) | CPU seconds | code |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    runs = []
    for metrics in Path(root).rglob("metrics.csv"):
        if not (metrics.parent / "done.json").exists():
            continue
        info = json.loads((metrics.parent / "config.json").read_text())
        if envs is not None and info["env"] not in envs:
            continue
        with open(metrics, newline="") as handle:
            rows = list(csv.DictReader(handle))
        speed = metrics.parent / "speed.json"
        cpu = json.loads(speed.read_text()).get("cpu_seconds") if speed.exists() else None
        if rows:
            runs.append(
                (
                    info["env"],
                    _buffer_rank(info["buffer"]),
                    int(info["seed"]),
                    info["buffer"],
                    rows,
                    cpu,
                    metrics.parent,
                )
            )
    for env, _, seed, buffer, rows, cpu, run in sorted(runs, key=lambda run: run[:3]):
        best = max(rows, key=lambda r: float(r["eval_return"]))
        steps = np.array([int(r["step"]) for r in rows])
        first = first_step_at(steps, np.array([float(r["eval_return"]) for r in rows]), threshold)
        train = rows[-1].get("train_return_mean") or ""
        train_text = f"{float(train):.1f}" if train else "–"
        first_text = "never" if first is None else f"{first:,}"
        lines.append(
            f"| {env} | {buffer} | {seed} | {int(rows[-1]['step']):,} | {float(rows[-1]['eval_return']):.1f} | "
            f"{float(best['eval_return']):.1f} ({int(best['step']):,}) | {first_text} | {train_text} | "
            f"{'–' if cpu is None else f'{cpu:,.0f}'} | {code_of(run)} |"
        )
    # CPU time: the process time of each run's training loop (evaluations and checkpoints
    # included; the steps redone after an interruption are not).
    total = sum(run[5] for run in runs if run[5] is not None)
    timed = sum(run[5] is not None for run in runs)
    lines += ["", f"CPU time of the {timed} runs with a speed.json: {total:,.0f} s ({total / 3600:.1f} core-hours)."]
    return "\n".join(lines) + "\n"


def buffer_names(curves: Sequence[Curve]) -> dict[str, str]:
    """Figure names of the buffers of one env's runs: "PER (TER code)", "TER (Schaul et al.)"
    for the buffers with priorities (their PER settings), the buffer's name otherwise."""
    names = {}
    for curve in curves:
        name = curve.buffer.upper()
        config = {k.removeprefix("config."): v for k, v in curve.settings.items() if k.startswith("config.")}
        try:
            settings = priority_settings_of(curve.buffer, TrainConfig.from_dict(unflatten(config)))
        except (TypeError, ValueError, KeyError):  # not a TrainConfig this version reads
            settings = None
        if settings is not None:
            name += f" ({PRIORITY_SETTINGS_NAMES[settings]})"
        names[curve.buffer] = name
    return names


def _settings_note(bands: Sequence[SeedBand]) -> str:
    """A paragraph naming the settings that differ between the buffers of an env ("" if none)."""
    buffers: dict[tuple[str, str], list[str]] = defaultdict(list)  # (env, variant) -> buffers
    for band in bands:
        if band.variant:
            buffers[(band.env, band.variant)].append(band.buffer)
    if not buffers:
        return ""
    differing = [f"{env} {', '.join(names)} ({variant})" for (env, variant), names in sorted(buffers.items())]
    return f"Settings differ between buffers: {'; '.join(differing)}.\n\n"


def write_report(
    results: str | Path,
    out: str | Path,
    *,
    threshold: float = 0.0,
    fmt: str = "png",
    envs: Sequence[str] | None = None,
    seeds: int | None = None,
) -> list[Path]:
    """Writes every figure and table of the report; returns the paths written.

    ``envs`` restricts every figure, table and claim to those environments of the tree (for
    example the games whose grid is complete while others are still running). ``seeds`` is the
    number of finished runs a claim needs of each (env, buffer) before it can get a verdict
    other than inconclusive; None takes, per env, the most any buffer has there, which is
    right for a finished tree and too few for one still running. Each (env,
    buffer) must hold runs of one setting (ValueError otherwise); settings that differ between
    the buffers of an env are named at the top of ``summary.md`` and ``claims.md``.
    """
    results, out = Path(results), Path(out)
    # Finished runs only: a run still in progress under the same tree (a sweep run in place)
    # would cut every band to its few evaluations and is not in a committed tree anyway.
    curves = [c for c in load_curves(results) if c.finished]
    if envs is not None:
        missing = sorted(set(envs) - {c.env for c in curves})
        if missing:
            found = ", ".join(sorted({c.env for c in curves})) or "none"
            raise ValueError(
                f"envs: expected environments with finished runs under {results} ({found}), got {', '.join(missing)}"
            )
        curves = [c for c in curves if c.env in envs]
    bands: list[SeedBand] = seed_bands(curves)
    if not bands:
        raise ValueError(f"results: no finished run (config.json, metrics.csv, done.json) under {results}")
    # Tables, claims and per-run statistics key runs by (env, buffer, seed), so each (env,
    # buffer) must hold one setting. Buffers of one env may differ (a tree that puts one
    # buffer's ablation beside the others' grid runs); every table then says how.
    settings_per_buffer = Counter((b.env, b.buffer) for b in bands)
    ambiguous = sorted(f"{b.env} {b.buffer}: {b.variant}" for b in bands if settings_per_buffer[(b.env, b.buffer)] > 1)
    if ambiguous:
        raise ValueError(
            f"results: expected one setting per environment and buffer (only the seed differing), found "
            f"runs that differ in {'; '.join(ambiguous)}; report each setting from its own directory"
        )
    settings_note = _settings_note(bands) + code_note(sorted({c.run_dir for c in curves if c.run_dir is not None}))
    # The note names the settings, so the figures label each band by its buffer alone.
    bands = [replace(b, variant="") for b in bands]
    series = [s for s in load_sampling(results) if envs is None or s.env in envs]
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for env in sorted({b.env for b in bands}):
        names = buffer_names([c for c in curves if c.env == env])
        env_bands = [b for b in bands if b.env == env]
        written.append(plot_buffer_panels(env_bands, out / f"curves_{env}.{fmt}", names=names))
        if any(s.env == env for s in series):
            written.append(plot_sampling(series, env, out / f"sampling_{env}.{fmt}", names))
            written.append(plot_sorted(series, env, out / f"sorted_{env}.{fmt}", names))
    rows = report_rows(summarize(bands, threshold), bands, series)
    with open(out / "summary.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            [*SummaryRow.__dataclass_fields__, "late_return", "state_entropy_training", "state_entropy_end"]
        )
        for row in rows:
            during = np.mean(row.entropy_training) if row.entropy_training else math.nan
            end = np.mean(row.entropy_end) if row.entropy_end else math.nan
            writer.writerow(
                ["" if v is None else v for v in row.summary.__dict__.values()]
                + [f"{row.late_return:.6f}", f"{during:.6f}", f"{end:.6f}"]
            )
    (out / "summary.md").write_text(settings_note + summary_markdown(rows) + loss_markdown(curves))
    (out / "runs.md").write_text(runs_markdown(results, threshold, envs))
    written += [out / "summary.csv", out / "summary.md", out / "runs.md"]
    entropies = {(s.env, s.buffer, s.seed): s.normalized_entropy for s in series}
    runs = run_stats(curves, entropies)
    for statistic in SEED_FIGURES:
        if any(STATISTICS[statistic].value(r) is not None for r in runs):
            written.append(plot_seeds(runs, statistic, out / f"seeds_{statistic}.{fmt}"))
    verdicts = evaluate_all(runs, seeds)
    if verdicts:
        (out / "claims.md").write_text(settings_note + claims_markdown(verdicts))
        written.append(out / "claims.md")
    return written
