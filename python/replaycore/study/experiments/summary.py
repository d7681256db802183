"""The summary table of a sweep: per (env, buffer), the final mean evaluation return with its
min and max over seeds, the area under the mean curve, and the first step at which the mean
curve reaches a threshold."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from replaycore.buffers.registry import NAMES
from replaycore.study.experiments.results import SeedBand

# "Late return": a curve averaged over its last this many evaluations (less noisy than the last).
LAST_EVALUATIONS = 5


@dataclass(frozen=True)
class SummaryRow:
    env: str
    buffer: str
    variant: str  # settings that tell this row from others of its env ("" when none do)
    seeds: int
    final_step: int
    final_mean: float
    final_min: float
    final_max: float
    auc: float  # trapezoid area under the mean curve divided by its step span: the average return
    threshold: float
    first_step_at_threshold: int | None  # None: the mean curve never reaches it


def late_return(values: np.ndarray) -> float:
    """The mean of a curve's last ``LAST_EVALUATIONS`` evaluation returns (all, if fewer)."""
    return float(np.asarray(values)[-LAST_EVALUATIONS:].mean())


def first_step_at(steps: np.ndarray, values: np.ndarray, threshold: float) -> int | None:
    """The first step at which a curve is at least ``threshold``; None if it never is."""
    reached = np.flatnonzero(np.asarray(values) >= threshold)
    return int(np.asarray(steps)[reached[0]]) if reached.size else None


def area_under_curve(steps: np.ndarray, values: np.ndarray) -> float:
    """Trapezoidal area divided by the step span (so it is in return units); one point: that value."""
    if len(steps) < 2:
        return float(values[0])
    area = float(np.sum((values[1:] + values[:-1]) * np.diff(steps)) / 2.0)
    return area / float(steps[-1] - steps[0])


def default_threshold(bands: Sequence[SeedBand]) -> float:
    """Halfway between the lowest and the highest mean return of all curves of one env."""
    low = min(float(b.mean.min()) for b in bands)
    high = max(float(b.mean.max()) for b in bands)
    return low + 0.5 * (high - low)


def summarize(bands: Sequence[SeedBand], threshold: float | None = None) -> list[SummaryRow]:
    """One row per band; ``threshold`` None uses :func:`default_threshold` per environment."""
    rows = []
    for env in sorted({b.env for b in bands}):
        env_bands = sorted((b for b in bands if b.env == env), key=lambda b: (_buffer_rank(b.buffer), b.variant))
        level = default_threshold(env_bands) if threshold is None else float(threshold)
        for band in env_bands:
            rows.append(
                SummaryRow(
                    env,
                    band.buffer,
                    band.variant,
                    len(band.seeds),
                    int(band.steps[-1]),
                    float(band.mean[-1]),
                    float(band.low[-1]),
                    float(band.high[-1]),
                    area_under_curve(band.steps, band.mean),
                    level,
                    first_step_at(band.steps, band.mean, level),
                )
            )
    return rows


def _buffer_rank(name: str) -> tuple[int, str]:
    return (NAMES.index(name) if name in NAMES else len(NAMES), name)


def write_csv(rows: Sequence[SummaryRow], path: Path) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(SummaryRow.__dataclass_fields__)
        for row in rows:
            writer.writerow(["" if v is None else v for v in row.__dict__.values()])


def to_markdown(rows: Sequence[SummaryRow]) -> str:
    lines = [
        "| env | buffer | seeds | final step | final mean [min, max] | AUC (mean return) | threshold | first step >= threshold |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        first = "never" if r.first_step_at_threshold is None else f"{r.first_step_at_threshold:,}"
        buffer = f"{r.buffer} ({r.variant})" if r.variant else r.buffer
        lines.append(
            f"| {r.env} | {buffer} | {r.seeds} | {r.final_step:,} | {r.final_mean:.1f} "
            f"[{r.final_min:.1f}, {r.final_max:.1f}] | {r.auc:.1f} | {r.threshold:.1f} | {first} |"
        )
    return "\n".join(lines)
