"""Continuous operation (`operation: continuous`): the throughput leaves through the grate
every step and the same mass of fresh feed comes in (docs/engineering.md).

Scale. The cross-section stands for the whole mill's charge (the paper's proxy, docs/model.md §6):
its N·M equal-mass cells hold `charge_mass_t`, so one cell is charge / (N M) and a
throughput Q (t/h) is Q Δt / (charge / (N M)) cells per step. The count of step n is
⌊n q⌋ − ⌊(n − 1) q⌋ for the real q: integers that sum to the exact mass.

Discharge. Only cells that can reach the grate leave: those at material points at least
`grate_open_radius_fraction` × R from the axis (the paper's grate has its holes from the
periphery to 2/3 of the radius; R is the outermost extent of the charge domain), and only
cells below the aperture. Among them the step's count is drawn without replacement with
weights p = ⟨1 − s/s_g⟩² (Eq. 20, docs/model.md §5): the Efraimidis–Spirakis key log(u)/p, the
largest keys win. Tracer cells stay in the mill (they mark the flow). If fewer cells can
pass than the throughput asks, only those leave (a shortfall, counted).

Pebble ports (optional, `pebble_port_mm` = s_p > s_g). A fraction f
(`pebble_port_open_fraction`) of the grate's open area is ports of s_p: a cell at the grate
passes with p = (1 − f)⟨1 − s/s_g⟩² + f⟨1 − s/s_p⟩², so cells up to s_p can leave. The
discharge is screened at s_g: below it is product, at or above it the pebble stream, which
leaves the mill (counted in the mass balance beside the product; in a plant it goes to a
pebble crusher). Without the key nothing changes.

Feed. Each discharged cell is replaced by a fresh cell: log-uniform size in the feed range,
every mechanism's carried properties drawn afresh (the crushing law's quenched strengths),
age row = the step it came in; the fresh cell then swaps places with a cell drawn uniformly
from the whole charge. The section has no axis along the mill, so the charge is one
well-mixed volume along it: new feed is anywhere in it, not at the grate (placed where the
product left, fine feed would leave again at once).

Steady state. At every whole revolution the hold-up's % passing on the √2 sieves and its
mean age (tracers excluded) are kept; the hold-up is steady once, over the last mean
residence time τ, no sieve has moved by more than `steady_tolerance` (a mass fraction) and
the mean age has moved by no more than `steady_age_tolerance` × τ. The PSD alone settles
long before the ages (a run starts with every age 0; a well-mixed mill's mean age is
τ(1 − e^(−t/τ))), and only with stationary ages is the mean age at discharge charge / Q
(Little's law). From then on the product is accumulated for
`product_window_residence_times` mean residence times, and the run ends. A run that is not
steady by `max_revolutions` minus the window takes its window at the end and says so.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from hetmill.model.engineering import percent_passing, sqrt2_sieves_mm
from hetmill.model.mechanisms.swaps.common import swap_cells
from hetmill.model.rng import STREAM_DISCHARGE, STREAM_FEED, STREAM_FEED_PLACE, mix64, step_key, uniform
from hetmill.model.screening import cell_pass_probability
from hetmill.model.state import draw_feed

# a run delivers its throughput when what left the mill is within this fraction of it
# (the step counts are whole cells: the first steps may round below the rate)
DELIVERED_TOLERANCE = 0.01


@njit(inline="always", cache=True)
def _sift_down(keys, a, b, root, n):
    while True:
        child = 2 * root + 1
        if child >= n:
            return
        if child + 1 < n and keys[child + 1] < keys[child]:
            child += 1
        if keys[root] <= keys[child]:
            return
        keys[root], keys[child] = keys[child], keys[root]
        a[root], a[child] = a[child], a[root]
        b[root], b[child] = b[child], b[root]
        root = child


@njit(cache=True)
def _select_discharge(sizes, tracer, offsets, start, eligible_point, grate, key, n_take, heap_key, heap_slot, heap_z,
                      pebble=0.0, pebble_fraction=0.0):
    """The n_take cells (slot, z) with the largest keys log(u)/p among those that can pass;
    a min-heap of the best so far (no allocation). Returns how many were found (≤ n_take).
    pebble > grate: ports of that size take the fraction pebble_fraction of the open area."""
    n_cells = sizes.shape[1]
    ports = pebble > grate
    limit = pebble if ports else grate
    count = 0
    # Once the heap is full, a cell enters only if log(u)/p > heap_key[0]; as p ≤ 1 and
    # log(u) ≤ 0, log(u)/p ≤ log(u), so u below exp(heap_key[0]) (less a margin for the
    # rounding of log and exp) cannot enter: decided from the draw alone, without p or the log.
    entry = 0.0
    for k in range(start.size - 1):
        first, n_k = start[k], start[k + 1] - start[k]
        for j in range(n_k):
            slot = first + j
            if not eligible_point[first + (j + offsets[k]) % n_k]:
                continue
            for z in range(n_cells):
                s = sizes[slot, z]
                if s >= limit or tracer[slot, z] >= 0.0:
                    continue
                u = uniform(key, slot * n_cells + z)
                if u < entry:
                    continue
                if ports:
                    p = (pebble_fraction * cell_pass_probability(s, pebble)
                         + (1.0 - pebble_fraction) * cell_pass_probability(s, grate))
                else:
                    p = cell_pass_probability(s, grate)
                value = np.log(max(u, 1e-300)) / p
                if count < n_take:  # fill, then heapify once full
                    heap_key[count], heap_slot[count], heap_z[count] = value, slot, z
                    count += 1
                    if count == n_take:
                        for root in range(n_take // 2 - 1, -1, -1):
                            _sift_down(heap_key, heap_slot, heap_z, root, n_take)
                        entry = np.exp(heap_key[0]) * (1.0 - 1e-9)
                elif value > heap_key[0]:
                    heap_key[0], heap_slot[0], heap_z[0] = value, slot, z
                    _sift_down(heap_key, heap_slot, heap_z, 0, n_take)
                    entry = np.exp(heap_key[0]) * (1.0 - 1e-9)
    return count


@njit(cache=True)
def _scatter(sizes, carried, slot, z, tracer_row, key):
    """Swap cell (slot[k], z[k]) with a uniformly drawn cell of the state (tracers keep their place)."""
    n_slots, n_cells = sizes.shape
    for k in range(slot.size):
        target = min(int(uniform(key, k) * n_slots * n_cells), n_slots * n_cells - 1)
        i, j = target // n_cells, target % n_cells
        if carried[tracer_row, i, j] >= 0.0:
            continue
        swap_cells(sizes, carried, slot[k], z[k], i, j)


def holdup_mean_age_steps(state, age_row: int, tracer_row: int) -> float:
    """Mean age (steps) of the hold-up's cells at state.step, tracers excluded (equal-mass cells)."""
    fed_at = state.carried[age_row][state.carried[tracer_row] < 0.0]
    return float(state.step - fed_at.mean()) if fed_at.size else 0.0


def sieve_change(holdup_passing: np.ndarray, at: int, lag: int) -> float:
    """Largest change of the hold-up's passing fraction on any sieve over the `lag` checks up to
    check `at` (rows of holdup_passing: checks; columns: sieves)."""
    return float(np.abs(holdup_passing[at] - holdup_passing[at - lag]).max())


def age_change(holdup_age_steps: np.ndarray, at: int, lag: int, residence_steps: float) -> float:
    """Change of the hold-up's mean age over the `lag` checks up to check `at`, in mean residence times."""
    return float(abs(holdup_age_steps[at] - holdup_age_steps[at - lag]) / residence_steps)


class ContinuousOperation:
    """Discharge, feed, steady-state check and product window of one continuous run.
    Called by the run loop after every step; its arrays ride in the checkpoint."""

    def __init__(self, config, kin, mechanisms, n_cells_total: int, max_steps: int, steps_per_revolution: float,
                 tracer_row: int, age_row: int):
        c = config
        self.config = c
        self.carrying = [m for m in mechanisms if m.n_rows]  # the mechanisms whose rows fresh cells need
        self.tracer_row, self.age_row = tracer_row, age_row
        self.dt = kin.dt
        self.steps_per_revolution = steps_per_revolution
        self.cell_mass_t = c.charge_mass_t / n_cells_total
        self.cells_per_step = c.throughput_t_per_h / 3600.0 * kin.dt / self.cell_mass_t
        self.residence_s = c.charge_mass_t / (c.throughput_t_per_h / 3600.0)
        self.residence_steps = self.residence_s / kin.dt
        radius = float(np.hypot(*kin.domain_xy.T).max())
        self.grate_open_radius_m = c.grate_open_radius_fraction * radius
        self.eligible_point = np.hypot(*kin.point_xy.T) >= self.grate_open_radius_m
        self.sieves_mm = sqrt2_sieves_mm(c.feed_size_max_mm)
        self.window_steps = int(round(c.product_window_residence_times * self.residence_steps))
        self.lag_checks = max(1, int(round(self.residence_steps / steps_per_revolution)))
        self.max_steps = max_steps
        self._grate_m = c.grate_size_m
        self._pebble_m = c.pebble_port_m if c.pebble_port_mm is not None else 0.0
        self._pebble_fraction = c.pebble_port_open_fraction if c.pebble_port_mm is not None else 0.0
        if self.window_steps >= max_steps:
            raise ValueError(f"mill: max_revolutions {c.max_revolutions} is shorter than the product window "
                             f"({c.product_window_residence_times} mean residence times = "
                             f"{self.window_steps / steps_per_revolution:.1f} revolutions)")
        n_max = int(np.ceil(self.cells_per_step)) + 1
        self._heap_key, self._heap_slot, self._heap_z = np.empty(n_max), np.empty(n_max, np.int64), np.empty(n_max, np.int64)
        self._fresh = np.empty((1, n_max))
        capacity = int(np.ceil(self.cells_per_step * (self.window_steps + 1))) + 1
        # the record (checkpointed)
        self.fed = np.zeros(max_steps + 1, dtype=np.int64)          # cells fed in each step
        self.discharged = np.zeros(max_steps + 1, dtype=np.int64)   # cells through the grate in each step
        self.pebbles = np.zeros(max_steps + 1, dtype=np.int64)      # of those, at or above s_g (pebble ports)
        self.check_steps = np.zeros(0, dtype=np.int64)
        self.holdup_passing = np.zeros((0, self.sieves_mm.size))    # mass fraction passing, each revolution
        self.holdup_age_steps = np.zeros(0)                         # hold-up's mean age (steps), each revolution
        self.product_sizes = np.zeros(capacity)                     # m, cells discharged in the window (both streams)
        self.product_age_s = np.zeros(capacity)
        self.product_count = 0
        self.steady_step = -1
        self.window_start = -1

    # ---- the loop's call ------------------------------------------------------------------
    def after_step(self, state) -> bool:
        """Discharge and feed for step state.step; True once the product window is complete."""
        n = state.step
        wanted = int(np.floor(n * self.cells_per_step) - np.floor((n - 1) * self.cells_per_step))
        if wanted:
            self._exchange(state, n, wanted)
        if int(n // self.steps_per_revolution) != int((n - 1) // self.steps_per_revolution):
            self._check(state, n)
        if self.window_start < 0 and n >= self.max_steps - self.window_steps:
            self.window_start = n  # not steady in time: the window is the end of the run
        return self.finished(n)

    def finished(self, step: int) -> bool:
        return self.window_start >= 0 and step >= self.window_start + self.window_steps

    def _exchange(self, state, n: int, wanted: int):
        c = self.config
        found = _select_discharge(state.sizes, state.carried[self.tracer_row], state.offsets, state.streamline_start,
                                  self.eligible_point, c.grate_size_m,
                                  step_key(c.seed, n, STREAM_DISCHARGE), wanted,
                                  self._heap_key, self._heap_slot, self._heap_z, self._pebble_m, self._pebble_fraction)
        slot, z = self._heap_slot[:found], self._heap_z[:found]
        if self._pebble_m > 0.0:
            self.pebbles[n] = int(np.count_nonzero(state.sizes[slot, z] >= self._grate_m))
        if self.window_start >= 0:
            end = self.product_count + found
            self.product_sizes[self.product_count:end] = state.sizes[slot, z]
            self.product_age_s[self.product_count:end] = (n - state.carried[self.age_row, slot, z]) * self.dt
            self.product_count = end
        key = step_key(c.seed, n, STREAM_FEED)
        fresh = self._fresh[:, :found]
        draw_feed(fresh, key, *c.feed)
        state.sizes[slot, z] = fresh[0]
        # each mechanism's properties of this step's feed, drawn under a seed of the step's own
        feed_seed = int(mix64(np.uint64(key)) >> np.uint64(1))
        for mechanism in self.carrying:
            properties = np.zeros((mechanism.n_rows, 1, found))
            mechanism.initial_properties(fresh, properties, feed_seed)
            state.carried[mechanism.rows, slot, z] = properties[:, 0, :]
        state.carried[self.age_row, slot, z] = n
        # the feed lands anywhere in the charge, not where the product left: swap each fresh
        # cell with one drawn uniformly from the whole state (a permutation, no mass moves)
        _scatter(state.sizes, state.carried, slot, z, self.tracer_row, step_key(c.seed, n, STREAM_FEED_PLACE))
        self.discharged[n] = self.fed[n] = found

    def _check(self, state, n: int):
        passing = percent_passing(state.sizes, self.sieves_mm) / 100.0
        self.check_steps = np.append(self.check_steps, n)
        self.holdup_passing = np.vstack([self.holdup_passing, passing])
        self.holdup_age_steps = np.append(self.holdup_age_steps, holdup_mean_age_steps(state, self.age_row,
                                                                                         self.tracer_row))
        if self.steady_step < 0 and len(self.check_steps) > self.lag_checks:
            if self.steady_now(self.config.steady_tolerance, self.config.steady_age_tolerance):
                self.steady_step = n
                if self.window_start < 0:
                    self.window_start = n

    def steady_now(self, tolerance: float, age_tolerance: float, at: int = -1) -> bool:
        """The stated criterion at check `at` (the last by default): PSD and mean age both
        settled over the preceding residence time."""
        return (self.holdup_change(self.lag_checks, at) <= tolerance
                and self.holdup_age_change(self.lag_checks, at) <= age_tolerance)

    def holdup_change(self, lag: int, at: int = -1) -> float:
        """sieve_change of this run's checks (at -1: the last)."""
        return sieve_change(self.holdup_passing, at % len(self.check_steps), lag)

    def holdup_age_change(self, lag: int, at: int = -1) -> float:
        """age_change of this run's checks (at -1: the last)."""
        return age_change(self.holdup_age_steps, at % len(self.check_steps), lag, self.residence_steps)

    # ---- checkpoint -----------------------------------------------------------------------
    _SAVED = ("fed", "discharged", "pebbles", "check_steps", "holdup_passing", "holdup_age_steps", "product_sizes",
              "product_age_s", "product_count", "steady_step", "window_start")

    def arrays(self) -> dict:
        return {f"continuous_{name}": np.asarray(getattr(self, name)) for name in self._SAVED}

    def restore(self, arrays: dict) -> None:
        missing = [name for name in self._SAVED if f"continuous_{name}" not in arrays]
        if missing:
            raise ValueError(f"checkpoint has no continuous {missing}: written by another version of the solver; "
                             "delete it")
        for name in self._SAVED:
            value = arrays[f"continuous_{name}"]
            setattr(self, name, value.copy() if value.ndim else int(value))

    # ---- what the outputs read ------------------------------------------------------------
    def discharged_sizes(self) -> np.ndarray:
        """Sizes (m) of every cell discharged in the window: product and pebbles."""
        return self.product_sizes[:self.product_count]

    def ages(self) -> np.ndarray:
        """Age at discharge (s) of every cell discharged in the window (both streams)."""
        return self.product_age_s[:self.product_count]

    def product(self) -> np.ndarray:
        """Sizes (m) of the window's product: the discharge below the grate aperture."""
        sizes = self.discharged_sizes()
        return sizes if self._pebble_m == 0.0 else sizes[sizes < self._grate_m]

    def pebble_sizes(self) -> np.ndarray:
        sizes = self.discharged_sizes()
        return sizes[sizes >= self._grate_m] if self._pebble_m > 0.0 else sizes[:0]

    def record(self, final_step: int, holdup_cells: int) -> dict:
        """Mass balance, steadiness and residence time of the run (masses in t)."""
        fed_t = float(self.fed.sum()) * self.cell_mass_t
        pebble_t = float(self.pebbles.sum()) * self.cell_mass_t
        discharged_t = float(self.discharged.sum()) * self.cell_mass_t - pebble_t  # product
        planned = int(np.floor(final_step * self.cells_per_step))
        window_s = (final_step - self.window_start) * self.dt
        run_s = final_step * self.dt
        # what left the mill (product and pebbles) over the run, against what the throughput asks:
        # fewer cells than asked can pass when too few are below the aperture at the grate
        delivered = float(self.discharged.sum()) * self.cell_mass_t / run_s * 3600.0 if run_s > 0 else None
        ages = self.ages()
        return {
            "operation": "continuous",
            "throughput_t_per_h": self.config.throughput_t_per_h,
            "cell_mass_kg": self.cell_mass_t * 1e3,
            "cells_per_step": self.cells_per_step,
            "grate_open_radius_m": self.grate_open_radius_m,
            "grate_open_point_fraction": float(self.eligible_point.mean()),
            "feed_t": fed_t,
            "product_total_t": discharged_t,
            "pebble_port_mm": self.config.pebble_port_mm,
            "pebble_total_t": pebble_t,
            "holdup_initial_t": holdup_cells * self.cell_mass_t,
            "holdup_final_t": holdup_cells * self.cell_mass_t,
            # feed − product − pebbles − Δhold-up (Δhold-up = 0: slots are refilled)
            "mass_balance_error_t": fed_t - discharged_t - pebble_t,
            "shortfall_cells": planned - int(self.discharged.sum()),
            "throughput_delivered_t_per_h": delivered,
            "throughput_delivered": delivered is not None and delivered >= (1 - DELIVERED_TOLERANCE) * self.config.throughput_t_per_h,
            "steady": self.steady_step >= 0,
            "steady_revolution": self.steady_step / self.steps_per_revolution if self.steady_step >= 0 else None,
            "steady_tolerance": self.config.steady_tolerance,
            "steady_lag_revolutions": self.lag_checks,
            "steady_age_tolerance": self.config.steady_age_tolerance,
            "holdup_change_at_end": self.holdup_change(self.lag_checks) if len(self.check_steps) > self.lag_checks else None,
            "holdup_age_change_at_end": (self.holdup_age_change(self.lag_checks)
                                         if len(self.check_steps) > self.lag_checks else None),
            "holdup_mean_age_at_end_s": float(self.holdup_age_steps[-1] * self.dt) if self.holdup_age_steps.size else None,
            "window_start_revolution": self.window_start / self.steps_per_revolution,
            "window_revolutions": (final_step - self.window_start) / self.steps_per_revolution,
            "product_window_t": self.product().size * self.cell_mass_t,
            "product_window_rate_t_per_h": self.product().size * self.cell_mass_t / window_s * 3600.0 if window_s > 0 else None,
            "pebble_window_t": self.pebble_sizes().size * self.cell_mass_t,
            "residence_time_expected_s": self.residence_s,
            "residence_time_mean_s": float(ages.mean()) if ages.size else None,
            # the mean age of every cell discharged in the window (product and pebbles), against charge / Q
            "residence_time_mean_over_expected": float(ages.mean() / self.residence_s) if ages.size else None,
            "residence_time_p10_s": float(np.percentile(ages, 10)) if ages.size else None,
            "residence_time_p90_s": float(np.percentile(ages, 90)) if ages.size else None,
        }
