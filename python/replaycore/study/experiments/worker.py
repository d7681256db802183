"""The function every backend runs: one RunSpec in, a small result dict out (never raises,
so one failing run does not stop a sweep)."""

from __future__ import annotations

import traceback
from typing import Any

from replaycore.study.experiments.grid import RunSpec


def train_run(protocol: str, env: str, buffer: str, config: Any, **train_kwargs: Any) -> Any:
    """One DQN run under the named ``protocol`` (``config`` is its ``run_config``): ``train``,
    with the protocol recorded in config.json. The command line's ``train`` and every sweep
    backend (``run_spec``) run through it."""
    from replaycore.study.dqn.trainer import train

    return train(env, buffer, config, extra_config={"protocol": protocol}, **train_kwargs)


def run_spec(spec: RunSpec, progress: bool = False) -> dict[str, Any]:
    """Trains (or resumes, or skips when finished) the run ``spec`` describes."""
    result: dict[str, Any] = {
        "env": spec.env,
        "buffer": spec.buffer,
        "seed": spec.seed,
        "out_dir": spec.out_dir,
        "status_before": spec.status(),
    }
    try:
        import torch

        from replaycore.study.experiments.protocols import run_config

        torch.set_num_threads(spec.threads)
        config = run_config(spec.protocol, spec.env, spec.buffer, spec.overrides, spec.steps)
        run = train_run(
            spec.protocol,
            spec.env,
            spec.buffer,
            config,
            out_dir=spec.out_dir,
            seed=spec.seed,
            device=spec.device,
            progress=progress,
        )
        result.update(
            ok=True,
            steps=run.steps,
            final_eval_return=run.final_eval_return,
            steps_per_second=run.steps_per_second,
            buffer_share=run.buffer_share,
        )
    except Exception as error:  # noqa: BLE001 - reported, and the sweep goes on
        result.update(ok=False, error=f"{type(error).__name__}: {error}", traceback=traceback.format_exc())
    return result
