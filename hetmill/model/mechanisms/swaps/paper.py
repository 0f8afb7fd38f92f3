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


# Fixed work units of the parallel kernels (each a contiguous range of points), so that a
# unit's scratch buffers are allocated once per call and not per point; every point's
# result is its own, so neither the units nor the thread count change a bit of it.
N_UNITS = 64


def _serial_and_parallel(impl):
    """Serial and parallel builds of one kernel: on small graphs the barrier of a
    parallel region costs more than the work (it dominated on a loaded 2-core machine)."""
    return njit(cache=True)(impl), njit(parallel=True, cache=True)(impl)


@njit(inline="always", cache=True)
def _count_equal(keys, i, key):
    """How many cells of row i have this key (a loop the compiler vectorises)."""
    n = 0
    for z in range(keys.shape[1]):
        n += keys[i, z] == key
    return n


@njit(inline="always", cache=True)
def _row_histogram(sizes, labels, use_labels, i, log_lo, log_width, phi):
    """phi[i] = the bin fractions φ_b of row i.

    A row of one or two distinct keys (sizes, or labels) is counted by whole-row
    comparisons. Otherwise the last two distinct keys seen keep their bin and their count
    in registers, so a few sizes cost no log and no memory update per cell. The counts are
    exact, so φ_b is that of adding 1.0 per cell."""
    n_cells = sizes.shape[1]
    n_bins = phi.shape[1]
    keys = labels if use_labels else sizes
    for b in range(n_bins):
        phi[i, b] = 0.0
    key_a = keys[i, 0]
    count_a = _count_equal(keys, i, key_a)
    bin_a = _nearest_bin(_bin_position(sizes, labels, use_labels, i, 0, log_lo, log_width), n_bins)
    if count_a < n_cells:
        other = 0
        while keys[i, other] == key_a:
            other += 1
        count_b = _count_equal(keys, i, keys[i, other])
        if count_a + count_b == n_cells:
            phi[i, bin_a] += count_a
            phi[i, _nearest_bin(_bin_position(sizes, labels, use_labels, i, other, log_lo, log_width), n_bins)] += \
                count_b
        else:
            key_a = -1.0
            key_b = -1.0
            bin_a = 0
            bin_b = 0
            count_a = 0
            count_b = 0
            for z in range(n_cells):
                key = keys[i, z]
                if key == key_a:
                    count_a += 1
                elif key == key_b:
                    count_b += 1
                else:
                    phi[i, bin_b] += count_b
                    key_b, bin_b, count_b = key_a, bin_a, count_a
                    key_a, count_a = key, 1
                    bin_a = _nearest_bin(_bin_position(sizes, labels, use_labels, i, z, log_lo, log_width), n_bins)
            phi[i, bin_b] += count_b
            phi[i, bin_a] += count_a
    else:
        phi[i, bin_a] += count_a
    for b in range(n_bins):
        phi[i, b] /= n_cells


def _point_statistics_impl(sizes, labels, use_labels, log_lo, log_width, with_sizes, with_histogram, harmonic,
                           smallest, largest, phi):
    """Per point, into the given arrays: s̃ (Eq. 8), the smallest and largest size
    (segregation's statistics, shared with every other consumer) when with_sizes,
    else 1 (without a drift they do not enter the rates); for mixing only, the bin
    fractions φ_b."""
    n_points = sizes.shape[0]
    for unit in prange(N_UNITS):
        for i in range(unit * n_points // N_UNITS, (unit + 1) * n_points // N_UNITS):
            if with_sizes:
                harmonic[i], smallest[i], largest[i] = row_harmonic_span(sizes, i)
            else:
                harmonic[i] = smallest[i] = largest[i] = 1.0
            if with_histogram:
                _row_histogram(sizes, labels, use_labels, i, log_lo, log_width, phi)


_point_statistics = _serial_and_parallel(_point_statistics_impl)


def _least_squares_gradients_impl(phi, neighbour_start, neighbour_other, neighbour_offset, gradient_operator, grad):
    """grad[i, b] = ∇φ_b at every point from a weighted least-squares fit over its neighbours.

    gradient_operator[i] is the precomputed (Σ w d dᵀ)⁻¹ of point i. The neighbours
    are the outer loop, so a neighbour's φ is read as one contiguous row; each bin's
    sum still runs over the neighbours in CSR order."""
    n_points, n_bins = phi.shape
    for unit in prange(N_UNITS):
        rx = np.empty(n_bins)
        ry = np.empty(n_bins)
        for i in range(unit * n_points // N_UNITS, (unit + 1) * n_points // N_UNITS):
            rx[:] = 0.0
            ry[:] = 0.0
            for k in range(neighbour_start[i], neighbour_start[i + 1]):
                j = neighbour_other[k]
                ox = neighbour_offset[k, 0]
                oy = neighbour_offset[k, 1]
                for b in range(n_bins):
                    dphi = phi[j, b] - phi[i, b]
                    rx[b] += ox * dphi
                    ry[b] += oy * dphi
            for b in range(n_bins):
                grad[i, b, 0] = gradient_operator[i, 0, 0] * rx[b] + gradient_operator[i, 0, 1] * ry[b]
                grad[i, b, 1] = gradient_operator[i, 1, 0] * rx[b] + gradient_operator[i, 1, 1] * ry[b]


_least_squares_gradients = _serial_and_parallel(_least_squares_gradients_impl)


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


def _point_rate_bounds_impl(face_harmonic, smallest, largest, drift, diffusivity, phi, grad,
                            neighbour_start, neighbour_normal, neighbour_l_over_v, bound):
    """bound[i] = an upper bound of Σ_k ⟨f_k⟩ over every cell point i holds, from O(N_g)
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
    for unit in prange(N_UNITS):
        for i in range(unit * n_points // N_UNITS, (unit + 1) * n_points // N_UNITS):
            best = 0.0
            n_segments = max(n_bins - 1, 0) if diffusivity[i] > 0.0 else 0
            # one size corner when all sizes are equal (or stand in, without a drift)
            n_sizes = 1 if smallest[i] == largest[i] else 2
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
                for corner in range(n_sizes):
                    inverse_size = 1.0 / (smallest[i] if corner == 0 else largest[i])
                    total = 0.0
                    for k in range(neighbour_start[i], neighbour_start[i + 1]):
                        total += _face_rate(k, inverse_size, gx, gy, i, face_harmonic, drift, neighbour_normal,
                                            neighbour_l_over_v)
                    best = max(best, total)
            bound[i] = best * _BOUND_SLACK


_point_rate_bounds = _serial_and_parallel(_point_rate_bounds_impl)


# Branches on random data (is u below the bound, which of two sizes is this cell, which
# face did u pick) cost a misprediction each; the per-cell paths below are written
# without them, bit-identical to the branching form. The two kernels spell out the
# look-up and the fill of the rate cache: an inlined helper wrapping both made the
# candidate loop 6× slower.

@njit(inline="always", cache=True)
def _cached_slot(cache_key, cache_state, s, label):
    """The slot of the rate cache holding a cell of size s and label, or −1.

    A cell's rates at a point depend on its size and its bin position alone, i.e. on
    (size, label): the cache keeps those of the last two distinct keys (cache_key (2, 2)),
    so a bidisperse state or labels compute them twice per point, not once per cell,
    bit-identical. cache_state = (keys held, newest slot); cache_state[0] = 0 empties it
    (on moving to another point or sub-step)."""
    held = cache_state[0]
    hit_0 = (held > 0) & (cache_key[0, 0] == s) & (cache_key[0, 1] == label)
    hit_1 = (held > 1) & (cache_key[1, 0] == s) & (cache_key[1, 1] == label)
    return int(hit_0) + 2 * int(hit_1) - 1


@njit(cache=True)
def _fill_cache(sizes, labels, use_labels, i, z, log_lo, log_width, n_bins, face_harmonic, drift, diffusivity, phi,
                grad, neighbour_start, neighbour_normal, neighbour_l_over_v, sub_dt, p_max, clip, split, cache_key,
                cache_cumulative, cache_info, cache_state):
    """Cache the pick of cell (i, z) for a sub-step of sub_dt in the older slot and return the slot:
    cache_cumulative[slot, k] = Σ_{k' ≤ k} P_k' (the running sum a draw u is compared with),
    cache_info[slot] = (1 if its probabilities were clipped, n_split). split: the sub-step of
    a cell faster than n_i allows is split further (local mode), n_split times; else n_split = 1."""
    slot = cache_state[0] if cache_state[0] < 2 else 1 - cache_state[1]
    cache_state[0] = min(cache_state[0] + 1, 2)
    cache_state[1] = slot
    cache_key[slot, 0] = sizes[i, z]
    cache_key[slot, 1] = labels[i, z] if use_labels else 0.0
    # the position only enters through the mixing velocity, which is zero without D
    position = (_bin_position(sizes, labels, use_labels, i, z, log_lo, log_width)
                if n_bins > 1 and diffusivity[i] != 0.0 else 0.0)
    rates = cache_cumulative[slot]
    total = _cell_face_rates(sizes[i, z], position, n_bins, i, face_harmonic, drift, diffusivity, phi, grad,
                             neighbour_start, neighbour_normal, neighbour_l_over_v, rates)
    n_split = min(max(1, int(np.ceil(total * sub_dt / p_max))), MAX_SUBSTEPS) if split and not clip else 1
    scale = sub_dt / n_split
    cache_info[slot, 0] = 0
    if total * scale > 1.0:  # only reachable with the volume-averaged Δt_m
        scale = 1.0 / total
        cache_info[slot, 0] = 1
    cache_info[slot, 1] = n_split
    cumulative = 0.0
    for k in range(neighbour_start[i + 1] - neighbour_start[i]):
        cumulative += rates[k] * scale
        rates[k] = cumulative
    return slot


@njit(inline="always", cache=True)
def _picked_face(cache_cumulative, slot, n_faces, u):
    """The face a draw u picks: the first k with u < Σ_{k' ≤ k} P_k' (n_faces: none).
    The running sums do not decrease, so k is the number of them at or below u."""
    k = 0
    for f in range(n_faces):
        k += cache_cumulative[slot, f] <= u
    return k


@njit(inline="always", cache=True)
def _candidates(swap_key, first_index, n_cells, threshold, arrived, i, late, below, candidates):
    """Lists in candidates the cells z of point i whose draw u is below threshold (or,
    late, that arrived this step); returns their number. The draws are compared in a
    loop of their own (vectorised), then listed."""
    for z in range(n_cells):
        below[z] = uniform(swap_key, first_index + z) < threshold
    n = 0
    for z in range(n_cells):
        candidates[n] = z
        n += (below[z] | arrived[i, z]) if late else below[z]
    return n


@njit(inline="always", cache=True)
def _rate_cache(neighbour_start, n_cells):
    """Empty buffers of the rate cache (keys, running sums, info, state) and of a row's
    candidates (the draws below the bound, their list)."""
    return (np.empty((2, 2)), np.empty((2, max(_max_degree(neighbour_start), 1))), np.empty((2, 2), dtype=np.int64),
            np.zeros(2, dtype=np.int64), np.empty(n_cells, dtype=np.bool_), np.empty(n_cells, dtype=np.int64))


def _paper_choose_impl(sizes, labels, use_labels, log_lo, log_width, n_bins, face_harmonic, drift, diffusivity,
                       phi, grad, bound, neighbour_start, neighbour_other, neighbour_normal, neighbour_l_over_v, dt,
                       p_max, clip, point_substeps, chosen_count, chosen_cell, chosen_point, chosen_partner, arrived,
                       swap_key, partner_key):
    """Each cell picks at most one face with one uniform draw u (P_k = ⟨f_k⟩Δt/n_i),
    and the cell of that neighbour it swaps with by a second draw.

    A cell's Σ_k P_k is at most its point's bound × Δt/n_i, so u above that
    needs no rates: only the few cells that may swap compute them, and the
    outcome is the one the full computation gives. The picks of point i are
    listed in chosen_cell (its cell), chosen_point (the neighbour) and
    chosen_partner (the neighbour's cell) [i, :chosen_count[i]]. Sets
    point_substeps[i] = n_i from the bound (1 when clipping). Returns the
    number of clipped cells."""
    n_points, n_cells = sizes.shape
    clipped = np.zeros(N_UNITS, dtype=np.int64)
    for unit in prange(N_UNITS):
        cache_key, cache_cumulative, cache_info, cache_state, below, candidates = _rate_cache(neighbour_start, n_cells)
        for i in range(unit * n_points // N_UNITS, (unit + 1) * n_points // N_UNITS):
            point_substeps[i] = 1 if clip else max(1, int(np.ceil(bound[i] * dt / p_max)))
            sub_dt = dt / point_substeps[i]
            first_face = neighbour_start[i]
            n_faces = neighbour_start[i + 1] - first_face
            chosen_count[i] = 0
            if n_faces == 0:
                continue
            n_candidates = _candidates(swap_key, i * n_cells, n_cells, bound[i] * sub_dt, arrived, i, False,
                                       below, candidates)
            cache_state[0] = 0
            count = 0
            for c in range(n_candidates):
                z = candidates[c]
                u = uniform(swap_key, i * n_cells + z)
                slot = _cached_slot(cache_key, cache_state, sizes[i, z], labels[i, z] if use_labels else 0.0)
                if slot < 0:
                    slot = _fill_cache(sizes, labels, use_labels, i, z, log_lo, log_width, n_bins, face_harmonic,
                                       drift, diffusivity, phi, grad, neighbour_start, neighbour_normal,
                                       neighbour_l_over_v, sub_dt, p_max, clip, False, cache_key, cache_cumulative,
                                       cache_info, cache_state)
                clipped[unit] += cache_info[slot, 0]
                k = _picked_face(cache_cumulative, slot, n_faces, u)
                # written whether or not u picked a face; kept only if it did
                chosen_cell[i, count] = z
                chosen_point[i, count] = neighbour_other[first_face + min(k, n_faces - 1)]
                chosen_partner[i, count] = int(uniform(partner_key, i * n_cells + z) * n_cells)
                count += k < n_faces
            chosen_count[i] = count
    return clipped.sum()


_paper_choose = _serial_and_parallel(_paper_choose_impl)
PARALLEL_MIN_CELLS = 50_000


@njit(cache=True)
def _paper_apply(sizes, carried, chosen_count, chosen_cell, chosen_point, chosen_partner, point_substeps, arrived):
    """Carry out the picks, point by point (serial: a swap touches two points).
    arrived marks the slots of the sub-stepping points (n_i > 1) whose cell came
    from elsewhere this step: the point's bound does not cover them in the later
    sub-steps (no other point reads the marks)."""
    swaps = 0
    for i in range(sizes.shape[0]):
        mark_here = point_substeps[i] > 1
        for c in range(chosen_count[i]):
            z = chosen_cell[i, c]
            j = chosen_point[i, c]
            zp = chosen_partner[i, c]
            swap_cells(sizes, carried, i, z, j, zp)
            if mark_here:
                arrived[i, z] = True
            if point_substeps[j] > 1:
                arrived[j, zp] = True
        swaps += chosen_count[i]
    return swaps


class _StepBuffers:
    """What one step of the paper scheme writes, kept between steps for one state shape
    (a fresh (N, M) array per step cost a page fault per touched page)."""

    def __init__(self, n_points, n_cells, n_bins, n_faces):
        self.shape = (n_points, n_cells, n_bins)
        self.harmonic, self.smallest, self.largest = np.empty(n_points), np.empty(n_points), np.empty(n_points)
        self.phi = np.zeros((n_points, n_bins))
        self.grad = np.zeros((n_points, n_bins, 2))
        self.face_harmonic = np.ones(n_faces)
        self.bound = np.empty(n_points)
        self.substeps = np.empty(n_points, dtype=np.int64)
        self.chosen_count = np.empty(n_points, dtype=np.int64)
        self.chosen_cell = np.empty((n_points, n_cells), dtype=np.int32)
        self.chosen_point = np.empty((n_points, n_cells), dtype=np.int32)
        self.chosen_partner = np.empty((n_points, n_cells), dtype=np.int32)
        self.arrived = np.zeros((n_points, n_cells), dtype=np.bool_)  # all False between steps
        self.by_point = self.carried_by_point = None

    def gather(self, sizes, carried, slot_of_point):
        """sizes and carried in point order (slot_of_point[i] the row of point i), in kept arrays."""
        if self.by_point is None or self.carried_by_point.shape != (carried.shape[0],) + sizes.shape:
            self.by_point = np.empty_like(sizes)
            self.carried_by_point = np.empty((carried.shape[0],) + sizes.shape, dtype=carried.dtype)
        np.take(sizes, slot_of_point, axis=0, out=self.by_point)
        np.take(carried, slot_of_point, axis=1, out=self.carried_by_point)
        return self.by_point, self.carried_by_point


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
        self._no_diffusivity = np.zeros(g.n_cells)
        self._drift_inputs = self._drift_of_inputs = None
        self._buffers = None  # the _StepBuffers of the last state shape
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

    def point_fields(self, sizes, inputs: SwapInputs, labels=None, buffers=None):
        """Everything the per-cell rates read: per face (CSR order) s̃_k, the
        harmonic mean of both points' cells; per point the smallest and largest
        size, drift g, D, φ_b and ∇φ_b. Without segregation s̃ and the sizes do
        not enter the rates (g = 0) and stand at 1. buffers: a _StepBuffers to
        write into (the step's), else fresh arrays."""
        n = self.graph.n_cells
        label_view, use_labels = self._labels(sizes, labels)
        mixing = inputs.diffusivity is not None
        segregation = inputs.grad_pk is not None
        if buffers is None:
            buffers = _StepBuffers(n, 0, self.n_bins if mixing else 1, self._neighbour_other.shape[0])
        b = buffers
        parallel = sizes.size >= PARALLEL_MIN_CELLS
        _point_statistics[parallel](sizes, label_view, use_labels, self._log_lo, self._log_width, segregation, mixing,
                                    b.harmonic, b.smallest, b.largest, b.phi)
        if mixing:
            diffusivity = self._diffusivity(inputs, sizes)
            _least_squares_gradients[parallel](b.phi, self.graph.neighbour_start, self._neighbour_other,
                                               self._neighbour_offset, self._gradient_operator, b.grad)
        else:  # no mixing: no histogram, no gradient work (φ and ∇φ stay zero)
            diffusivity = self._no_diffusivity
        if segregation:
            b.face_harmonic[:] = face_harmonic_mean(b.harmonic[self._neighbour_owner],
                                                    b.harmonic[self._neighbour_other])
        return (b.face_harmonic, b.smallest, b.largest, self._drift(inputs), diffusivity, b.phi, b.grad)

    def _drift(self, inputs: SwapInputs):
        """g by point (zero without segregation), kept for as long as the same inputs come."""
        if inputs is not self._drift_inputs:
            self._drift_inputs = inputs
            self._drift_of_inputs = (np.ascontiguousarray(segregation_drift(inputs.grad_pk, inputs.rho_b, inputs.c0))
                                     if inputs.grad_pk is not None else np.zeros((self.graph.n_cells, 2)))
        return self._drift_of_inputs

    def rate_bounds(self, fields, out=None, parallel=True) -> np.ndarray:
        """Per point, an upper bound of any of its cells' Σ_k ⟨f_k⟩ (1/s); into out if given."""
        out = np.empty(self.graph.n_cells) if out is None else out
        _point_rate_bounds[parallel](*fields, self.graph.neighbour_start, self._neighbour_normal,
                                     self._neighbour_l_over_v, out)
        return out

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
        buffers = self._step_buffers(sizes.shape, inputs)
        if slot_of_point is None:
            return self._advance_by_point(sizes, carried, dt, inputs, step, buffers)
        by_point, carried_by_point = buffers.gather(sizes, carried, slot_of_point)
        report = self._advance_by_point(by_point, carried_by_point, dt, inputs, step, buffers)
        sizes[slot_of_point], carried[:, slot_of_point] = by_point, carried_by_point
        return report

    def _step_buffers(self, shape, inputs):
        n_bins = self.n_bins if inputs.diffusivity is not None else 1
        if self._buffers is None or self._buffers.shape != shape + (n_bins,):
            self._buffers = _StepBuffers(*shape, n_bins, self._neighbour_other.shape[0])
        return self._buffers

    def _advance_by_point(self, sizes, carried, dt, inputs, step, buffers) -> StepReport:
        labels = None if self.label_row is None else carried[self.label_row]
        b = buffers
        fields = self.point_fields(sizes, inputs, labels, b)
        face_harmonic, _, _, drift, diffusivity, phi, grad = fields
        bound = self.rate_bounds(fields, b.bound, sizes.size >= PARALLEL_MIN_CELLS)
        clip = self.timestep == "volume_average"
        fastest = float(np.max(bound, initial=0.0))
        if not clip and fastest > 0.0:  # no rate anywhere: no sub-steps, even at stable_dt()'s Δt = inf
            check_substeps(fastest * dt / self.p_max, dt, "paper")
        label_view, use_labels = self._labels(sizes, labels)
        n_points = sizes.shape[0]
        kernel_args = (self._log_lo, self._log_width, phi.shape[1], face_harmonic, drift, diffusivity, phi, grad, bound,
                       self.graph.neighbour_start, self._neighbour_other, self._neighbour_normal,
                       self._neighbour_l_over_v, dt, self.p_max, clip)
        # First sub-step: every point decides from the state at the start of the
        # step (parallel), then the swaps are applied.
        clipped = _paper_choose[sizes.size >= PARALLEL_MIN_CELLS](
            sizes, label_view, use_labels, *kernel_args, b.substeps, b.chosen_count, b.chosen_cell, b.chosen_point,
            b.chosen_partner, b.arrived, step_key(self.seed, step, STREAM_SWAP), step_key(self.seed, step, STREAM_PARTNER))
        swaps = _paper_apply(sizes, carried, b.chosen_count, b.chosen_cell, b.chosen_point, b.chosen_partner,
                             b.substeps, b.arrived)
        # Local sub-stepping: the few points whose rates need n_i > 1 take their
        # remaining sub-steps in one serial kernel (tiny Voronoi cells can need
        # thousands: a Python loop over them cost seconds per step).
        busy = np.flatnonzero(b.substeps > 1)
        if busy.size:
            late_swaps, late_clipped = _paper_late_substeps(
                sizes, carried, label_view, use_labels, *kernel_args, busy, b.substeps, b.arrived,
                step_key(self.seed, step, STREAM_LATE_SWAP), step_key(self.seed, step, STREAM_LATE_PARTNER))
            swaps += late_swaps
            clipped += late_clipped
        return StepReport(int(b.substeps.max()), float(b.substeps.mean()), clipped / sizes.size, int(swaps), n_points)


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
    (local mode), so no probability exceeds p_max. Clears the busy points'
    arrived marks for the next step."""
    n_points, n_cells = sizes.shape
    n_max = 0
    for p in range(busy_points.shape[0]):
        n_max = max(n_max, point_substeps[busy_points[p]])
    cache_key, cache_cumulative, cache_info, cache_state, below, candidates = _rate_cache(neighbour_start, n_cells)
    swaps = 0
    clipped = 0
    for r in range(1, n_max):
        for p in range(busy_points.shape[0]):
            i = busy_points[p]
            if r >= point_substeps[i]:
                continue
            sub_dt = dt / point_substeps[i]
            first_face = neighbour_start[i]
            n_faces = neighbour_start[i + 1] - first_face
            first_index = (r * n_points + i) * n_cells
            # point i's own swaps change only the slot in hand, so its list stays valid
            n_candidates = _candidates(swap_key, first_index, n_cells, bound[i] * sub_dt, arrived, i, True,
                                       below, candidates)
            cache_state[0] = 0
            for c in range(n_candidates):
                z = candidates[c]
                index = first_index + z
                u = uniform(swap_key, index)
                slot = _cached_slot(cache_key, cache_state, sizes[i, z], labels[i, z] if use_labels else 0.0)
                if slot < 0:
                    slot = _fill_cache(sizes, labels, use_labels, i, z, log_lo, log_width, n_bins, face_harmonic,
                                       drift, diffusivity, phi, grad, neighbour_start, neighbour_normal,
                                       neighbour_l_over_v, sub_dt, p_max, clip, True, cache_key, cache_cumulative,
                                       cache_info, cache_state)
                clipped += cache_info[slot, 0]
                for split in range(cache_info[slot, 1]):
                    if split > 0:
                        u = uniform(mix64(swap_key + np.uint64(split)), index)
                    k = _picked_face(cache_cumulative, slot, n_faces, u)
                    if k < n_faces:
                        j = neighbour_other[first_face + k]
                        zp = int(uniform(partner_key, index) * n_cells)
                        swap_cells(sizes, carried, i, z, j, zp)
                        arrived[i, z] = True
                        if point_substeps[j] > 1:
                            arrived[j, zp] = True
                        swaps += 1
                        break
    for p in range(busy_points.shape[0]):
        arrived[busy_points[p], :] = False
    return swaps, clipped
