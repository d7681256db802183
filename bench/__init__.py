"""replaycore's benchmarks: pytest-benchmark files (``pytest bench/ --benchmark-enable``), the
side-by-side comparison with the peers (``python -m bench.compare_peers``), its timing inside a
training step (``python -m bench.in_training_loop``), and the reference workload
(:mod:`bench.workload`) and timing loop (:mod:`bench.timing`) they share.
docs/benchmarks.md has the current results."""
