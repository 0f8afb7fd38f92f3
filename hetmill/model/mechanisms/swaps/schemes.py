"""The swap schemes by name (docs/model.md §3.6, §3.7)."""
from __future__ import annotations

import numpy as np

from hetmill.common.graph import CellGraph
from hetmill.model.mechanisms.swaps.pair import PairScheme
from hetmill.model.mechanisms.swaps.paper import PaperScheme

SCHEMES = ("pair", "paper")


def make_scheme(name: str, graph: CellGraph, seed: int, M: int, size_range, n_species: int = 0, **options):
    """The swap scheme `name` ("pair" or "paper") for states of M cells per point."""
    if name == "pair":
        return PairScheme(graph, seed, **options)
    if name == "paper":
        n_bins = max(int(round(np.sqrt(M))), n_species, 1)
        return PaperScheme(graph, seed, n_bins, tuple(size_range), **options)
    raise ValueError(f"unknown scheme {name!r}; choose one of {SCHEMES}")
