"""Particle-size distributions of equal-mass cells and the grate (docs/model.md §5, Eq. 20–21).

Every heterarchical cell has the same mass, so a mass fraction is a (weighted)
cell count and d50 is the (weighted) median size.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(inline="always", cache=True)
def cell_pass_probability(size, aperture):
    """Eq. 20 as docs/model.md §5 corrects it, for one cell: p = ⟨1 − s/s_g⟩², zero above s_g."""
    return max(1.0 - size / aperture, 0.0) ** 2


@njit(cache=True)
def _pass_probabilities(sizes, aperture, out):
    # compiled on first use, not at import: most processes that import screening never screen
    for k in range(sizes.size):
        out[k] = cell_pass_probability(sizes[k], aperture)


def pass_probability(sizes, grate_size: float) -> np.ndarray:
    """cell_pass_probability (Eq. 20) of every size (an array of their shape), with the aperture checked."""
    if not grate_size > 0:
        raise ValueError(f"grate size must be positive (got {grate_size})")
    sizes = np.asarray(sizes, dtype=np.float64)
    out = np.empty(sizes.size)
    _pass_probabilities(np.ascontiguousarray(sizes).ravel(), float(grate_size), out)
    return out.reshape(sizes.shape)


def weighted_quantile(sizes, q: float, weights=None) -> float:
    """Size below which a fraction q of the (weighted) mass lies."""
    s = np.ravel(sizes)
    if s.size == 0:  # an empty stream (a continuous product window with nothing passed)
        return float("nan")
    if weights is None:  # equal masses: the order statistic, by partition (no full sort)
        k = max(int(np.ceil(q * s.size)) - 1, 0)
        return float(np.partition(s, k)[k])
    w = np.ravel(weights)
    order = np.argsort(s, kind="stable")
    s, w = s[order], w[order]
    total = w.sum()
    if total <= 0:
        return float("nan")
    cumulative = np.cumsum(w) / total
    return float(s[min(np.searchsorted(cumulative, q), s.size - 1)])


def d50(sizes, weights=None) -> float:
    return weighted_quantile(sizes, 0.5, weights)


def cdf(sizes, grid, weights=None) -> np.ndarray:
    """Mass fraction finer than every size of `grid`."""
    s = np.ravel(sizes)
    w = np.ones_like(s) if weights is None else np.ravel(weights)
    if s.size == 0 or not np.any(w > 0.0):  # no cells, or no mass (a product nothing passed): no distribution
        return np.full(np.shape(grid), np.nan)
    order = np.argsort(s, kind="stable")
    cumulative = np.concatenate([[0.0], np.cumsum(w[order])])
    return cumulative[np.searchsorted(s[order], grid, side="right")] / cumulative[-1]


def row_medians(sizes) -> np.ndarray:
    """d50 of every row (point) of an (N, M) array of equal-mass cells."""
    return np.median(sizes, axis=1)
