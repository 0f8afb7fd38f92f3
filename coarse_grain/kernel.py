"""Gaussian coarse-graining kernel on a 2-D grid of cell centres (Numba).

Each particle deposits weights w_k (mass, momentum, volume, virial, ...) as
w_k * phi(r - r_p) with the 2-D Gaussian phi = exp(-|r|^2 / 2 W^2), cut off at
|r| = 3 W and normalised on the grid itself: the sampled weights of one
particle sum to 1 / h^2, so the grid integral of every deposited quantity
equals the sum over particles exactly (mass is conserved to round-off,
whatever W/h). Only cells of the domain (inside the shell) receive weight and
the normalisation runs over those, so a particle at the wall keeps all its
mass inside the mill instead of smearing it through the shell. The cost is
linear in the particle count: each particle touches the
(2 ceil(3W/h) + 1)^2 cells of its stencil.

Threads: the particles are split into N_CHUNKS fixed chunks, each with its
own accumulation grid, summed in chunk order afterwards, so the result does
not depend on the number of threads.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

#: Fixed number of particle chunks (and partial grids): more than the cores
#: of a workstation, few enough that summing the partial grids is cheap.
N_CHUNKS = 8

CUTOFF_WIDTHS = 3.0


@njit(cache=True)
def _deposit_range(x, y, weights, start, end, x0, y0, h, nx, ny, width, domain, grid):
    """Deposit particles start..end-1 onto grid (ny, nx, n_weights); return #outside."""
    cutoff2 = (CUTOFF_WIDTHS * width) ** 2
    half = int(np.ceil(CUTOFF_WIDTHS * width / h))
    stencil = 2 * half + 1
    dx2 = np.empty(stencil)
    dy2 = np.empty(stencil)
    ex = np.empty(stencil)
    ey = np.empty(stencil)
    inv_two_w2 = 0.5 / (width * width)
    n_weights = weights.shape[1]
    outside = 0
    for p in range(start, end):
        # cell containing the particle; cell i has its centre at x0 + h (i + 1/2)
        ic = int(np.floor((x[p] - x0) / h))
        jc = int(np.floor((y[p] - y0) / h))
        i_lo = max(ic - half, 0)
        i_hi = min(ic + half, nx - 1)
        j_lo = max(jc - half, 0)
        j_hi = min(jc + half, ny - 1)
        if i_lo > i_hi or j_lo > j_hi:
            outside += 1
            continue
        for i in range(i_lo, i_hi + 1):
            d = x0 + h * (i + 0.5) - x[p]
            dx2[i - i_lo] = d * d
            ex[i - i_lo] = np.exp(-d * d * inv_two_w2)
        for j in range(j_lo, j_hi + 1):
            d = y0 + h * (j + 0.5) - y[p]
            dy2[j - j_lo] = d * d
            ey[j - j_lo] = np.exp(-d * d * inv_two_w2)
        total = 0.0
        for j in range(j_hi - j_lo + 1):
            for i in range(i_hi - i_lo + 1):
                if dx2[i] + dy2[j] <= cutoff2 and domain[j_lo + j, i_lo + i]:
                    total += ex[i] * ey[j]
        if total == 0.0:
            outside += 1
            continue
        scale = 1.0 / (total * h * h)
        for j in range(j_hi - j_lo + 1):
            for i in range(i_hi - i_lo + 1):
                if dx2[i] + dy2[j] <= cutoff2 and domain[j_lo + j, i_lo + i]:
                    phi = ex[i] * ey[j] * scale
                    for k in range(n_weights):
                        grid[j_lo + j, i_lo + i, k] += weights[p, k] * phi
    return outside


@njit(parallel=True, cache=True)
def _deposit_chunks(x, y, weights, x0, y0, h, nx, ny, width, domain, partial_grids):
    n = x.size
    n_chunks = partial_grids.shape[0]
    outside = np.zeros(n_chunks, dtype=np.int64)
    for c in prange(n_chunks):
        start = (c * n) // n_chunks
        end = ((c + 1) * n) // n_chunks
        outside[c] = _deposit_range(x, y, weights, start, end, x0, y0, h, nx, ny, width,
                                    domain, partial_grids[c])
    return outside.sum()


class Grid:
    """Square cells of side h; `x`, `y` are cell centres; arrays are (ny, nx)."""

    def __init__(self, x0: float, y0: float, h: float, nx: int, ny: int):
        self.x0, self.y0, self.h, self.nx, self.ny = float(x0), float(y0), float(h), int(nx), int(ny)

    @classmethod
    def covering(cls, half_extent: float, h: float) -> "Grid":
        """Grid centred on the origin covering [-half_extent, half_extent]^2."""
        n = int(np.ceil(2.0 * half_extent / h))
        return cls(-0.5 * n * h, -0.5 * n * h, h, n, n)

    @property
    def x(self) -> np.ndarray:
        return self.x0 + self.h * (np.arange(self.nx) + 0.5)

    @property
    def y(self) -> np.ndarray:
        return self.y0 + self.h * (np.arange(self.ny) + 0.5)

    @property
    def cell_area(self) -> float:
        return self.h * self.h

    def disc(self, radius: float) -> np.ndarray:
        """(ny, nx) bool: cell centres within `radius` of the origin."""
        xx, yy = np.meshgrid(self.x, self.y)
        return np.hypot(xx, yy) <= radius


class Accumulator:
    """Running kernel sums of n_weights per-particle quantities over many frames.

    `domain` (ny, nx) bool: the cells that may receive weight (default: all).
    """

    def __init__(self, grid: Grid, width: float, n_weights: int, domain: np.ndarray | None = None):
        if not width > 0:
            raise ValueError(f"kernel width must be positive, got {width}")
        if grid.h > width:
            raise ValueError(f"grid spacing {grid.h} m is coarser than the kernel width {width} m: "
                             "the kernel would not be resolved")
        self.grid = grid
        self.width = float(width)
        if domain is None:
            domain = np.ones((grid.ny, grid.nx), dtype=bool)
        if domain.shape != (grid.ny, grid.nx):
            raise ValueError(f"domain shape {domain.shape} is not the grid's {(grid.ny, grid.nx)}")
        self.domain = np.ascontiguousarray(domain, dtype=np.bool_)
        self.partial = np.zeros((N_CHUNKS, grid.ny, grid.nx, n_weights))
        self.outside = 0

    def add(self, x: np.ndarray, y: np.ndarray, weights: np.ndarray) -> None:
        g = self.grid
        weights = np.ascontiguousarray(weights, dtype=np.float64)
        if weights.ndim != 2 or weights.shape[0] != x.size or x.size != y.size:
            raise ValueError(f"weights {weights.shape} do not match {x.size} particles")
        self.outside += int(_deposit_chunks(np.ascontiguousarray(x, dtype=np.float64),
                                            np.ascontiguousarray(y, dtype=np.float64),
                                            weights, g.x0, g.y0, g.h, g.nx, g.ny, self.width,
                                            self.domain, self.partial))

    def total(self) -> np.ndarray:
        """Summed grids, shape (n_weights, ny, nx), in fixed chunk order."""
        summed = self.partial[0].copy()
        for c in range(1, N_CHUNKS):
            summed += self.partial[c]
        return np.ascontiguousarray(np.moveaxis(summed, -1, 0))


@njit(cache=True)
def _bilinear(field, occupied, x0, y0, h, x, y):
    ny, nx = field.shape
    out = np.empty(x.size)
    for p in range(x.size):
        # fractional index in cell-centre coordinates, clamped to the grid
        fx = min(max((x[p] - x0) / h - 0.5, 0.0), nx - 1.000001)
        fy = min(max((y[p] - y0) / h - 0.5, 0.0), ny - 1.000001)
        i = int(fx)
        j = int(fy)
        tx = fx - i
        ty = fy - j
        total = 0.0
        weight = 0.0
        for dj in range(2):
            for di in range(2):
                if occupied[j + dj, i + di]:
                    w = (tx if di else 1.0 - tx) * (ty if dj else 1.0 - ty)
                    total += w * field[j + dj, i + di]
                    weight += w
        out[p] = total / weight if weight > 0.0 else np.nan
    return out


def interpolate(grid: Grid, field: np.ndarray, occupied: np.ndarray, x: np.ndarray,
                y: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of a cell-centred (ny, nx) field at points, over the
    `occupied` cells only (renormalised), so that the empty cells beyond the shell,
    where the field is undefined, do not pull a wall particle's value towards 0.
    NaN where none of the four surrounding cells is occupied."""
    return _bilinear(np.ascontiguousarray(field, dtype=np.float64),
                     np.ascontiguousarray(occupied, dtype=np.bool_), grid.x0, grid.y0, grid.h,
                     np.ascontiguousarray(x, dtype=np.float64),
                     np.ascontiguousarray(y, dtype=np.float64))
