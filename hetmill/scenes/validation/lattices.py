"""Validation lattices of docs/model.md §3: a structured square lattice and an
unstructured Voronoi lattice of random points, both on a W × H rectangle
with its origin at the bottom-left corner (z = y = height above the bottom)."""
from __future__ import annotations

import numpy as np
from scipy.spatial import Voronoi

from hetmill.common.graph import CellGraph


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


def _clipped_voronoi(points, width, height):
    """Voronoi diagram whose first len(points) cells are clipped exactly to the
    rectangle, with their areas and centroids.

    Clipping uses the mirror trick: reflecting the points across the four
    sides makes the sides Voronoi faces, so the cells of the original points
    are the clipped cells and no polygon clipping is needed. Only points in a
    band along each side (ten mean spacings) are mirrored: farther ones cannot
    touch a cell's faces, and the areas summing to W × H checks that."""
    band = 10.0 * np.sqrt(width * height / len(points))
    x, y = points[:, 0], points[:, 1]
    mirrored = [points,
                np.column_stack([-x, y])[x < band],
                np.column_stack([2 * width - x, y])[x > width - band],
                np.column_stack([x, -y])[y < band],
                np.column_stack([x, 2 * height - y])[y > height - band]]
    vor = Voronoi(np.vstack(mirrored))
    # Every cell's polygon as one flat vertex list: areas and centroids by the shoelace formula, vectorised.
    regions = [vor.regions[r] for r in vor.point_region[:len(points)]]
    counts = np.array([len(r) for r in regions])
    start = np.repeat(np.cumsum(counts) - counts, counts)
    flat = np.concatenate(regions)
    position = np.arange(flat.size) - start
    following = flat[start + (position + 1) % np.repeat(counts, counts)]
    x, y = vor.vertices[flat, 0], vor.vertices[flat, 1]
    xn, yn = vor.vertices[following, 0], vor.vertices[following, 1]
    cross = x * yn - xn * y
    owner = np.repeat(np.arange(len(points)), counts)
    signed = 0.5 * np.bincount(owner, cross, minlength=len(points))
    volumes = np.abs(signed)
    centroids = np.column_stack([np.bincount(owner, (x + xn) * cross, minlength=len(points)),
                                 np.bincount(owner, (y + yn) * cross, minlength=len(points))]) / (6.0 * signed[:, None])
    return vor, volumes, centroids


def voronoi_lattice(n_points: int, width: float, height: float, seed: int, lloyd_iterations: int = 0) -> CellGraph:
    """Voronoi cells of uniformly random points, clipped exactly to the rectangle.

    lloyd_iterations > 0 moves every point to its cell's centroid that many
    times (Lloyd's algorithm): the cells stay unstructured polygons, but
    their areas even out, like the equal-mass points of the mill (a swap
    moves V_i/M and returns V_j/M, so unequal volumes bias the fluxes).
    """
    if n_points < 2:
        raise ValueError(f"a Voronoi lattice needs at least 2 points (got {n_points})")
    if lloyd_iterations < 0:
        raise ValueError(f"lloyd_iterations must be >= 0 (got {lloyd_iterations})")
    rng = np.random.default_rng(seed)
    points = rng.random((n_points, 2)) * [width, height]
    vor, volumes, centroids = _clipped_voronoi(points, width, height)
    for _ in range(lloyd_iterations):
        points = centroids
        vor, volumes, centroids = _clipped_voronoi(points, width, height)
    if not np.isclose(volumes.sum(), width * height, rtol=1e-9):
        raise RuntimeError(f"Voronoi cells cover {volumes.sum():.6g} m², not the {width * height:.6g} m² rectangle")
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
