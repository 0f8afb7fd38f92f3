"""Stochastic swap schemes that realise the segregation and mixing fluxes (SPEC §3).

Both schemes move whole heterarchical cells between neighbouring points of a
`CellGraph`: a swap exchanges the size of cell (i, z) with that of a cell of
a neighbour j, together with every array the cell carries (crushing strength,
impact factor, colour). The number of cells of each size is therefore
conserved exactly by every step.

"pair" (gradient-free). One class of an edge colouring (a matching, grown to a
maximal one) is active per step, so every cell meets at most one neighbour. Across an active edge
(i, j), cell (i, z) is paired with cell (j, π(z)) (π the identity, as in
stacked lattices, or a fresh random permutation) and the two swap with
probability [⟨(û(s_iz) − û(s_jz'))·n⟩ l/V̄ + D l/(d V̄)]·Δt/a_e, a_e the
probability that the edge is active (the fraction of classes holding it). In expectation this
is a two-point flux for all sizes at once: no histogram, no gradient.

"paper" (Eq. 14–16). Every cell gets a frequency per face k,
f_k = l_k/V_i [(1 − s̃/s) g·n_k − D (∇φ_b·n_k)/φ_b], the per-bin gradients
coming from a log-spaced histogram (N_g = max(round √M, species) bins) and a
least-squares fit over the Voronoi neighbours, interpolated to the cell's own
size. One uniform draw picks face k with probability P_k = ⟨f_k⟩Δt (so
Σ_k P_k ≤ 1), and the cell swaps with a uniformly drawn cell of that
neighbour. Same-size partners are no-ops and are not compensated: applied
from both sides of every face the no-ops cancel (Σ_b φ_b û_b = 0).
Eq. 15 as printed divides by ρ*, which would make the rate φ_b times too small.

Time step: both keep every swap probability at or below `p_max` (1/2) by
local sub-stepping (an edge, or a point, whose bound exceeds p_max repeats its
swap decision n times with Δt/n). The paper's volume-averaged Δt_m (Eq. 19) is
`timestep="volume_average"`: probabilities are then clipped at one and the
clipped fraction is reported.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from hetmill.graph import CellGraph, edge_activation, edge_classes
from hetmill.mechanisms.segregation import point_size_statistics, segregation_drift
from hetmill.rng import STREAM_PARTNER, STREAM_PERMUTATION, STREAM_SWAP, mix64, step_key, uniform

SCHEMES = ("pair", "paper")


@dataclass
class SwapInputs:
    """What the open-system mechanisms read at the points, SI.

    grad_pk (N, 2) N/m³ and c0 (1/s) drive segregation (None: off);
    diffusivity (N,) m²/s drives mixing (None: off). rho_b (N,) kg/m³.
    """

    rho_b: np.ndarray
    grad_pk: np.ndarray | None = None
    c0: float = 1.0
    diffusivity: np.ndarray | None = None

    def __post_init__(self):
        self.rho_b = np.ascontiguousarray(self.rho_b, dtype=np.float64)
        if self.grad_pk is not None:
            self.grad_pk = np.ascontiguousarray(self.grad_pk, dtype=np.float64).reshape(-1, 2)
            if not np.all(np.isfinite(self.grad_pk)):
                raise ValueError("segregation: the kinetic-pressure gradient ∇p_k has non-finite values")
            if not (np.isfinite(self.c0) and self.c0 > 0):
                raise ValueError(f"segregation: c_o must be finite and positive (got {self.c0})")
        if self.diffusivity is not None:
            self.diffusivity = np.ascontiguousarray(self.diffusivity, dtype=np.float64)
            if not np.all(np.isfinite(self.diffusivity)) or np.any(self.diffusivity < 0):
                raise ValueError("mixing: the diffusivity D must be finite and non-negative")
        if not np.all(np.isfinite(self.rho_b)) or np.any(self.rho_b <= 0):
            raise ValueError("the bulk density ρ_b must be finite and positive at every point")

    @property
    def active(self) -> bool:
        return self.grad_pk is not None or self.diffusivity is not None


@dataclass
class StepReport:
    """What one call of `advance` did: sub-steps taken and probabilities clipped."""

    max_substeps: int = 0
    mean_substeps: float = 0.0
    clipped_fraction: float = 0.0
    swaps: int = 0


def _check_state(sizes, carried, graph):
    if sizes.ndim != 2 or sizes.shape[0] != graph.n_cells:
        raise ValueError(f"state has shape {sizes.shape}; expected ({graph.n_cells}, M)")
    if sizes.shape[1] < 1:
        raise ValueError("M (cells per point) must be at least 1")
    if carried.ndim != 3 or carried.shape[1:] != sizes.shape:
        raise ValueError("carried arrays must have shape (K, N, M) matching the sizes")


@njit(inline="always", cache=True)
def _swap_cells(sizes, carried, i, z, j, zp):
    """Exchange cell (i, z) and cell (j, zp): the size and every carried array."""
    tmp = sizes[i, z]
    sizes[i, z] = sizes[j, zp]
    sizes[j, zp] = tmp
    for k in range(carried.shape[0]):
        tmp = carried[k, i, z]
        carried[k, i, z] = carried[k, j, zp]
        carried[k, j, zp] = tmp


# --------------------------------------------------------------------------- pair


@njit(parallel=True, cache=True)
def _pair_swap_class(sizes, carried, edges, class_edges, seg_coeff, mix_prob, substeps,
                     swap_key, permutation_key, permute, exact):
    """Swap decisions on the edges of one matching; returns the number of swaps.

    exact: one draw per pair from the two-state chain the sub-steps of a fixed
    pairing integrate (rates r_A forward, r_B back, over the whole Δt):
    P(swapped) = r_A/(r_A + r_B) (1 − exp(−(r_A + r_B))), the limit of
    infinitely many sub-steps; substeps must then be 1."""
    n_cells = sizes.shape[1]
    swaps = np.zeros(class_edges.shape[0], dtype=np.int64)
    for c in prange(class_edges.shape[0]):
        e = class_edges[c]
        a = seg_coeff[e]
        b = mix_prob[e]
        if a == 0.0 and b == 0.0:
            continue
        i = edges[e, 0]
        j = edges[e, 1]
        partner = np.arange(n_cells)
        for r in range(substeps[e]):
            sub_key = mix64(swap_key + np.uint64(r))
            if permute:  # Fisher–Yates, keyed by (edge, sub-step)
                perm_key = mix64(permutation_key + np.uint64(r))
                for z in range(n_cells - 1, 0, -1):
                    k = int(uniform(perm_key, e * n_cells + z) * (z + 1))
                    partner[z], partner[k] = partner[k], partner[z]
            for z in range(n_cells):
                zp = partner[z]
                si = sizes[i, z]
                sj = sizes[j, zp]
                p = b
                back = b
                if a != 0.0:
                    drift = a * (1.0 / sj - 1.0 / si)
                    if drift > 0.0:
                        p += drift
                    else:
                        back -= drift
                if exact and p > 0.0:
                    p = p / (p + back) * (1.0 - np.exp(-(p + back)))
                if uniform(sub_key, e * n_cells + z) < p:
                    _swap_cells(sizes, carried, i, z, j, zp)
                    swaps[c] += 1
    return swaps.sum()


@dataclass
class PairScheme:
    """The gradient-free pair-swap scheme on a graph (see the module docstring)."""

    graph: CellGraph
    seed: int
    permute: bool = False
    p_max: float = 0.5
    exact_substeps: bool = False  # identity pairing only: closed-form limit of the sub-steps
    classes: list = field(init=False)

    def __post_init__(self):
        if self.exact_substeps and self.permute:
            raise ValueError("exact_substeps needs a fixed pairing within a step (permute=False)")
        self.classes = edge_classes(self.graph)
        g = self.graph
        self._activation = edge_activation(g, self.classes)
        self._edge_i = g.edges[:, 0]
        self._edge_j = g.edges[:, 1]
        mean_volume = 0.5 * (g.volumes[self._edge_i] + g.volumes[self._edge_j])
        self._l_over_v = g.edge_lengths / mean_volume
        self._l_over_dv = self._l_over_v / g.centre_distances

    def active_class(self, step: int) -> int:
        """Each cycle of C steps visits every class once, in an order drawn from
        (seed, cycle): a fixed order would leave a phase-locked stripe pattern."""
        n_classes = len(self.classes)
        cycle, phase = divmod(step, n_classes)
        order = np.random.default_rng([self.seed, cycle, 11]).permutation(n_classes)
        return int(order[phase])

    def edge_rates(self, sizes: np.ndarray, inputs: SwapInputs, slot_of_point=None):
        """Per edge, per unit time and already divided by the edge's activation
        probability: the segregation coefficient a (swap probability
        ⟨a (1/s_j − 1/s_i)⟩ per unit Δt), the mixing probability rate b, and
        a bound on the total rate for any pair at this edge.

        slot_of_point (N,): the rows of `sizes` are ring-buffer slots (the
        mill), slot_of_point[i] the row sitting at point i."""
        harmonic, _, smallest, largest = point_size_statistics(sizes)
        if slot_of_point is not None:
            harmonic, smallest, largest = harmonic[slot_of_point], smallest[slot_of_point], largest[slot_of_point]
        i, j = self._edge_i, self._edge_j
        seg = np.zeros(self.graph.n_edges)
        mix = np.zeros(self.graph.n_edges)
        if inputs.grad_pk is not None:
            drift = segregation_drift(inputs.grad_pk, inputs.rho_b, inputs.c0)
            face_drift = 0.5 * (drift[i] + drift[j])
            face_harmonic = 2.0 / (1.0 / harmonic[i] + 1.0 / harmonic[j])  # s̃ of the union of both points
            normal_drift = np.einsum("ek,ek->e", face_drift, self.graph.edge_normals)
            seg = self._l_over_v * face_harmonic * normal_drift / self._activation
        if inputs.diffusivity is not None:
            face_d = 0.5 * (inputs.diffusivity[i] + inputs.diffusivity[j])
            mix = face_d * self._l_over_dv / self._activation
        inverse_span = 1.0 / np.minimum(smallest[i], smallest[j]) - 1.0 / np.maximum(largest[i], largest[j])
        bound = np.abs(seg) * inverse_span + mix
        return seg, mix, bound

    def stable_dt(self, sizes: np.ndarray, inputs: SwapInputs, quantile: float = 1.0) -> float:
        """Largest Δt with every (quantile of the) edge bound at p_max: no sub-steps."""
        _, _, bound = self.edge_rates(sizes, inputs)
        positive = bound[bound > 0]
        if positive.size == 0:
            return np.inf
        return self.p_max / np.quantile(positive, quantile)

    def advance(self, sizes, carried, dt: float, inputs: SwapInputs, step: int, slot_of_point=None) -> StepReport:
        """One step. With slot_of_point the rows of sizes/carried are slots
        (see edge_rates): the edges are relabelled to slots, the state is not moved."""
        _check_state(sizes, carried, self.graph)
        if not inputs.active or self.graph.n_edges == 0:
            return StepReport()
        seg, mix, bound = self.edge_rates(sizes, inputs, slot_of_point)
        substeps = np.maximum(1, np.ceil(bound * dt / self.p_max)).astype(np.int64)
        # exact: one draw per pair; substeps still reports what the bounded mode would take
        taken = np.ones_like(substeps) if self.exact_substeps else substeps
        seg_coeff = np.ascontiguousarray(seg * dt / taken)
        mix_prob = np.ascontiguousarray(mix * dt / taken)
        active = self.classes[self.active_class(step)]
        edges = self.graph.edges if slot_of_point is None else np.ascontiguousarray(slot_of_point[self.graph.edges])
        swaps = _pair_swap_class(sizes, carried, edges, active, seg_coeff, mix_prob, taken,
                                 step_key(self.seed, step, STREAM_SWAP),
                                 step_key(self.seed, step, STREAM_PERMUTATION), self.permute,
                                 self.exact_substeps)
        return StepReport(int(substeps[active].max(initial=1)), float(substeps[active].mean()) if len(active) else 0.0,
                          0.0, int(swaps))


# -------------------------------------------------------------------------- paper


@njit(parallel=True, cache=True)
def _histogram(bin_of_cell, n_bins):
    n_points, n_cells = bin_of_cell.shape
    phi = np.zeros((n_points, n_bins))
    for i in prange(n_points):
        for z in range(n_cells):
            phi[i, bin_of_cell[i, z]] += 1.0
        for b in range(n_bins):
            phi[i, b] /= n_cells
    return phi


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


@njit(cache=True)
def _cell_face_rates(s, bin_position, n_bins, i, harmonic, drift, diffusivity, phi, grad,
                     neighbour_start, neighbour_normal, neighbour_l_over_v, rates):
    """rates[k] = ⟨f_k⟩ for a cell of size s at point i (Eq. 15 without the 1/ρ*).

    bin_position is the cell's continuous coordinate on the bin centres
    (integer for a labelled or exact-centre cell): gradients and fractions are
    interpolated linearly between the two nearest bins (paper §2.4)."""
    total = 0.0
    gx = 0.0
    gy = 0.0
    if diffusivity[i] > 0.0 and n_bins > 1:
        b0 = int(np.floor(bin_position))
        if b0 < 0:
            b0 = 0
        if b0 > n_bins - 2:
            b0 = n_bins - 2
        w = bin_position - b0
        w = min(1.0, max(0.0, w))
        fraction = (1.0 - w) * phi[i, b0] + w * phi[i, b0 + 1]
        if fraction > 0.0:
            gx = -diffusivity[i] * ((1.0 - w) * grad[i, b0, 0] + w * grad[i, b0 + 1, 0]) / fraction
            gy = -diffusivity[i] * ((1.0 - w) * grad[i, b0, 1] + w * grad[i, b0 + 1, 1]) / fraction
    factor = 1.0 - harmonic[i] / s
    vx = factor * drift[i, 0] + gx
    vy = factor * drift[i, 1] + gy
    for k in range(neighbour_start[i], neighbour_start[i + 1]):
        f = (vx * neighbour_normal[k, 0] + vy * neighbour_normal[k, 1]) * neighbour_l_over_v[k]
        f = max(f, 0.0)  # Macaulay bracket: the other side sends the opposite flux
        rates[k - neighbour_start[i]] = f
        total += f
    return total


def _paper_choose_impl(sizes, bin_position, n_bins, harmonic, drift, diffusivity, phi, grad,
                       neighbour_start, neighbour_normal, neighbour_l_over_v, dt, p_max, clip,
                       point_substeps, choice, key):
    """Each cell picks at most one face with one uniform draw (P_k = ⟨f_k⟩Δt/n_i);
    choice is -1 where it picks none. Sets point_substeps[i] = n_i from the
    cells' largest Σ_k P_k (1 when clipping). Returns the number of clipped cells."""
    n_points, n_cells = sizes.shape
    max_degree = _max_degree(neighbour_start)
    clipped = np.zeros(n_points, dtype=np.int64)
    for i in prange(n_points):  # prange is a plain range in the serial build
        rates = np.empty((n_cells, max_degree))  # each cell's face rates, computed once
        totals = np.empty(n_cells)
        worst = 0.0
        for z in range(n_cells):
            totals[z] = _cell_face_rates(sizes[i, z], bin_position[i, z], n_bins, i, harmonic, drift,
                                         diffusivity, phi, grad, neighbour_start, neighbour_normal,
                                         neighbour_l_over_v, rates[z])
            worst = max(worst, totals[z] * dt)
        point_substeps[i] = 1 if clip else max(1, int(np.ceil(worst / p_max)))
        sub_dt = dt / point_substeps[i]
        for z in range(n_cells):
            choice[i, z] = -1
            scale = sub_dt
            if totals[z] * sub_dt > 1.0:  # only reachable with the volume-averaged Δt_m
                scale = 1.0 / totals[z]
                clipped[i] += 1
            u = uniform(key, i * n_cells + z)
            cumulative = 0.0
            for k in range(neighbour_start[i + 1] - neighbour_start[i]):
                cumulative += rates[z, k] * scale
                if u < cumulative:
                    choice[i, z] = k
                    break
    return clipped.sum()


# On small graphs the barrier of a parallel region costs more than the work
# (it dominated on a loaded 2-core machine): use the serial build there.
_paper_choose_parallel = njit(parallel=True, cache=True)(_paper_choose_impl)
_paper_choose_serial = njit(cache=True)(_paper_choose_impl)
PARALLEL_MIN_CELLS = 50_000


@njit(cache=True)
def _paper_apply(sizes, carried, edges, edge_list, local_index, choice, key):
    """Carry out the chosen swaps on the listed edges, consuming each choice.

    Serial: the work is a scan of 2M slots per edge, and parallel regions per
    matching cost more in barriers than they saved (measured on a 24 × 24
    lattice); serial order also needs no edge colouring."""
    n_cells = sizes.shape[1]
    swaps = 0
    for c in range(edge_list.shape[0]):
        e = edge_list[c]
        for side in range(2):
            here = edges[e, side]
            there = edges[e, 1 - side]
            k_here = local_index[e, side]
            for z in range(n_cells):
                if choice[here, z] != k_here:
                    continue
                choice[here, z] = -1
                zp = int(uniform(key, (2 * e + side) * n_cells + z) * n_cells)
                _swap_cells(sizes, carried, here, z, there, zp)
                swaps += 1
    return swaps


@dataclass
class PaperScheme:
    """The paper's histogram–gradient swap scheme (see the module docstring).

    size_range: (s_lo, s_hi) of the log-spaced bins, m. labels: optional (N, M)
    integer array; when given, cells are binned by label (the colours of the
    mixing drum), not by size. timestep: "local" (Δt_c from max Σ_k P_k = p_max
    with local sub-steps) or "volume_average" (Eq. 19's Δt_m, probabilities
    clipped at one)."""

    graph: CellGraph
    seed: int
    n_bins: int
    size_range: tuple
    p_max: float = 0.5
    timestep: str = "local"
    def __post_init__(self):
        if self.timestep not in ("local", "volume_average"):
            raise ValueError(f"timestep must be 'local' or 'volume_average' (got {self.timestep!r})")
        if self.n_bins < 1:
            raise ValueError("the histogram needs at least one bin")
        lo, hi = self.size_range
        if not (0 < lo <= hi):
            raise ValueError(f"size_range must satisfy 0 < s_lo <= s_hi (got {self.size_range})")
        g = self.graph
        self._all_edges = np.arange(g.n_edges, dtype=np.int64)
        # Neighbour lists in CSR order: the other cell, the offset to it, the
        # outward normal and l/V_i of each face of point i.
        order_edges = g.neighbour_edge
        owner = np.repeat(np.arange(g.n_cells), np.diff(g.neighbour_start))
        first = g.edges[order_edges, 0]
        is_first = first == owner
        other = np.where(is_first, g.edges[order_edges, 1], first)
        sign = np.where(is_first, 1.0, -1.0)
        self._neighbour_other = np.ascontiguousarray(other)
        self._neighbour_normal = np.ascontiguousarray(g.edge_normals[order_edges] * sign[:, None])
        self._neighbour_l_over_v = np.ascontiguousarray(g.edge_lengths[order_edges] / g.volumes[owner])
        offset = g.centres[other] - g.centres[owner]
        self._neighbour_offset = np.ascontiguousarray(offset / np.sum(offset ** 2, axis=1)[:, None])  # w = 1/d²
        moment = np.zeros((g.n_cells, 2, 2))
        np.add.at(moment, owner, offset[:, :, None] * offset[:, None, :] / np.sum(offset ** 2, axis=1)[:, None, None])
        singular = np.abs(np.linalg.det(moment)) < 1e-12 * np.max(np.abs(moment), axis=(1, 2)) ** 2
        moment[singular] += np.eye(2) * 1e-30 + np.eye(2) * np.max(np.abs(moment)) * 1e-9
        self._gradient_operator = np.ascontiguousarray(np.linalg.inv(moment))
        # Index of each edge in the neighbour list of its two cells.
        local = np.arange(len(order_edges)) - g.neighbour_start[owner]
        self._local_index = np.zeros((g.n_edges, 2), dtype=np.int64)
        self._local_index[order_edges, np.where(is_first, 0, 1)] = local
        self._log_lo = np.log(lo)
        self._log_width = (np.log(hi) - np.log(lo)) / self.n_bins if hi > lo else 1.0

    def bin_positions(self, sizes, labels=None):
        """Bin index of every cell and its continuous position on the bin centres."""
        if labels is not None:
            bins = np.ascontiguousarray(labels, dtype=np.int64)
            if bins.min() < 0 or bins.max() >= self.n_bins:
                raise ValueError(f"labels must lie in 0..{self.n_bins - 1}")
            return bins, bins.astype(np.float64)
        position = (np.log(sizes) - self._log_lo) / self._log_width - 0.5
        bins = np.clip(np.floor(position + 0.5), 0, self.n_bins - 1).astype(np.int64)
        return bins, np.ascontiguousarray(position)

    def point_fields(self, sizes, inputs: SwapInputs, labels=None):
        """Everything the per-cell rates read: s̃, drift g, D, φ_b and ∇φ_b."""
        n = self.graph.n_cells
        harmonic, _, _, _ = point_size_statistics(sizes)
        drift = (segregation_drift(inputs.grad_pk, inputs.rho_b, inputs.c0) if inputs.grad_pk is not None
                 else np.zeros((n, 2)))
        bins, position = self.bin_positions(sizes, labels)
        if inputs.diffusivity is not None:
            diffusivity = inputs.diffusivity
            phi = _histogram(bins, self.n_bins)
            grad = _least_squares_gradients(phi, self.graph.neighbour_start, self._neighbour_other,
                                            self._neighbour_offset, self._gradient_operator)
        else:  # no mixing: no histogram, no gradient work
            diffusivity = np.zeros(n)
            phi = np.zeros((n, 1))
            grad = np.zeros((n, 1, 2))
        return harmonic, np.ascontiguousarray(drift), np.ascontiguousarray(diffusivity), phi, grad, position

    def critical_dt(self, sizes, inputs: SwapInputs, labels=None) -> np.ndarray:
        """Δt_c of every point: the Δt at which its largest Σ_k P_k is p_max."""
        harmonic, drift, diffusivity, phi, grad, position = self.point_fields(sizes, inputs, labels)
        rate = _max_total_rates(sizes, position, phi.shape[1], harmonic, drift, diffusivity, phi, grad,
                                self.graph.neighbour_start, self._neighbour_normal, self._neighbour_l_over_v)
        with np.errstate(divide="ignore"):
            return np.where(rate > 0, self.p_max / rate, np.inf)

    def stable_dt(self, sizes, inputs: SwapInputs, labels=None, quantile: float = 1.0) -> float:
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

    def advance(self, sizes, carried, dt: float, inputs: SwapInputs, step: int, labels=None) -> StepReport:
        _check_state(sizes, carried, self.graph)
        if labels is not None and not any(np.shares_memory(labels, c) for c in carried):
            raise ValueError("labels must be one of the carried arrays, so that they move with their cells")
        if not inputs.active or self.graph.n_edges == 0:
            return StepReport()
        harmonic, drift, diffusivity, phi, grad, position = self.point_fields(sizes, inputs, labels)
        n_points, n_cells = sizes.shape
        substeps = np.empty(n_points, dtype=np.int64)
        choice = np.empty((n_points, n_cells), dtype=np.int64)
        clip = self.timestep == "volume_average"
        swaps = 0
        clipped = 0
        # First sub-step: every point decides from the state at the start of the
        # step (parallel), then the swaps are applied.
        choose = _paper_choose_parallel if sizes.size >= PARALLEL_MIN_CELLS else _paper_choose_serial
        clipped += choose(sizes, position, phi.shape[1], harmonic, drift, diffusivity, phi, grad,
                          self.graph.neighbour_start, self._neighbour_normal, self._neighbour_l_over_v,
                          dt, self.p_max, clip, substeps, choice, step_key(self.seed, step, STREAM_SWAP))
        swaps += _paper_apply(sizes, carried, self.graph.edges, self._all_edges, self._local_index, choice,
                              step_key(self.seed, step, STREAM_PARTNER))
        # Local sub-stepping: the few points whose rates need n_i > 1 take their
        # remaining sub-steps in one serial kernel (tiny Voronoi cells can need
        # thousands: a Python loop over them cost seconds per step).
        busy = np.flatnonzero(substeps > 1)
        if busy.size:
            use_labels = labels is not None
            label_view = labels if use_labels else sizes
            late_swaps, late_clipped = _paper_late_substeps(
                sizes, carried, label_view, use_labels, self._log_lo, self._log_width, phi.shape[1],
                harmonic, drift, diffusivity, phi, grad, self.graph.neighbour_start, self._neighbour_other,
                self._neighbour_normal, self._neighbour_l_over_v, dt, clip, busy, substeps,
                step_key(self.seed, step, STREAM_SWAP + 16), step_key(self.seed, step, STREAM_PARTNER + 16))
            swaps += late_swaps
            clipped += late_clipped
        return StepReport(int(substeps.max()), float(substeps.mean()), clipped / sizes.size, int(swaps))


@njit(cache=True)
def _paper_late_substeps(sizes, carried, labels, use_labels, log_lo, log_width, n_bins, harmonic, drift,
                         diffusivity, phi, grad, neighbour_start, neighbour_other, neighbour_normal,
                         neighbour_l_over_v, dt, clip, busy_points, point_substeps, swap_key, partner_key):
    """Sub-steps 1 .. n_i−1 of the busy points, each swap applied at once.

    The point fields (s̃, φ_b, ∇φ_b) stay those of the step's start; a cell's
    bin position is recomputed from the cell now in the slot."""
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
            for z in range(n_cells):
                s = sizes[i, z]
                position = labels[i, z] if use_labels else (np.log(s) - log_lo) / log_width - 0.5
                total = _cell_face_rates(s, position, n_bins, i, harmonic, drift, diffusivity, phi, grad,
                                         neighbour_start, neighbour_normal, neighbour_l_over_v, rates)
                scale = sub_dt
                if total * sub_dt > 1.0:
                    scale = 1.0 / total
                    clipped += 1
                index = (r * n_points + i) * n_cells + z
                u = uniform(swap_key, index)
                cumulative = 0.0
                for k in range(neighbour_start[i + 1] - neighbour_start[i]):
                    cumulative += rates[k] * scale
                    if u < cumulative:
                        j = neighbour_other[neighbour_start[i] + k]
                        zp = int(uniform(partner_key, index) * n_cells)
                        _swap_cells(sizes, carried, i, z, j, zp)
                        swaps += 1
                        break
    return swaps, clipped


@njit(parallel=True, cache=True)
def _max_total_rates(sizes, bin_position, n_bins, harmonic, drift, diffusivity, phi, grad,
                     neighbour_start, neighbour_normal, neighbour_l_over_v):
    n_points, n_cells = sizes.shape
    max_degree = _max_degree(neighbour_start)
    worst = np.zeros(n_points)
    for i in prange(n_points):
        rates = np.empty(max_degree)
        for z in range(n_cells):
            total = _cell_face_rates(sizes[i, z], bin_position[i, z], n_bins, i, harmonic, drift, diffusivity,
                                     phi, grad, neighbour_start, neighbour_normal, neighbour_l_over_v, rates)
            worst[i] = max(worst[i], total)
    return worst


def make_scheme(name: str, graph: CellGraph, seed: int, M: int, size_range, n_species: int = 0, **options):
    """The swap scheme `name` ("pair" or "paper") for states of M cells per point."""
    if name == "pair":
        return PairScheme(graph, seed, **options)
    if name == "paper":
        n_bins = max(int(round(np.sqrt(M))), n_species, 1)
        return PaperScheme(graph, seed, n_bins, tuple(size_range), **options)
    raise ValueError(f"unknown scheme {name!r}; choose one of {SCHEMES}")
