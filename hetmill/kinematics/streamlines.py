"""Closed streamlines at equal delta-psi, traced automatically by contouring psi.

Stream tube k (k = 1..n, from the boundary inwards) lies between the levels
(k-1) dpsi and k dpsi of |psi|, dpsi = |psi_eye| / n, so every tube carries
the same mass flux. Its streamline is a contour inside the tube (at the level
`tube_levels` picks so Voronoi faces fall on tube edges), traced with
contourpy (marching squares, shipped with matplotlib). A contour
is kept only if it is a closed loop around the eye, stays inside the charge
domain and lies inside the previous kept loop (no crossing); everything
rejected is listed with its reason.
"""
from __future__ import annotations

from dataclasses import dataclass

import contourpy
import numpy as np
from matplotlib.path import Path as MplPath

from .stream_function import StreamFunction


def polygon_area(xy: np.ndarray) -> float:
    """Signed shoelace area of a closed or open ring (m^2; > 0 counter-clockwise)."""
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def closed_loops(x, y, z, level):
    """Closed contour rings at `level` (last vertex dropped) and the count of open ones."""
    gen = contourpy.contour_generator(x, y, z, name="serial", line_type="Separate")
    loops, n_open = [], 0
    for line in gen.lines(level):
        if line.shape[0] >= 4 and np.allclose(line[0], line[-1]):
            loops.append(np.ascontiguousarray(line[:-1]))
        else:
            n_open += 1
    return loops, n_open


def enclosed_area(x, y, psi_abs: np.ndarray, eye_xy, levels: np.ndarray) -> np.ndarray:
    """Area (m^2) of the largest closed contour around the eye at each level (0 if none)."""
    rings = [_largest_loop_around(x, y, psi_abs, eye_xy, level) for level in levels]
    return np.array([0.0 if r is None else abs(polygon_area(r)) for r in rings])


def _largest_loop_around(x, y, psi_abs, eye_xy, level):
    loops, _ = closed_loops(x, y, psi_abs, level)
    around = [r for r in loops if MplPath(r).contains_point(eye_xy)]
    return max(around, key=lambda r: abs(polygon_area(r))) if around else None


def domain_polygon(x, y, psi_abs: np.ndarray, eye_xy, mask: np.ndarray, iterations: int = 30) -> np.ndarray:
    """The charge domain: the outermost streamline psi = psi_0 that encloses the mask's area.

    The mask's own outline is a staircase; a low contour of psi (psi = 0 on the
    mask's faces) is smooth, encloses every streamline (contours of one field
    nest) and, with psi_0 found by bisection, has exactly the mask's area, so the
    tessellation keeps the charge's mass (if even the lowest contour encloses
    less, e.g. at sharp corners, that one is used). Returned counter-clockwise.
    """
    target = float(mask.sum() * (x[1] - x[0]) * (y[1] - y[0]))
    low, high = 0.0, 0.5 * float(psi_abs.max())
    # psi = 0 lies on the mask's faces, so the lowest contour has about the mask's area
    best = _largest_loop_around(x, y, psi_abs, eye_xy, 1e-9 * high)
    for _ in range(iterations):
        level = 0.5 * (low + high)
        ring = _largest_loop_around(x, y, psi_abs, eye_xy, level)
        if ring is None or abs(polygon_area(ring)) < target:
            high = level
        else:
            low, best = level, ring
    if best is None:
        raise ValueError("no closed contour of psi encloses the charge's area around the eye")
    # psi = 0 sits on the staircase of mask faces, so the lowest contours zigzag by
    # ~h/4; two passes of a (1/4, 1/2, 1/4) vertex average remove that (vertices are
    # ~h/2 apart, so corners round off by well under a cell)
    for _ in range(2):
        best = 0.25 * np.roll(best, 1, axis=0) + 0.5 * best + 0.25 * np.roll(best, -1, axis=0)
    return best if polygon_area(best) > 0 else best[::-1].copy()


def tube_levels(x, y, psi_abs: np.ndarray, eye_xy, domain_area: float, psi_eye: float, n: int,
                excess_area=None, regularisation: float = 0.03, samples_per_tube: int = 4) -> np.ndarray:
    """The |psi| level of each tube's streamline, so Voronoi faces fall on tube edges.

    A Voronoi face between two streamlines lies half-way between them, not at
    the psi level that separates their tubes; near the eye, where tubes are
    unevenly spaced, the middle psi level then gives the inner rings 5-10 %
    too little area. In the effective radius r(psi) = sqrt(A(psi)/pi)
    (A = area enclosed by the psi contour) the positions d_k solve, in the
    least-squares sense, (d_k + d_k+1)/2 = r(k dpsi) for k = 1..n-1, pulled
    weakly towards the tubes' middle levels and kept inside their tubes.
    excess_area (n-1,) moves target k outwards so it encloses that much less
    area (m^2): the correction run_kinematics measures on a tessellation.
    """
    dpsi = psi_eye / n
    samples = dpsi * np.arange(1, n * samples_per_tube) / samples_per_tube
    level_grid = np.concatenate([[0.0], samples, [psi_eye]])
    area = np.concatenate([[domain_area], enclosed_area(x, y, psi_abs, eye_xy, samples), [0.0]])
    area = np.minimum.accumulate(area)              # enclosed area can only shrink inwards
    radius_of = lambda level: np.sqrt(np.interp(level, level_grid, area) / np.pi)  # noqa: E731
    edges = radius_of(dpsi * np.arange(n + 1))      # edges[0] outer wall .. edges[n] = 0
    middle = radius_of(dpsi * (np.arange(1, n + 1) - 0.5))
    rows = np.zeros((2 * n - 1, n))
    rhs = np.zeros(2 * n - 1)
    k = np.arange(n - 1)
    rows[k, k] = rows[k, k + 1] = 0.5
    rhs[: n - 1] = edges[1:n] if excess_area is None else np.sqrt(
        np.maximum(edges[1:n] ** 2 + np.asarray(excess_area) / np.pi, 0.0))
    rows[n - 1 + np.arange(n), np.arange(n)] = regularisation
    rhs[n - 1:] = regularisation * middle
    d = np.linalg.lstsq(rows, rhs, rcond=None)[0]
    outer, inner = edges[:-1], edges[1:]
    d = np.clip(d, inner + 0.2 * (outer - inner), outer - 0.2 * (outer - inner))
    # invert r(psi): area decreases with level, so interpolate on the reversed arrays
    return np.interp(-np.pi * d**2, -area, level_grid)


@dataclass(frozen=True)
class Streamlines:
    loops: list            # accepted rings (m, 2), counter-clockwise as contoured
    tube_index: np.ndarray  # tube k (1 = outermost) of every accepted loop
    levels: np.ndarray      # |psi| level of every accepted loop
    dpsi: float             # tube width in |psi| (kg/(m s))
    rejected: list          # {"tube": k, "level": ..., "reason": ...}


def oriented_psi(sf: StreamFunction) -> np.ndarray:
    """psi with the sign that makes the eye a maximum (tubes are bands of it)."""
    if not np.isfinite(sf.psi_eye) or sf.psi_eye == 0:
        raise ValueError("no closed flow: the stream function is zero everywhere "
                         "(zero velocity field?)")
    return sf.psi * np.sign(sf.psi_eye)


def trace_streamlines(sf: StreamFunction, x, y, domain: np.ndarray, n_streamlines: int,
                      excess_area=None) -> Streamlines:
    """Contour every tube's streamline; keep the closed, nested ones around the eye."""
    if n_streamlines < 1:
        raise ValueError("n_streamlines must be at least 1")
    psi_abs = oriented_psi(sf)
    dpsi = abs(sf.psi_eye) / n_streamlines
    tube_level = tube_levels(x, y, psi_abs, sf.eye_xy, abs(polygon_area(domain)), abs(sf.psi_eye),
                             n_streamlines, excess_area)
    domain_path = MplPath(domain)
    accepted, tubes, levels, rejected = [], [], [], []
    outer_path = domain_path
    for k in range(1, n_streamlines + 1):
        level = float(tube_level[k - 1])
        loops, n_open = closed_loops(x, y, psi_abs, level)
        around_eye = [ring for ring in loops if MplPath(ring).contains_point(sf.eye_xy)]
        reason = None
        if not around_eye:
            reason = (f"no closed contour around the eye ({len(loops)} closed elsewhere, "
                      f"{n_open} open)")
        else:
            ring = max(around_eye, key=lambda r: abs(polygon_area(r)))
            if not domain_path.contains_points(ring).all():
                reason = "leaves the charge domain"
            elif not outer_path.contains_points(ring).all():
                reason = "crosses the previous streamline"
        if reason is not None:
            rejected.append({"tube": k, "level": level, "reason": reason})
            continue
        if polygon_area(ring) < 0:
            ring = ring[::-1].copy()
        accepted.append(ring)
        tubes.append(k)
        levels.append(level)
        outer_path = MplPath(ring)
    if not accepted:
        raise ValueError(f"no closed streamline could be traced: {rejected[:3]}")
    return Streamlines(loops=accepted, tube_index=np.array(tubes), levels=np.array(levels),
                       dpsi=dpsi, rejected=rejected)
