"""pyplot for every figure of the pipeline, drawn to files only: the one place that picks
matplotlib's backend. Plotting modules import `plt` from here."""
from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt

# Agg: the rules run without a display (cluster nodes, batch jobs), and no window may open.
# pyplot resolves its backend at the first figure, so setting it after the import holds.
matplotlib.use("Agg")

__all__ = ["plt"]
