"""``replaycore analyze``: the sampling-distribution study from the command line.

Writes, under ``--out``:

* ``entropy.csv`` (``env,sampler,kind,entropy,normalized_entropy``), ``datasets.csv``,
  ``propagation.csv`` and ``summary.md``, rewritten after each environment so a long run
  leaves results as it goes;
* per environment ``<env>/sorted_frequencies.png|csv``, ``<env>/propagation.png|csv`` and,
  for the U-maze, ``<env>/state_maps.png|csv``; ``entropy_overview.png`` across environments.

The defaults (U-maze, LavaCrossing easy, MinAtar Breakout; 50,000 transitions; 5,000 batches
of 64) finish in well under 2 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any
from pathlib import Path

from replaycore.study.cli_arguments import missing_extra_message, positive_int, requires_extra, unknown_env_message
from replaycore.study.env_names import ENV_CHOICES
from replaycore.study.observation_modes import OBSERVATIONS

DEFAULT_ENVS = ("umaze", "lava-easy", "breakout")
DESCRIPTION = (
    "Fills a buffer per environment with random-exploration experience, replays it with every "
    "sampler into a tabular Q-learner, and writes sorted replay frequencies, entropies and value "
    "propagation (CSV, PNG and summary.md) to --out."
)


def _samplers(text: str) -> list[str]:
    from replaycore.study.analysis.study import STUDY_SAMPLERS, sampler_name

    try:
        names = [sampler_name(name.strip().lower()) for name in text.split(",") if name.strip()]
    except ValueError:
        names = []
    if not names:
        raise argparse.ArgumentTypeError(
            f"expected a comma-separated subset of {','.join(STUDY_SAMPLERS)}, got {text!r}"
        )
    return list(dict.fromkeys(names))


def _envs(text: str) -> list[str]:
    return [name.strip() for name in text.split(",") if name.strip()]


class _EnvNames(argparse.Action):
    """``--envs a,b`` as the other commands take it; ``--env a b`` (this command's earlier
    spelling) is accepted too."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        setattr(namespace, self.dest, [name for value in values for name in _envs(value)])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from replaycore.study.analysis.study import STUDY_SAMPLERS, VARIANTS, StudyConfig

    defaults = StudyConfig()  # the study's defaults live there
    parser.add_argument(
        "--envs",
        "--env",
        dest="env",
        nargs="+",
        action=_EnvNames,
        default=list(DEFAULT_ENVS),
        metavar="NAMES",
        help=f"comma-separated environments: {ENV_CHOICES} (default: {','.join(DEFAULT_ENVS)})",
    )
    parser.add_argument(
        "--buffers",
        "--samplers",
        dest="samplers",
        type=_samplers,
        default=list(STUDY_SAMPLERS),
        help=f"comma-separated samplers (default: {','.join(STUDY_SAMPLERS)}): every buffer with its defaults, and "
        + "; ".join(f"{name} = {buffer} with {options}" for name, (buffer, options) in VARIANTS.items()),
    )
    counts = (
        ("--transitions", "transitions", "random-exploration transitions per environment"),
        ("--batches", "batches", "batches drawn by each sampler"),
        ("--batch-size", "batch_size", "transitions per batch"),
        ("--evaluations", "evaluations", "value-propagation checkpoints per sampler"),
    )
    for flag, field, what in counts:
        default = getattr(defaults, field)
        parser.add_argument(flag, type=positive_int, default=default, help=f"{what} (default: {default})")
    parser.add_argument(
        "--seed",
        type=int,
        default=defaults.seed,
        help=f"seed of the data, the buffers and the encoder (default: {defaults.seed})",
    )
    parser.add_argument("--out", type=Path, default=Path("analysis"), help="output directory (default: ./analysis)")
    parser.add_argument(
        "--observation",
        choices=OBSERVATIONS,
        default=defaults.observation,
        help="symbolic (default, fast), image (the paper protocol's 40x40x3) or planes (the cpu "
        "protocol's one-hot grid); with --encoder exact all give the same state partition",
    )
    parser.add_argument(
        "--encoder",
        choices=("exact", "projection"),
        default=defaults.encoder,
        help="state keys: exact byte hash (default) or the thesis's random projection",
    )
    parser.add_argument(
        "--fixed-layout",
        action="store_true",
        help="MiniGrid: one fixed layout (labelled <env>-fixed) instead of a new one per episode",
    )
    parser.add_argument(
        "--importance-weights",
        action="store_true",
        help="scale PER's tabular updates by its importance weights (off by default)",
    )
    parser.add_argument(
        "--step-size",
        "--learning-rate",
        dest="step_size",
        type=float,
        default=defaults.step_size,
        help=f"the tabular learner's step size (default: {defaults.step_size})",
    )
    parser.add_argument("--gamma", type=float, default=defaults.gamma, help=f"discount (default: {defaults.gamma})")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def register(subparsers) -> None:
    """Adds ``analyze`` to the ``replaycore`` command line."""
    parser = subparsers.add_parser(
        "analyze",
        help="sampling distributions, entropies and value propagation of the replay samplers",
        description=DESCRIPTION,
    )
    add_arguments(parser)
    parser.set_defaults(run=run)
    requires_extra(parser, "analysis")


def run(args: argparse.Namespace) -> int:
    """Runs the study and writes its outputs; returns the exit status."""
    from replaycore.study.analysis import plots, report
    from replaycore.study.analysis.study import StudyConfig, study_env

    message = unknown_env_message(args.env)
    if message:  # before any output exists
        print(f"error: --envs: {message}", file=sys.stderr)
        return 2

    config = StudyConfig(
        transitions=args.transitions,
        batches=args.batches,
        batch_size=args.batch_size,
        seed=args.seed,
        gamma=args.gamma,
        step_size=args.step_size,
        evaluations=args.evaluations,
        observation=args.observation,
        encoder=args.encoder,
        fixed_layout=args.fixed_layout,
        importance_weights=args.importance_weights,
    )
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    command = " ".join(["replaycore", "analyze", *(shlex.quote(a) for a in _analyze_arguments(args))])
    studies = []
    for name in args.env:
        with _PhaseBars(name, config, len(args.samplers), disable=args.no_progress) as bars:
            study = study_env(name, args.samplers, config, progress=bars.collected, replay_progress=bars.replayed)
        studies.append(study)
        env_dir = out / study.env.replace("/", "_")
        env_dir.mkdir(exist_ok=True)
        plots.plot_sorted_frequencies(study, env_dir / "sorted_frequencies.png")
        plots.plot_propagation(study, env_dir / "propagation.png")
        if study.cell_keys:
            plots.plot_umaze_maps(study, env_dir / "state_maps.png")
        # Rewritten after every environment, so a long run leaves its results as it goes.
        report.write_entropy_csv(studies, out / "entropy.csv")
        report.write_datasets_csv(studies, out / "datasets.csv")
        report.write_propagation_csv(studies, out / "propagation.csv")
        (out / "summary.md").write_text(report.summary_markdown(studies, config, command))
        plots.plot_entropy_overview(studies, out / "entropy_overview.png")
    print((out / "summary.md").read_text())
    print(f"wrote {out}/entropy.csv, {out}/summary.md and figures under {out}/")
    return 0


class _PhaseBars:
    """The progress of one environment's study as two bars, each with its own unit: transitions
    collected, then batches replayed (one batch costs as much as hundreds of env steps, so one
    bar over both would show a meaningless rate)."""

    def __init__(self, name: str, config, num_samplers: int, *, disable: bool) -> None:
        from tqdm import tqdm

        self._tqdm, self.name, self.disable = tqdm, name, disable
        self.replay_total = num_samplers * config.batches
        self.collect = tqdm(
            total=config.transitions, unit="transition", desc=f"collect {name}", disable=disable, file=sys.stderr
        )
        self.replay: Any = None  # the replay bar, opened when the collection ends

    def collected(self, n: int) -> None:
        self.collect.update(n)

    def replayed(self, n: int) -> None:
        if self.replay is None:
            self.collect.close()
            self.replay = self._tqdm(
                total=self.replay_total, unit="batch", desc=f"replay {self.name}", disable=self.disable, file=sys.stderr
            )
        self.replay.update(n)

    def __enter__(self) -> "_PhaseBars":
        return self

    def __exit__(self, *exc_info) -> None:
        self.collect.close()
        if self.replay is not None:
            self.replay.close()


def _analyze_arguments(args: argparse.Namespace) -> list[str]:
    """The arguments after ``analyze`` on the command line that produced ``args`` (for the record)."""
    if getattr(args, "argv", None) is not None:  # set by main()
        return list(args.argv)
    argv = sys.argv[1:]
    return argv[argv.index("analyze") + 1 :] if "analyze" in argv else []


def main(argv: list[str] | None = None) -> int:
    """Entry point without the rest of the ``replaycore`` CLI (``python -m replaycore.study.analysis.cli``)."""
    parser = argparse.ArgumentParser(prog="replaycore analyze", description=DESCRIPTION)
    add_arguments(parser)
    requires_extra(parser, "analysis")
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    args.argv, args.command = argv, "analyze"
    message = missing_extra_message(args)
    if message:
        print(f"error: {message}", file=sys.stderr)
        return 2
    return run(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
