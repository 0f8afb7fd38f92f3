"""The paper's histogram–gradient swap scheme (Eq. 14–16; see the package docstring)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from hetmill.common.graph import CellGraph
from hetmill.model.mechanisms.segregation import face_harmonic_mean, row_harmonic_span, segregation_drift
from hetmill.model.mechanisms.swaps.common import (
    MAX_SUBSTEPS,
    DiffusivityAtPoints,
    StepReport,
    SwapInputs,
    SwapScheme,
    check_state,
    check_substeps,
    swap_cells,
)
from hetmill.model.rng import STREAM_LATE_PARTNER, STREAM_LATE_SWAP, STREAM_PARTNER, STREAM_SWAP, mix64, step_key, uniform


@njit(inline="always", cache=True)
def _bin_position(sizes, labels, use_labels, i, z, log_lo, log_width):
    """A cell's continuous coordinate on the bin centres: its label, or its
    log-size (bin b is centred at b; the nearest bin is round(position))."""
    if use_labels:
        return float(labels[i, z])
    return (np.log(sizes[i, z]) - log_lo) / log_width - 0.5


@njit(inline="always", cache=True)
def _nearest_bin(position, n_bins):
    return min(max(int(np.floor(position + 0.5)), 0), n_bins - 1)


@njit(parallel=True, cache=True)
def _point_statistics(sizes, labels, use_labels, log_lo, log_width, n_bins, with_histogram):
    """Per point: s̃ (Eq. 8), the smallest and largest size (segregation's
    statistics, shared with every other consumer) and, for mixing only, the
    bin fractions φ_b."""
    n_points, n_cells = sizes.shape
    harmonic = np.empty(n_points)
    smallest = np.empty(n_points)
    largest = np.empty(n_points)
    phi = np.zeros((n_points, n_bins if with_histogram else 1))
    for i in prange(n_points):
        harmonic[i], smallest[i], largest[i] = row_harmonic_span(sizes, i)
        if with_histogram:
            # The last two distinct sizes seen keep their bins: a bidisperse
            # state or labels then costs no log per cell.
            key_a = -1.0
            key_b = -1.0
            bin_a = 0
            bin_b = 0
            for z in range(n_cells):
                key = labels[i, z] if use_labels else sizes[i, z]
                if key == key_a:
                    b = bin_a
                elif key == key_b:
                    b = bin_b
                else:
                    b = _nearest_bin(_bin_position(sizes, labels, use_labels, i, z, log_lo, log_width), n_bins)
                    key_b, bin_b = key_a, bin_a
                    key_a, bin_a = key, b
                phi[i, b] += 1.0
            for b in range(n_bins):
                phi[i, b] /= n_cells
    return harmonic, smallest, largest, phi


@njit(parallel=True, cache=True)
def _least_squares_gradients(phi, neighbour_start, neighbour_other, neighbour_offset, gradient_operator):
    """∇φ_b at every point from a weighted least-squares fit over its neighbours.

    gradient_operator[i] is the precomputed (Σ w d dᵀ)⁻¹ of point i."""
    n_points, n_bins = phi.shape
    grad = np.zeros((n_points, n_bins, 2))
    for i in prange(n_points):
        for b in range(n_bins):
            rx = 0.0
            ry = 0.0
            for k in range(neighbour_start[i], neighbour_start[i + 1]):
                j = neighbour_other[k]
                dphi = phi[j, b] - phi[i, b]
                rx += neighbour_offset[k, 0] * dphi
                ry += neighbour_offset[k, 1] * dphi
            grad[i, b, 0] = gradient_operator[i, 0, 0] * rx + gradient_operator[i, 0, 1] * ry
            grad[i, b, 1] = gradient_operator[i, 1, 0] * rx + gradient_operator[i, 1, 1] * ry
    return grad


@njit(cache=True)
def _max_degree(neighbour_start):
    """Most faces of any point: the size of a per-cell buffer of face rates."""
    return np.max(np.diff(neighbour_start)) if neighbour_start.shape[0] > 1 else 0


@njit(inline="always", cache=True)
def _mixing_velocity(position, n_bins, i, diffusivity, phi, grad):
    """−D ∇φ_b/φ_b for a cell at `position`, φ_b and ∇φ_b interpolated linearly
    between the two nearest bins (paper §2.4); zero where the fraction is."""
    if diffusivity[i] == 0.0 or n_bins < 2:
        return 0.0, 0.0
    b0 = min(max(int(np.floor(position)), 0), n_bins - 2)
    w = min(1.0, max(0.0, position - b0))
    fraction = (1.0 - w) * phi[i, b0] + w * phi[i, b0 + 1]
    if fraction <= 0.0:
        return 0.0, 0.0
    gx = -diffusivity[i] * ((1.0 - w) * grad[i, b0, 0] + w * grad[i, b0 + 1, 0]) / fraction
    gy = -diffusivity[i] * ((1.0 - w) * grad[i, b0, 1] + w * grad[i, b0 + 1, 1]) / fraction
    return gx, gy


@njit(inline="always", cache=True)
def _face_rate(k, inverse_size, mx, my, i, face_harmonic, drift, neighbour_normal, neighbour_l_over_v):
    """⟨f_k⟩ of face k (CSR index) of point i for a cell of size 1/inverse_size
    and mixing velocity m: l_k/V_i [v·n_k]⁺, v = (1 − s̃_k/s) g + m."""
    factor = 1.0 - face_harmonic[k] * inverse_size
    vx = factor * drift[i, 0] + mx
    vy = factor * drift[i, 1] + my
    # Macaulay bracket: the other side sends the opposite flux
    return max((vx * neighbour_normal[k, 0] + vy * neighbour_normal[k, 1]) * neighbour_l_over_v[k], 0.0)


@njit(cache=True)
def _cell_face_rates(s, position, n_bins, i, face_harmonic, drift, diffusivity, phi, grad,
                     neighbour_start, neighbour_normal, neighbour_l_over_v, rates):
    """rates[k] = ⟨f_k⟩ for a cell of size s at point i (Eq. 15 without the 1/ρ*);
    returns Σ_k rates[k]."""
    mx, my = _mixing_velocity(position, n_bins, i, diffusivity, phi, grad)
    total = 0.0
    for k in range(neighbour_start[i], neighbour_start[i + 1]):
        f = _face_rate(k, 1.0 / s, mx, my, i, face_harmonic, drift, neighbour_normal, neighbour_l_over_v)
        rates[k - neighbour_start[i]] = f
        total += f
    return total


# Slack on the bound: the cell rates are the same arithmetic, so rounding differs by ulps.
_BOUND_SLACK = 1.0 + 1e-12


@njit(parallel=True, cache=True)
def _point_rate_bounds(face_harmonic, smallest, largest, drift, diffusivity, phi, grad,
                       neighbour_start, neighbour_normal, neighbour_l_over_v):
    """An upper bound of Σ_k ⟨f_k⟩ over every cell a point holds, from O(N_g)
    work instead of O(M).

    On face k a cell's velocity is v_k = (1 − s̃_k/s) g + m(w): affine in 1/s,
    which lies in [1/s_max, 1/s_min], and in m, the interpolated mixing
    velocity of its bin segment, which, as a ratio of two linear functions
    of w, runs along the straight segment between its values at the ends of
    the w a cell can have there (w < 1/2 when the upper bin is empty, w ≥ 1/2
    when the lower one is). Σ_k [v_k·n_k]⁺ is convex in (1/s, m), so its
    largest value is at a corner. The zero mixing velocity (a cell in an
    empty bin) is a corner too."""
    n_points = smallest.shape[0]
    n_bins = phi.shape[1]
    bound = np.zeros(n_points)
    for i in prange(n_points):
        best = 0.0
        n_segments = max(n_bins - 1, 0) if diffusivity[i] > 0.0 else 0
        for c in range(1 + 2 * n_segments):
            gx = 0.0
            gy = 0.0
            if c > 0:
                b0 = (c - 1) // 2
                lower = phi[i, b0] > 0.0
                upper = phi[i, b0 + 1] > 0.0
                if not (lower or upper):
                    continue
                if (c - 1) % 2 == 0:
                    w = 0.0 if lower else 0.5
                else:
                    w = 1.0 if upper else 0.5
                gx, gy = _mixing_velocity(b0 + w, n_bins, i, diffusivity, phi, grad)
            for inverse_size in (1.0 / smallest[i], 1.0 / largest[i]):
                total = 0.0
                for k in range(neighbour_start[i], neighbour_start[i + 1]):
                    total += _face_rate(k, inverse_size, gx, gy, i, face_harmonic, drift, neighbour_normal,
                                        neighbour_l_over_v)
                best = max(best, total)
        bound[i] = best * _BOUND_SLACK
    return bound


def _paper_choose_impl(sizes, labels, use_labels, log_lo, log_width, n_bins, face_harmonic, drift, diffusivity,
                       phi, grad, bound, neighbour_start, neighbour_normal, neighbour_l_over_v, dt, p_max, clip,
                       point_substeps, chosen_count, chosen_cell, chosen_face, key):
    """Each cell picks at most one face with one uniform draw u (P_k = ⟨f_k⟩Δt/n_i).

    A cell's Σ_k P_k is at most its point's bound × Δt/n_i, so u above that
    needs no rates: only the few cells that may swap compute them, and the
    outcome is the one the full computation gives. The picks of point i are
    listed in chosen_cell/chosen_face[i, :chosen_count[i]]. Sets
    point_substeps[i] = n_i from the bound (1 when clipping). Returns the
    number of clipped cells."""
    n_points, n_cells = sizes.shape
    max_degree = _max_degree(neighbour_start)
    clipped = np.zeros(n_points, dtype=np.int64)
    for i in prange(n_points):  # prange is a plain range in the serial build
        point_substeps[i] = 1 if clip else max(1, int(np.ceil(bound[i] * dt / p_max)))
        sub_dt = dt / point_substeps[i]
        threshold = bound[i] * sub_dt
        rates = np.empty(max_degree)
        count = 0
        for z in range(n_cells):
            u = uniform(key, i * n_cells + z)
            if u >= threshold:
                continue
            position = _bin_position(sizes, labels, use_labels, i, z, log_lo, log_width) if n_bins > 1 else 0.0
            total = _cell_face_rates(sizes[i, z], position, n_bins, i, face_harmonic, drift, diffusivity, phi, grad,
                                     neighbour_start, neighbour_normal, neighbour_l_over_v, rates)
            scale = sub_dt
            if total * sub_dt > 1.0:  # only reachable with the volume-averaged Δt_m
                scale = 1.0 / total
                clipped[i] += 1
            cumulative = 0.0
            for k in range(neighbour_start[i + 1] - neighbour_start[i]):
                cumulative += rates[k] * scale
                if u < cumulative:
                    chosen_cell[i, count] = z
                    chosen_face[i, count] = k
                    count += 1
                    break
        chosen_count[i] = count
    return clipped.sum()


# On small graphs the barrier of a parallel region costs more than the work
# (it dominated on a loaded 2-core machine): use the serial build there.
_paper_choose_parallel = njit(parallel=True, cache=True)(_paper_choose_impl)
_paper_choose_serial = njit(cache=True)(_paper_choose_impl)
PARALLEL_MIN_CELLS = 50_000


@njit(cache=True)
def _paper_apply(sizes, carried, neighbour_start, neighbour_other, chosen_count, chosen_cell, chosen_face,
                 arrived, key):
    """Carry out the picks, point by point (serial: a swap touches two points),
    each with a uniformly drawn cell of the chosen neighbour. arrived marks the
    slots whose cell came from elsewhere this step: the point's bound does not
    cover them in the later sub-steps."""
    n_cells = sizes.shape[1]
    swaps = 0
    for i in range(sizes.shape[0]):
        for c in range(chosen_count[i]):
            z = chosen_cell[i, c]
            j = neighbour_other[neighbour_start[i] + chosen_face[i, c]]
            zp = int(uniform(key, i * n_cells + z) * n_cells)
            swap_cells(sizes, carried, i, z, j, zp)
            arrived[i, z] = True
            arrived[j, zp] = True
            swaps += 1
    return swaps


@dataclass
class PaperScheme(SwapScheme):
    """The paper's histogram–gradient swap scheme (see the module docstring).

    size_range: (s_lo, s_hi) of the log-spaced bins, m. label_row: optional
    row of the carried array holding integer labels; when given, cells are
    binned by label (colours), not by size. timestep: "local" (Δt_c from the
    largest Σ_k P_k = p_max, with local sub-steps) or "volume_average"
    (Eq. 19's Δt_m, probabilities clipped at one)."""

    graph: CellGraph
    seed: int
    n_bins: int
    size_range: tuple
    p_max: float = 0.5
    timestep: str = "local"
    label_row: int | None = None  # carried row of integer labels to bin by, instead of the sizes

    def __post_init__(self):
        if self.timestep not in ("local", "volume_average"):
            raise ValueError(f"timestep must be 'local' or 'volume_average' (got {self.timestep!r})")
        if self.n_bins < 1:
            raise ValueError("the histogram needs at least one bin")
        lo, hi = self.size_range
        if not (0 < lo <= hi):
            raise ValueError(f"size_range must satisfy 0 < s_lo <= s_hi (got {self.size_range})")
        g = self.graph
        # Neighbour lists in CSR order: the other cell, the offset to it, the
        # outward normal and l/V_i of each face of point i.
        order_edges = g.neighbour_edge
        owner = np.repeat(np.arange(g.n_cells), np.diff(g.neighbour_start))
        first = g.edges[order_edges, 0]
        is_first = first == owner
        other = np.where(is_first, g.edges[order_edges, 1], first)
        sign = np.where(is_first, 1.0, -1.0)
        self._neighbour_owner = owner
        self._neighbour_other = np.ascontiguousarray(other)
        self._neighbour_normal = np.ascontiguousarray(g.edge_normals[order_edges] * sign[:, None])
        self._neighbour_l_over_v = np.ascontiguousarray(g.edge_lengths[order_edges] / g.volumes[owner])
        offset = g.centres[other] - g.centres[owner]
        self._neighbour_offset = np.ascontiguousarray(offset / np.sum(offset ** 2, axis=1)[:, None])  # w = 1/d²
        moment = np.zeros((g.n_cells, 2, 2))
        np.add.at(moment, owner, offset[:, :, None] * offset[:, None, :] / np.sum(offset ** 2, axis=1)[:, None, None])
        # A point with collinear neighbours, or none, has a singular moment: regularise it
        # on the graph's scale (its gradient is then ~0 across the missing direction).
        scale = max(float(np.max(np.abs(moment), initial=0.0)), 1e-300)
        singular = np.abs(np.linalg.det(moment)) <= 1e-12 * scale ** 2
        moment[singular] += np.eye(2) * scale * 1e-9
        self._gradient_operator = np.ascontiguousarray(np.linalg.inv(moment))
        self._diffusivity = DiffusivityAtPoints()
        self._log_lo = np.log(lo)
        self._log_width = (np.log(hi) - np.log(lo)) / self.n_bins if hi > lo else 1.0

    def _labels(self, sizes, labels):
        """(labels, use_labels) as the kernels take them; checks a label range."""
        if labels is None:
            return sizes, False
        if labels.min() < 0 or labels.max() >= self.n_bins or np.any(labels != np.floor(labels)):
            raise ValueError(f"labels must be integers in 0..{self.n_bins - 1}")
        return labels, True

    def bin_positions(self, sizes, labels=None):
        """Every cell's continuous position on the bin centres (what the kernels compute per cell)."""
        if labels is not None:
            return np.asarray(self._labels(sizes, labels)[0], dtype=np.float64)
        return (np.log(sizes) - self._log_lo) / self._log_width - 0.5

    def point_fields(self, sizes, inputs: SwapInputs, labels=None):
        """Everything the per-cell rates read: per face (CSR order) s̃_k, the
        harmonic mean of both points' cells; per point the smallest and largest
        size, drift g, D, φ_b and ∇φ_b."""
        n = self.graph.n_cells
        label_view, use_labels = self._labels(sizes, labels)
        mixing = inputs.diffusivity is not None
        harmonic, smallest, largest, phi = _point_statistics(sizes, label_view, use_labels, self._log_lo,
                                                             self._log_width, self.n_bins, mixing)
        drift = (segregation_drift(inputs.grad_pk, inputs.rho_b, inputs.c0) if inputs.grad_pk is not None
                 else np.zeros((n, 2)))
        if mixing:
            diffusivity = self._diffusivity(inputs, sizes)
            grad = _least_squares_gradients(phi, self.graph.neighbour_start, self._neighbour_other,
                                            self._neighbour_offset, self._gradient_operator)
        else:  # no mixing: no histogram, no gradient work
            diffusivity = np.zeros(n)
            grad = np.zeros((n, 1, 2))
        face_harmonic = face_harmonic_mean(harmonic[self._neighbour_owner], harmonic[self._neighbour_other])
        return (face_harmonic, smallest, largest, np.ascontiguousarray(drift), np.ascontiguousarray(diffusivity),
                phi, grad)

    def rate_bounds(self, fields) -> np.ndarray:
        """Per point, an upper bound of any of its cells' Σ_k ⟨f_k⟩ (1/s)."""
        return _point_rate_bounds(*fields, self.graph.neighbour_start, self._neighbour_normal,
                                  self._neighbour_l_over_v)

    def critical_dt(self, sizes, inputs: SwapInputs, labels=None) -> np.ndarray:
        """Δt_c of every point: the Δt at which its bound of Σ_k P_k is p_max
        (the bound also sets the sub-steps, so Δt_c takes none)."""
        rate = self.rate_bounds(self.point_fields(sizes, inputs, labels))
        with np.errstate(divide="ignore"):
            return np.where(rate > 0, self.p_max / rate, np.inf)

    def stable_dt(self, sizes, inputs: SwapInputs, quantile: float = 1.0, labels=None) -> float:
        """Δt for the whole graph. "local": p_max over the `quantile` of the points'
        largest rates (1.0: the min of Δt_c, no sub-steps at the start; below 1 the
        few fastest points sub-step locally). "volume_average": Eq. 19's Δt_m."""
        dt_c = self.critical_dt(sizes, inputs, labels)
        finite = np.isfinite(dt_c)
        if not finite.any():
            return np.inf
        if self.timestep == "local":
            return float(self.p_max / np.quantile(self.p_max / dt_c[finite], quantile))
        v = self.graph.volumes[finite]
        return float(np.sum(dt_c[finite] * v) / np.sum(v))

    def advance(self, sizes, carried, dt: float, inputs: SwapInputs, step: int, slot_of_point=None) -> StepReport:
        """SwapScheme.advance. The kernels work by point: with slot_of_point the
        state is gathered into point order, advanced and scattered back."""
        check_state(sizes, carried, self.graph)
        if not inputs.active or self.graph.n_edges == 0:
            return StepReport()
        if slot_of_point is None:
            return self._advance_by_point(sizes, carried, dt, inputs, step)
        by_point, carried_by_point = sizes[slot_of_point], carried[:, slot_of_point]
        report = self._advance_by_point(by_point, carried_by_point, dt, inputs, step)
        sizes[slot_of_point], carried[:, slot_of_point] = by_point, carried_by_point
        return report

    def _advance_by_point(self, sizes, carried, dt, inputs, step) -> StepReport:
        labels = None if self.label_row is None else carried[self.label_row]
        fields = self.point_fields(sizes, inputs, labels)
        face_harmonic, _, _, drift, diffusivity, phi, grad = fields
        bound = self.rate_bounds(fields)
        clip = self.timestep == "volume_average"
        if not clip:
            check_substeps(float(np.max(bound, initial=0.0)) * dt / self.p_max, dt, "paper")
        label_view, use_labels = self._labels(sizes, labels)
        n_points, n_cells = sizes.shape
        substeps = np.empty(n_points, dtype=np.int64)
        chosen_count = np.empty(n_points, dtype=np.int64)
        chosen_cell = np.empty((n_points, n_cells), dtype=np.int32)
        chosen_face = np.empty((n_points, n_cells), dtype=np.int32)
        arrived = np.zeros((n_points, n_cells), dtype=np.bool_)
        kernel_args = (self._log_lo, self._log_width, phi.shape[1], face_harmonic, drift, diffusivity, phi, grad, bound,
                       self.graph.neighbour_start)
        # First sub-step: every point decides from the state at the start of the
        # step (parallel), then the swaps are applied.
        choose = _paper_choose_parallel if sizes.size >= PARALLEL_MIN_CELLS else _paper_choose_serial
        clipped = choose(sizes, label_view, use_labels, *kernel_args, self._neighbour_normal,
                         self._neighbour_l_over_v, dt, self.p_max, clip, substeps, chosen_count, chosen_cell,
                         chosen_face, step_key(self.seed, step, STREAM_SWAP))
        swaps = _paper_apply(sizes, carried, self.graph.neighbour_start, self._neighbour_other, chosen_count,
                             chosen_cell, chosen_face, arrived, step_key(self.seed, step, STREAM_PARTNER))
        # Local sub-stepping: the few points whose rates need n_i > 1 take their
        # remaining sub-steps in one serial kernel (tiny Voronoi cells can need
        # thousands: a Python loop over them cost seconds per step).
        busy = np.flatnonzero(substeps > 1)
        if busy.size:
            late_swaps, late_clipped = _paper_late_substeps(
                sizes, carried, label_view, use_labels, *kernel_args, self._neighbour_other,
                self._neighbour_normal, self._neighbour_l_over_v, dt, self.p_max, clip, busy, substeps, arrived,
                step_key(self.seed, step, STREAM_LATE_SWAP), step_key(self.seed, step, STREAM_LATE_PARTNER))
            swaps += late_swaps
            clipped += late_clipped
        return StepReport(int(substeps.max()), float(substeps.mean()), clipped / sizes.size, int(swaps), n_points)


@njit(cache=True)
def _paper_late_substeps(sizes, carried, labels, use_labels, log_lo, log_width, n_bins, face_harmonic, drift,
                         diffusivity, phi, grad, bound, neighbour_start, neighbour_other, neighbour_normal,
                         neighbour_l_over_v, dt, p_max, clip, busy_points, point_substeps, arrived, swap_key,
                         partner_key):
    """Sub-steps 1 .. n_i−1 of the busy points, each swap applied at once.

    The point fields (s̃, φ_b, ∇φ_b) stay those of the step's start; a cell's
    bin position is recomputed from the cell now in the slot. The bound skips
    the rates of the cells the point held at the start (arrived = False) only.
    A cell that arrived faster than n_i allows splits its sub-step further
    (local mode), so no probability exceeds p_max."""
    n_points, n_cells = sizes.shape
    n_max = 0
    for p in range(busy_points.shape[0]):
        n_max = max(n_max, point_substeps[busy_points[p]])
    rates = np.empty(_max_degree(neighbour_start))
    swaps = 0
    clipped = 0
    for r in range(1, n_max):
        for p in range(busy_points.shape[0]):
            i = busy_points[p]
            if r >= point_substeps[i]:
                continue
            sub_dt = dt / point_substeps[i]
            threshold = bound[i] * sub_dt
            for z in range(n_cells):
                index = (r * n_points + i) * n_cells + z
                u = uniform(swap_key, index)
                if u >= threshold and not arrived[i, z]:
                    continue
                position = _bin_position(sizes, labels, use_labels, i, z, log_lo, log_width) if n_bins > 1 else 0.0
                total = _cell_face_rates(sizes[i, z], position, n_bins, i, face_harmonic, drift, diffusivity, phi,
                                         grad, neighbour_start, neighbour_normal, neighbour_l_over_v, rates)
                n_split = 1 if clip else min(max(1, int(np.ceil(total * sub_dt / p_max))), MAX_SUBSTEPS)
                scale = sub_dt / n_split
                if total * scale > 1.0:
                    scale = 1.0 / total
                    clipped += 1
                for split in range(n_split):
                    if split > 0:
                        u = uniform(mix64(swap_key + np.uint64(split)), index)
                    cumulative = 0.0
                    moved = False
                    for k in range(neighbour_start[i + 1] - neighbour_start[i]):
                        cumulative += rates[k] * scale
                        if u < cumulative:
                            j = neighbour_other[neighbour_start[i] + k]
                            zp = int(uniform(partner_key, index) * n_cells)
                            swap_cells(sizes, carried, i, z, j, zp)
                            arrived[i, z] = True
                            arrived[j, zp] = True
                            swaps += 1
                            moved = True
                            break
                    if moved:
                        break
    return swaps, clipped

