"""Timing suites (pytest-benchmark): python -m pytest benchmarks/timing --benchmark-only (see conftest.py)."""


def per_second(benchmark, amount: float, name: str) -> None:
    """extra_info[name]: `amount` (e.g. the cell-steps of one call) per second of the median call."""
    benchmark.extra_info[name] = amount / benchmark.stats.stats.median
