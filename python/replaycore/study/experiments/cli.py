"""``replaycore train``, ``replaycore sweep`` and ``replaycore plot``.

train   one DQN run of (env, buffer, seed) under a protocol, written to --out
sweep   every (env, buffer, seed) combination, resumable, on local processes or Ray
plot    learning curves (mean with min-max band over seeds) and a summary table of a sweep
collect copy finished runs into a small results tree (replay counters reduced), for committing
report  the figures and tables of a results tree: curves, sampling distributions, summary
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import warnings
from pathlib import Path
from typing import Iterator

from replaycore.buffers.registry import NAMES
from replaycore.study.cli_arguments import csv_list, positive_int, requires_extra, unknown_env_message
from replaycore.study.env_names import ENV_CHOICES


def _seeds(text: str) -> list[int]:
    """``3`` means seeds 0, 1, 2; ``0,5,7`` lists them."""
    if "," not in text:
        return list(range(positive_int(text)))
    try:
        return [int(s) for s in csv_list(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a count or a comma-separated list of seeds, got {text!r}") from None


def _protocol_values(field: str, protocols: tuple[str, ...] | None = None) -> str:
    """``field`` of each protocol per family, for help texts: "cpu 300,000 minigrid / 250,000 minatar; ..."."""
    from replaycore.study.experiments.protocols import PROTOCOLS

    return "; ".join(
        f"{name} "
        + " / ".join(f"{getattr(config, field):,} {family}" for family, config in PROTOCOLS[name].configs.items())
        for name in (protocols or sorted(PROTOCOLS))
    )


def _add_run_options(parser: argparse.ArgumentParser) -> None:
    from replaycore.study.experiments.protocols import PROTOCOLS

    parser.add_argument(
        "--protocol",
        default="cpu",
        choices=sorted(PROTOCOLS),
        help="named settings (default: cpu); see docs/experiments.md",
    )
    starts = _protocol_values("learning_starts", ("cpu",))
    parser.add_argument(
        "--steps",
        type=positive_int,
        default=None,
        help=f"total environment steps (default: the protocol's: {_protocol_values('total_steps')}); "
        f"no gradient update happens before learning_starts ({starts}); the curve has a point every "
        f"eval_every steps ({_protocol_values('eval_every', ('cpu',))}; e.g. --set eval_every=2000 for a short run)",
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one TrainConfig field (JSON value), e.g. --set lr=1e-3; repeatable",
    )
    parser.add_argument("--device", default="cpu", help="cpu, cuda, cuda:N or auto (default: cpu)")
    parser.add_argument("--threads", type=positive_int, default=1, help="torch threads per run (default: 1)")
    parser.add_argument("--out", required=True, type=Path, help="output directory")


def register(subparsers) -> None:
    """Adds ``train``, ``sweep`` and (unless another module did) ``plot``."""
    train = subparsers.add_parser(
        "train",
        help="train DQN with one buffer on one environment",
        description="Trains Double DQN with a replaycore buffer. Writes config.json, "
        "metrics.csv (step,eval_return,...), episodes.csv, speed.json and checkpoints "
        "to --out; running it again on the same --out resumes or skips.",
    )
    train.add_argument("--env", required=True, help=f"environment: {ENV_CHOICES}")
    train.add_argument("--buffer", required=True, choices=NAMES, help="replay buffer")
    train.add_argument("--seed", type=int, default=0, help="seed of every random source (default: 0)")
    _add_run_options(train)
    train.add_argument("--tensorboard", action="store_true", help="also log to OUT/tensorboard")
    train.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    train.add_argument("--fresh", action="store_true", help="ignore a checkpoint in --out and start again")
    train.add_argument(
        "--actors",
        type=positive_int,
        default=None,
        metavar="K",
        help="Ape-X-style actor-learner run on the replay server: K actor processes and one learner "
        "(needs the ray extra; docs/guide/server.md); no resume",
    )
    train.set_defaults(run=run_train)
    requires_extra(train, "torch")

    sweep = subparsers.add_parser(
        "sweep",
        help="run every (env, buffer, seed) combination, resumably",
        description="Runs every combination into OUT/<env>/<buffer>/seed_<S>. Finished "
        "runs are skipped and interrupted ones resume from their checkpoint.",
    )
    sweep.add_argument("--envs", required=True, type=csv_list, help=f"comma-separated environments: {ENV_CHOICES}")
    sweep.add_argument(
        "--buffers",
        type=csv_list,
        default=list(NAMES),
        help=f"comma-separated buffers (default: {','.join(NAMES)})",
    )
    sweep.add_argument(
        "--seeds", type=_seeds, default=[0, 1, 2], help="a count (3: seeds 0,1,2) or a list (default: 3)"
    )
    _add_run_options(sweep)
    sweep.add_argument(
        "--backend", choices=("local", "ray"), default="local", help="local processes (default) or a Ray cluster"
    )
    sweep.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="runs at a time (local: processes, 1 = one after the other in this process; ray: "
        "tasks in flight) (default local: usable CPUs / --threads; ray: as many as Ray schedules)",
    )
    sweep.add_argument("--ray-address", default=None, help="Ray cluster address (default: RAY_ADDRESS or a local one)")
    sweep.add_argument("--dry-run", action="store_true", help="list the runs and their state, run nothing")
    sweep.set_defaults(run=run_sweep)
    requires_extra(sweep, "torch")

    if "plot" not in subparsers.choices:
        plot = subparsers.add_parser(
            "plot",
            help="learning curves and a summary table of a sweep",
            description="Reads every run under each DIR and writes curves.png (mean with "
            "min-max band over seeds, one panel per environment), summary.csv and "
            "summary.md into the first DIR (or --out). Runs of several sweeps with "
            "different settings are drawn apart, labelled by what differs.",
        )
        plot.add_argument("dir", type=Path, nargs="+", help="one or more sweep output directories")
        plot.add_argument(
            "--out", type=Path, default=None, help="where to write the figure and tables (default: the first DIR)"
        )
        add_threshold(plot, halfway=True)
        plot.add_argument("--format", default="png", help="figure format (default: png)")
        plot.set_defaults(run=run_plot)
        requires_extra(plot, "analysis", ("matplotlib",))
    _register_results(subparsers)


def _register_results(subparsers) -> None:
    collect = subparsers.add_parser(
        "collect",
        help="copy finished runs into a small results tree",
        description="Copies every finished run under RUNS into OUT (same relative "
        "paths) with config.json, metrics.csv, episodes.csv, done.json, speed.json, and "
        "the replay counters reduced to sampling.csv and sorted_counts.csv. Runs already "
        "in OUT are skipped.",
    )
    collect.add_argument("runs", type=Path, help="a sweep's output directory")
    collect.add_argument("--out", type=Path, required=True, help="the results tree to add to")
    collect.set_defaults(run=run_collect)

    report = subparsers.add_parser(
        "report",
        help="figures and tables of a results tree",
        description="Writes curves_<env>.png, sampling_<env>.png, sorted_<env>.png, "
        "runs.md, summary.md and summary.csv for the finished runs of every environment "
        "under RESULTS (runs still in progress are left out).",
    )
    report.add_argument("results", type=Path, help="a results tree (replaycore collect) or a sweep's directory")
    report.add_argument("--out", type=Path, required=True, help="where to write the figures and tables")
    add_threshold(report)
    report.add_argument("--format", default="png", help="figure format (default: png)")
    report.add_argument(
        "--envs", type=csv_list, default=None, help="comma-separated environments to report (default: all in RESULTS)"
    )
    report.add_argument(
        "--seeds",
        type=positive_int,
        default=None,
        help="finished runs each claim needs of every environment and buffer (default: per environment, "
        "the most any buffer has there; give the planned number for a grid still running)",
    )
    report.set_defaults(run=run_report)
    requires_extra(report, "analysis", ("matplotlib",))


def run_collect(args: argparse.Namespace) -> int:
    from replaycore.study.experiments.collect import collect

    try:
        new = collect(args.runs, args.out)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for path in new:
        print(f"collected {path}")
    print(f"collect: {len(new)} new run(s) in {args.out}", file=sys.stderr)
    return 0


def run_report(args: argparse.Namespace) -> int:
    from replaycore.study.experiments.report import write_report

    try:
        written = write_report(
            args.results, args.out, threshold=args.threshold, fmt=args.format, envs=args.envs, seeds=args.seeds
        )
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print((args.out / "summary.md").read_text())
    print(f"wrote {len(written)} files to {args.out}", file=sys.stderr)
    skipped = _envs_without_sampling_figures(written, args.format)
    if skipped:
        print(
            f"report: no sampling_<env>.{args.format} or sorted_<env>.{args.format} for {', '.join(skipped)}: "
            f"they need the sampling.csv that `replaycore collect {args.results} --out DIR` writes; report DIR",
            file=sys.stderr,
        )
    return 0


def _envs_without_sampling_figures(written: list[Path], fmt: str) -> list[str]:
    """The environments whose curves the report drew but whose sampling figures it could not."""

    def envs(prefix: str) -> set[str]:
        return {p.name[len(prefix) : -len(fmt) - 1] for p in written if p.name.startswith(prefix)}

    return sorted(envs("curves_") - envs("sampling_"))


def _device_message(device: str) -> str | None:
    """One line when ``--device`` names no device type or a device this machine lacks, else None.
    ``auto`` is always good (the trainer picks CUDA when there is one)."""
    if device == "auto":
        return None
    from replaycore.torch_output import resolve_device

    try:
        resolve_device(device, label=f"--device {device}")
    except ValueError as error:
        return str(error)
    return None


def add_threshold(parser: argparse.ArgumentParser, halfway: bool = False) -> None:
    """``--threshold``, with one default for every command that takes it."""

    def level(text: str) -> float | None:
        if halfway and text == "halfway":
            return None
        try:
            return float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected a number{' or halfway' if halfway else ''}, got {text!r}"
            ) from None

    parser.add_argument(
        "--threshold",
        type=level,
        default=0.0,
        help="return level for 'first step mean >= threshold' (default: 0"
        + ("; halfway: halfway between the lowest and highest mean return of each environment)" if halfway else ")"),
    )


def _check_buffers(names: list[str]) -> None:
    unknown = [n for n in names if n not in NAMES]
    if unknown:
        raise SystemExit(f"unknown buffer(s) {unknown}; expected some of {', '.join(NAMES)}")


def run_train(args: argparse.Namespace) -> int:
    import shutil

    import torch

    from replaycore.study.dqn.run_directory import RunMismatch
    from replaycore.study.dqn.trainer import RunInputError, check_inputs
    from replaycore.study.experiments.protocols import run_config
    from replaycore.study.experiments.worker import train_run

    # Every input is checked before anything is written to --out (or --fresh deletes anything).
    message = unknown_env_message([args.env])
    if message:
        print(f"error: --env: {message}", file=sys.stderr)
        return 2
    message = _device_message(args.device)
    if message:
        print(f"error: {message}", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    try:
        config = run_config(args.protocol, args.env, args.buffer, args.overrides, args.steps)
    except (ValueError, TypeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if getattr(args, "actors", None) is not None:
        if config.agent != "dqn":
            print(
                f"error: --actors: the actor-learner trains the dqn agent only, got agent {config.agent!r}",
                file=sys.stderr,
            )
            return 2
        try:
            from replaycore.study.actor_learner import run_train_actors
        except ImportError as error:
            print(f"error: --actors: {error}", file=sys.stderr)
            return 2
        with one_line_warnings():
            return run_train_actors(args, config)
    try:  # the env, network, optimiser and buffer the options make, built and discarded
        check_inputs(args.env, args.buffer, config, args.out, seed=args.seed, device=args.device)
    except RunInputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if args.fresh and args.out.exists():
        for name in ("checkpoint", "done.json", "config.json"):
            path = args.out / name
            shutil.rmtree(path) if path.is_dir() else path.unlink(missing_ok=True)
    already_done = (args.out / "done.json").exists()
    with one_line_warnings():
        try:
            result = train_run(
                args.protocol,
                args.env,
                args.buffer,
                config,
                out_dir=args.out,
                seed=args.seed,
                device=args.device,
                progress=not args.no_progress,
                tensorboard=args.tensorboard,
                resume=not args.fresh,
            )
        except RunMismatch as error:  # raised before the run writes anything
            print(f"error: {error}", file=sys.stderr)
            return 2
    if already_done:
        print(
            f"train: {result.out_dir} is already done ({result.steps} steps, done.json); nothing ran. "
            f"--fresh trains it again, or give another --out",
            file=sys.stderr,
        )
    print(
        json.dumps(
            {
                "out_dir": str(result.out_dir),
                "steps": result.steps,
                "updates": result.updates,
                "final_eval_return": result.final_eval_return,
                "steps_per_second": round(result.steps_per_second, 1),
                "buffer_share": round(result.buffer_share, 4),
            }
        )
    )
    return 0


@contextlib.contextmanager
def one_line_warnings() -> Iterator[None]:
    """The library's own warnings as messages to the command's user: always shown, as one line
    each, even where warnings are made errors (the test suite makes replaycore's so)."""
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        warnings.filterwarnings("default", module=r"replaycore(\.|$)")
        yield


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings as one line each: the command's user needs the message, not the source line."""
    print(f"warning: {message}", file=sys.stderr)


def run_sweep(args: argparse.Namespace) -> int:
    from replaycore.study.experiments.grid import plan
    from replaycore.study.experiments.protocols import config_for

    _check_buffers(args.buffers)
    message = unknown_env_message(args.envs)
    if message:
        print(f"error: --envs: {message}", file=sys.stderr)
        return 2
    message = _device_message(args.device)
    if message:
        print(f"error: {message}", file=sys.stderr)
        return 2
    try:
        for env in args.envs:  # unknown env / family without this protocol: fail before any run
            for buffer in args.buffers:
                config_for(args.protocol, env, buffer).with_overrides(args.overrides)
    except (ValueError, TypeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    specs = plan(
        args.out,
        args.envs,
        args.buffers,
        args.seeds,
        protocol=args.protocol,
        steps=args.steps,
        overrides=args.overrides,
        device=args.device,
        threads=args.threads,
    )
    states = {spec: spec.status() for spec in specs}
    todo = [spec for spec in specs if states[spec] != "done"]
    counts = {s: list(states.values()).count(s) for s in ("done", "interrupted", "new")}
    print(
        f"sweep: {len(specs)} runs ({counts['done']} done, {counts['interrupted']} to resume, "
        f"{counts['new']} new) -> {args.out}",
        file=sys.stderr,
    )
    if args.dry_run:
        for spec in specs:
            print(f"{states[spec]:12s} {spec.out_dir}")
        return 0
    args.out.mkdir(parents=True, exist_ok=True)

    def report(result: dict) -> None:
        if result["ok"]:
            print(
                f"done   {result['out_dir']}: final eval return {result['final_eval_return']}, "
                f"{result['steps_per_second']:.0f} steps/s",
                file=sys.stderr,
            )
        else:
            print(f"FAILED {result['out_dir']}: {result['error']}", file=sys.stderr)

    if args.backend == "ray":
        from replaycore.study.experiments.ray_backend import run_ray

        try:
            results = run_ray(todo, address=args.ray_address, workers=args.workers, on_result=report)
        except ImportError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
    else:
        from replaycore.study.experiments.local_backend import default_workers, run_local

        workers = args.workers or default_workers(args.threads)
        results = run_local(todo, workers=min(workers, max(len(todo), 1)), on_result=report)
    failed = [r for r in results if not r["ok"]]
    for result in failed:
        print(result["traceback"], file=sys.stderr)
    print(f"sweep: {len(results) - len(failed)} runs finished, {len(failed)} failed", file=sys.stderr)
    return 1 if failed else 0


def run_plot(args: argparse.Namespace) -> int:
    from replaycore.study.experiments.plots import plot_bands
    from replaycore.study.experiments.results import load_curves, seed_bands
    from replaycore.study.experiments.summary import summarize, to_markdown, write_csv

    bands = seed_bands([curve for directory in args.dir for curve in load_curves(directory)])
    if not bands:
        print(f"error: no run with metrics.csv under {' '.join(map(str, args.dir))}", file=sys.stderr)
        return 1
    for env in sorted({b.env for b in bands if b.variant}):
        variants = sorted({b.variant for b in bands if b.env == env})
        print(
            f"warning: {env} holds runs of {len(variants)} different settings; they are plotted and tabled apart, "
            f"not averaged: {' | '.join(variants)}",
            file=sys.stderr,
        )
    out = args.out or args.dir[0]
    out.mkdir(parents=True, exist_ok=True)
    figure = plot_bands(bands, out / f"curves.{args.format}")
    rows = summarize(bands, args.threshold)
    write_csv(rows, out / "summary.csv")
    table = to_markdown(rows)
    (out / "summary.md").write_text(table + "\n")
    print(table)
    print(f"wrote {figure}, {out / 'summary.csv'}, {out / 'summary.md'}", file=sys.stderr)
    return 0
