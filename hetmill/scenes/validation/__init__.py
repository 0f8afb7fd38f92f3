"""The validation scene: lattices with exact solutions (lattices) and the runs that
measure the swap schemes against them (run)."""
