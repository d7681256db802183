"""Runs a sweep's RunSpecs on local processes (the default backend).

``workers == 1`` runs them one after the other in this process (deterministic order, easy
to debug); more workers use a ``spawn`` process pool, one run per process at a time.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Callable, Sequence

from replaycore.experiments.grid import RunSpec
from replaycore.experiments.worker import run_spec


def run_local(specs: Sequence[RunSpec], *, workers: int = 1,
              on_result: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    if workers < 1:
        raise ValueError(f"workers: expected a positive integer, got {workers}")
    results: list[dict[str, Any]] = []
    if workers == 1:
        for spec in specs:
            result = run_spec(spec, progress=True)
            results.append(result)
            if on_result:
                on_result(result)
        return results
    context = multiprocessing.get_context("spawn")  # no fork of a process holding torch threads
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures = [pool.submit(run_spec, spec) for spec in specs]
        for future in as_completed(futures):
            result = future.result()
            results.append(result)
            if on_result:
                on_result(result)
    return results
