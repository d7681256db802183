"""Reading a sweep's results back: the evaluation curves of every run under a directory."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Curve:
    env: str
    buffer: str
    seed: int
    steps: np.ndarray  # int64, increasing
    returns: np.ndarray  # float64 mean evaluation return at each step
    finished: bool


def load_curves(root: str | Path) -> list[Curve]:
    """Every run directory under ``root`` (any depth) holding config.json and metrics.csv."""
    curves = []
    for config_path in sorted(Path(root).rglob("config.json")):
        run = config_path.parent
        metrics = run / "metrics.csv"
        if not metrics.exists():
            continue
        info = json.loads(config_path.read_text())
        with open(metrics, newline="") as f:
            rows = list(csv.DictReader(f))
        if not rows:
            continue
        steps = np.array([int(r["step"]) for r in rows], dtype=np.int64)
        returns = np.array([float(r["eval_return"]) for r in rows], dtype=np.float64)
        curves.append(Curve(info["env"], info["buffer"], int(info["seed"]), steps, returns,
                            (run / "done.json").exists()))
    return curves


@dataclass(frozen=True)
class SeedBand:
    """The curves of one (env, buffer) over seeds, on the evaluation steps all of them reached."""

    env: str
    buffer: str
    seeds: tuple[int, ...]
    steps: np.ndarray
    mean: np.ndarray
    low: np.ndarray  # minimum over seeds
    high: np.ndarray  # maximum over seeds


def seed_bands(curves: list[Curve]) -> list[SeedBand]:
    """Groups curves by (env, buffer); steps are those every seed has (shorter runs cut the band)."""
    groups: dict[tuple[str, str], list[Curve]] = {}
    for curve in curves:
        groups.setdefault((curve.env, curve.buffer), []).append(curve)
    bands = []
    for (env, buffer), members in sorted(groups.items()):
        common = members[0].steps
        for curve in members[1:]:
            common = np.intersect1d(common, curve.steps)
        if len(common) == 0:
            continue
        table = np.stack([c.returns[np.searchsorted(c.steps, common)] for c in members])
        bands.append(SeedBand(env, buffer, tuple(c.seed for c in members), common, table.mean(0), table.min(0),
                              table.max(0)))
    return bands
