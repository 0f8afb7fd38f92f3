"""Mask-aware bilinear interpolation of grid fields at arbitrary points.

Plain bilinear interpolation next to the charge boundary would mix in the
zeros outside the mask (halving rho_b in the outer half cell and losing mass);
here the four corner weights are restricted to mask cells and renormalised,
which extrapolates the boundary cells' values up to the boundary.
"""
from __future__ import annotations

import numpy as np


def bilinear_weights(x: np.ndarray, y: np.ndarray, points: np.ndarray, mask: np.ndarray):
    """Corner indices (k, 4) into the flattened grid and weights (k, 4), rows summing to 1.

    Points with no mask cell among their four corners get zero weights (value nan).
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    hx, hy = x[1] - x[0], y[1] - y[0]
    fx = (points[:, 0] - x[0]) / hx
    fy = (points[:, 1] - y[0]) / hy
    i0 = np.clip(np.floor(fx).astype(np.int64), 0, x.size - 2)
    j0 = np.clip(np.floor(fy).astype(np.int64), 0, y.size - 2)
    tx = np.clip(fx - i0, 0.0, 1.0)
    ty = np.clip(fy - j0, 0.0, 1.0)
    nx = x.size
    corners = np.stack([j0 * nx + i0, j0 * nx + i0 + 1, (j0 + 1) * nx + i0, (j0 + 1) * nx + i0 + 1], axis=1)
    w = np.stack([(1 - tx) * (1 - ty), tx * (1 - ty), (1 - tx) * ty, tx * ty], axis=1)
    w = w * mask.ravel()[corners]
    total = w.sum(axis=1, keepdims=True)
    w = np.divide(w, total, out=np.zeros_like(w), where=total > 0)
    return corners, w


class GridSampler:
    """Samples any (ny, nx) field at fixed points with one set of weights."""

    def __init__(self, x, y, mask, points):
        self.corners, self.weights = bilinear_weights(x, y, points, mask)
        self.inside = self.weights.sum(axis=1) > 0

    def __call__(self, field: np.ndarray) -> np.ndarray:
        values = (np.asarray(field, dtype=np.float64).ravel()[self.corners] * self.weights).sum(axis=1)
        return np.where(self.inside, values, np.nan)


def sample(x, y, mask, field, points) -> np.ndarray:
    return GridSampler(x, y, mask, points)(field)
