"""The mill scene: its parameters resolved from the pipeline config (params), its outputs
(output) and the comparison of runs (compare)."""
