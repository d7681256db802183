"""Learning curves in the style of the thesis's Figures 5.1-5.8: the mean evaluation return
over seeds with a min-max band, one line per buffer, one panel per environment."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

from replaycore.experiments.results import SeedBand
from replaycore.experiments.summary import _buffer_rank

COLORS = {"uer": "tab:blue", "per": "tab:orange", "ter": "tab:green", "usr": "tab:red", "usar": "tab:purple"}


def plot_bands(bands: Sequence[SeedBand], path: str | Path, *, title: str | None = None) -> Path:
    """Saves the figure to ``path`` (any matplotlib format, by suffix) and returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    envs = sorted({b.env for b in bands})
    if not envs:
        raise ValueError("no curves to plot: no run directory with metrics.csv was found")
    columns = min(3, len(envs))
    rows = math.ceil(len(envs) / columns)
    figure, axes = plt.subplots(rows, columns, figsize=(5 * columns, 3.6 * rows), squeeze=False)
    for panel, env in zip(axes.flat, envs):
        for band in sorted((b for b in bands if b.env == env), key=lambda b: _buffer_rank(b.buffer)):
            color = COLORS.get(band.buffer)
            seeds = len(band.seeds)
            label = f"{band.buffer.upper()} ({seeds} seed{'s' if seeds > 1 else ''})"
            panel.plot(band.steps, band.mean, color=color, label=label)
            panel.fill_between(band.steps, band.low, band.high, color=color, alpha=0.2, linewidth=0)
        panel.set_title(env)
        panel.set_xlabel("environment steps")
        panel.set_ylabel("mean evaluation return")
        panel.grid(alpha=0.3)
        panel.legend(fontsize="small")
    for panel in list(axes.flat)[len(envs):]:
        panel.set_visible(False)
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    path = Path(path)
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path
