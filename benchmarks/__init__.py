"""Benchmarks of the pipeline (docs/benchmarks.md): timing suites in timing/
(`python -m pytest benchmarks/timing --benchmark-only`), studies in studies/
(`python -m benchmarks.studies NAME`), their tables and plots in results/."""
