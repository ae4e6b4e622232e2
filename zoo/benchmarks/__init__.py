"""Benchmark suites of `python -m zoo.bench`; each `run(cfg)` returns (metrics, markdown section)."""
