"""Size segregation driven by the kinetic-pressure gradient (SPEC §3, Eq. 6–8).

û(s) = (1 − s̃/s) ∇p_k / (ρ_b c_o), s̃ the local harmonic mean size. Large
grains (s > s̃) move up ∇p_k. Σ_b φ_b (1 − s̃/s_b) = 0, so the fluxes of all
sizes sum to zero and swaps realise them.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(parallel=True, cache=True)
def point_size_statistics(sizes):
    """Per point: harmonic mean s̃ (Eq. 8), arithmetic mean s̄, min and max size."""
    n_points, n_cells = sizes.shape
    harmonic = np.empty(n_points)
    mean = np.empty(n_points)
    smallest = np.empty(n_points)
    largest = np.empty(n_points)
    for i in prange(n_points):
        inverse_sum = 0.0
        total = 0.0
        lo = np.inf
        hi = 0.0
        for z in range(n_cells):
            s = sizes[i, z]
            inverse_sum += 1.0 / s
            total += s
            lo = min(lo, s)
            hi = max(hi, s)
        harmonic[i] = n_cells / inverse_sum
        mean[i] = total / n_cells
        smallest[i] = lo
        largest[i] = hi
    return harmonic, mean, smallest, largest


def segregation_drift(grad_pk: np.ndarray, rho_b: np.ndarray, c0: float) -> np.ndarray:
    """g = ∇p_k / (ρ_b c_o) per point (m/s): û(s) = (1 − s̃/s) g."""
    return grad_pk / (rho_b[:, None] * c0)
