"""Validation lattices of SPEC §3: a structured square lattice and an
unstructured Voronoi lattice of random points, both on a W × H rectangle
with its origin at the bottom-left corner (z = y = height above the bottom)."""
from __future__ import annotations

import numpy as np
from scipy.spatial import Voronoi

from hetmill.graph import CellGraph


def structured_lattice(nx: int, ny: int, width: float, height: float) -> CellGraph:
    """nx × ny square (or rectangular) cells; cell (row r, column c) is index r*nx + c."""
    if nx < 1 or ny < 1:
        raise ValueError(f"structured lattice needs nx, ny >= 1 (got {nx} × {ny})")
    hx, hy = width / nx, height / ny
    cols, rows = np.meshgrid(np.arange(nx), np.arange(ny))
    index = rows * nx + cols
    centres = np.column_stack([((cols + 0.5) * hx).ravel(), ((rows + 0.5) * hy).ravel()])
    horizontal = np.column_stack([index[:, :-1].ravel(), index[:, 1:].ravel()])
    vertical = np.column_stack([index[:-1, :].ravel(), index[1:, :].ravel()])
    edges = np.vstack([horizontal, vertical])
    lengths = np.concatenate([np.full(len(horizontal), hy), np.full(len(vertical), hx)])
    normals = np.vstack([np.tile([1.0, 0.0], (len(horizontal), 1)), np.tile([0.0, 1.0], (len(vertical), 1))])
    return CellGraph(np.full(nx * ny, hx * hy), centres, edges, lengths, normals)


def voronoi_lattice(n_points: int, width: float, height: float, seed: int) -> CellGraph:
    """Voronoi cells of uniformly random points, clipped exactly to the rectangle.

    Clipping uses the mirror trick: reflecting the points across the four
    sides makes the sides Voronoi faces, so the cells of the original points
    are the clipped cells and no polygon clipping is needed.
    """
    if n_points < 2:
        raise ValueError(f"a Voronoi lattice needs at least 2 points (got {n_points})")
    rng = np.random.default_rng(seed)
    points = rng.random((n_points, 2)) * [width, height]
    mirrored = [points,
                np.column_stack([-points[:, 0], points[:, 1]]),
                np.column_stack([2 * width - points[:, 0], points[:, 1]]),
                np.column_stack([points[:, 0], -points[:, 1]]),
                np.column_stack([points[:, 0], 2 * height - points[:, 1]])]
    vor = Voronoi(np.vstack(mirrored))
    volumes = np.empty(n_points)
    for i in range(n_points):
        polygon = vor.vertices[vor.regions[vor.point_region[i]]]
        x, y = polygon[:, 0], polygon[:, 1]
        volumes[i] = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    ridge_points = np.asarray(vor.ridge_points)
    inside = (ridge_points[:, 0] < n_points) & (ridge_points[:, 1] < n_points)
    pairs = np.sort(ridge_points[inside], axis=1)
    ridge_vertices = np.asarray([vor.ridge_vertices[k] for k in np.flatnonzero(inside)])
    a, b = vor.vertices[ridge_vertices[:, 0]], vor.vertices[ridge_vertices[:, 1]]
    lengths = np.linalg.norm(b - a, axis=1)
    keep = lengths > 1e-12 * max(width, height)  # degenerate (zero-length) faces carry no flux
    pairs, lengths = pairs[keep], lengths[keep]
    separation = points[pairs[:, 1]] - points[pairs[:, 0]]
    normals = separation / np.linalg.norm(separation, axis=1)[:, None]  # a Voronoi face is perpendicular to it
    return CellGraph(volumes, points, pairs, lengths, normals)
