"""Reading a sweep's results back: the evaluation curves of every run under a directory."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from replaycore.buffers.registry import BUFFERS
from replaycore.study.dqn.config import keeps_priorities_with
from replaycore.study.dqn.config import PRIORITY_FIELDS, complete_run_info


@dataclass(frozen=True)
class Curve:
    env: str
    buffer: str
    seed: int
    steps: np.ndarray  # int64, increasing
    returns: np.ndarray  # float64 mean evaluation return at each step
    finished: bool
    # What config.json says except env, buffer and seed, flattened to "a.b" keys, less the
    # fields the buffer does not read (run_settings): runs whose settings are equal differ only
    # in the seed and are averaged together.
    settings: dict[str, Any] = field(default_factory=dict)
    run_dir: Path | None = None  # where the run's files are (None: built in memory)
    # The importance-weighted training loss logged with each evaluation (``loss_mean``), NaN
    # where none was logged yet; None when the run logs no loss at all.
    losses: np.ndarray | None = None


def flatten(values: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"config": {"lr": 1}}`` -> ``{"config.lr": 1}``; lists and scalars are leaves, and an
    empty dict has no keys (so ``{}`` and an absent dict read alike)."""
    flat: dict[str, Any] = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def unflatten(flat: dict[str, Any]) -> dict[str, Any]:
    """The inverse of :func:`flatten`: ``{"a.b": 1}`` -> ``{"a": {"b": 1}}``."""
    nested: dict[str, Any] = {}
    for key, value in flat.items():
        *parents, leaf = key.split(".")
        node = nested
        for parent in parents:
            node = node.setdefault(parent, {})
        node[leaf] = value
    return nested


def run_settings(info: dict[str, Any]) -> dict[str, Any]:
    """A run's identity besides env, buffer and seed: its completed config.json
    (``complete_run_info``: its own buffer's options only), flattened, without the fields its
    buffer does not read. A UER run's ``weight_normalization`` played no part in it, so it
    neither tells the run from another nor names it in a label."""
    settings = flatten({k: v for k, v in info.items() if k not in ("env", "buffer", "seed")})
    buffer = info.get("buffer")
    options = info.get("config", {}).get("buffer_options", {}).get(buffer, {}) if isinstance(buffer, str) else {}
    if isinstance(buffer, str) and buffer in BUFFERS and not keeps_priorities_with(buffer, options):
        for name in PRIORITY_FIELDS:
            settings.pop(f"config.{name}", None)
    return settings


def reads_setting(curve: Curve, key: str) -> bool:
    """Whether ``curve``'s run reads the setting ``key``: one its settings hold, or an option of
    its own buffer it left at the default (so ``buffer_options`` holds no key for it)."""
    return key in curve.settings or key.startswith(f"config.buffer_options.{curve.buffer}.")


def load_curves(root: str | Path) -> list[Curve]:
    """Every run directory under ``root`` (any depth) holding config.json and metrics.csv."""
    curves = []
    for config_path in sorted(Path(root).rglob("config.json")):
        run = config_path.parent
        metrics = run / "metrics.csv"
        if not metrics.exists():
            continue
        info = complete_run_info(json.loads(config_path.read_text()))
        with open(metrics, newline="") as f:
            rows = list(csv.DictReader(f))
        if not rows:
            continue
        steps = np.array([int(r["step"]) for r in rows], dtype=np.int64)
        returns = np.array([float(r["eval_return"]) for r in rows], dtype=np.float64)
        losses = None
        if "loss_mean" in rows[0]:
            losses = np.array([float(r["loss_mean"] or "nan") for r in rows], dtype=np.float64)
        settings = run_settings(info)
        curves.append(
            Curve(
                info["env"],
                info["buffer"],
                int(info["seed"]),
                steps,
                returns,
                (run / "done.json").exists(),
                settings,
                run,
                losses,
            )
        )
    return curves


@dataclass(frozen=True)
class SeedBand:
    """The curves of one (env, buffer, settings) over seeds, on the evaluation steps all of
    them reached."""

    env: str
    buffer: str
    seeds: tuple[int, ...]
    steps: np.ndarray
    mean: np.ndarray
    low: np.ndarray  # minimum over seeds
    high: np.ndarray  # maximum over seeds
    # "key=value" settings that tell this band from others of the same env ("" when none do).
    variant: str = ""
    per_seed: np.ndarray | None = None  # (seeds, steps): each seed's returns, in ``seeds`` order

    @property
    def label(self) -> str:
        return f"{self.buffer} {self.variant}".strip()


def align(steps: Sequence[np.ndarray], values: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The steps every series has (each ``steps[i]`` increasing) and a (series, step) table of
    ``values`` at them."""
    common = steps[0]
    for other in steps[1:]:
        common = np.intersect1d(common, other)
    return common, np.stack([v[np.searchsorted(s, common)] for s, v in zip(steps, values)])


def _setting_text(value: Any) -> str:
    """A setting's value as compared between runs: 1 and 1.0 are one value (a config.json
    written by hand or by an older version may hold either)."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    return json.dumps(value, sort_keys=True, default=str)


def _settings_key(settings: dict[str, Any]) -> str:
    return json.dumps({k: _setting_text(v) for k, v in sorted(settings.items())})


def seed_bands(curves: list[Curve]) -> list[SeedBand]:
    """Groups curves by (env, buffer, settings): only curves that differ in nothing but the
    seed are averaged. Where one env holds runs of different settings (another protocol, an
    override), each band's ``variant`` names the settings that differ, so a plot or table
    never merges them silently. Steps are those every seed has (shorter runs cut the band)."""
    groups: dict[tuple[str, str, str], list[Curve]] = {}
    for curve in curves:
        groups.setdefault((curve.env, curve.buffer, _settings_key(curve.settings)), []).append(curve)
    # A setting differs in an env when the runs that read it hold more than one value of it;
    # runs that do not read it (UER and PER's weight_normalization) take no part.
    differing: dict[str, list[str]] = {}
    for env in {env for env, _, _ in groups}:
        firsts = [members[0] for (e, _, _), members in groups.items() if e == env]
        keys = sorted({k for c in firsts for k in c.settings})
        differing[env] = [
            k for k in keys if len({_setting_text(c.settings.get(k)) for c in firsts if reads_setting(c, k)}) > 1
        ]
    bands = []
    for (env, buffer, _), members in sorted(groups.items()):
        members = sorted(members, key=lambda c: c.seed)
        common, table = align([c.steps for c in members], [c.returns for c in members])
        if len(common) == 0:
            continue
        settings = members[0].settings
        # A setting this band's runs lack (another buffer's options) is not named: any two
        # bands still differ in a named one, since at most one of them lacks each key.
        variant = ", ".join(
            f"{key.removeprefix('config.')}={settings[key]}" for key in differing[env] if settings.get(key) is not None
        )
        bands.append(
            SeedBand(
                env,
                buffer,
                tuple(sorted(c.seed for c in members)),
                common,
                table.mean(0),
                table.min(0),
                table.max(0),
                variant,
                table,
            )
        )
    return bands
