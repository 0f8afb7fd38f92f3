"""Benchmarks of the pipeline: `python -m benchmarks NAME [ARGS]` (docs/benchmarks.md)."""
