"""The mill time loop: advection, crushing, segregation + mixing (SPEC §2–§4, §6).

One step of Δt = T_rev / steps_per_revolution (the kinematics' Δt), in this
operator-split order:
  1. advection: every ring's offset moves one point along the flow (exact);
  2. crushing at the points where the cells now sit (SPEC §4);
  3. segregation + mixing as one combined swap pass (SPEC §3) on the same
     positions: the swap scheme keeps every swap probability ≤ p_max = 1/2
     by local sub-steps (per edge), or, with exact_substeps, takes the
     closed-form limit of those sub-steps (one draw per pair). Sub-steps of
     one pair cannot move a cell further than the neighbour it is paired
     with, so where D Δt or û Δt spans several cells (the lab drums' flowing
     layer) `swap_passes` > 1 runs that many passes of Δt/n per step, each on
     the next matching of the edge colouring.
A mechanism switched off is skipped entirely: no mixing, no D (P and γ̇ never
read); no segregation, ∇p_k never read; no crushing, v' never read.

All random draws are counter-based (seed, step, stream, index): the result
does not depend on the thread count, and a run resumed from a checkpoint
(written at whole revolutions, see run_mill) continues exactly as an uninterrupted one.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
from numba import njit

from hetmill.model.continuous import ContinuousOperation
from hetmill.kinematics.pipeline import KinematicsResult
from hetmill.model.mechanisms.crushing import CrushingParameters, KineticCrushing
from hetmill.model.mechanisms.mixing import Diffusivity
from hetmill.model.mechanisms.segregation import point_size_statistics
from hetmill.model.mechanisms.swaps import SwapInputs, make_scheme
from hetmill.common.progress import progress_bar
from hetmill.common.ranges import out_of_range
from hetmill.common.provenance import params_hash
from hetmill.model.screening import d50, row_medians
from hetmill.model.state import MillState
from hetmill.common import stage_file

AGE_ROW = -1  # last carried row, in continuous operation only: the step each cell was fed at
# A checkpoint holds the state and every PSD snapshot so far (M = 1000: ≈ 0.2 GB, a second or
# more to write and hash): written once the loop has run this many times as long as the last
# write took, at most 5 % of the loop's time.
CHECKPOINT_COST_RATIO = 20.0


# allowed Python types of each MillConfig annotation (a whole number is a float too)
_NUMBER = (int, float, np.integer, np.floating)
_FIELD_TYPES = {"int": (int, np.integer), "bool": (bool,), "str": (str,), "float": _NUMBER,
                "float | None": _NUMBER, "tuple": (tuple,), "dict": (dict,)}


@dataclass(frozen=True)
class MillConfig:
    """One mill run. SI inside; keys that are not SI name their unit."""

    M: int = 100
    seed: int = 1
    crushing: bool = True
    segregation: bool = True
    mixing: bool = True
    scheme: str = "pair"                 # swap scheme of SPEC §3
    exact_substeps: bool = True          # pair scheme: closed-form limit of the sub-steps
    p_max: float = 0.5                   # largest swap probability per (sub-)step
    swap_passes: int = 1                 # segregation + mixing passes per advection step, each Δt/n
    revolutions: float = 13.0            # used when no operating point is given
    throughput_t_per_h: float | None = None   # operating point: all three or none
    speed_rpm: float | None = None
    charge_mass_t: float | None = None        # the whole 3-D mill's charge, not the DEM slab
    output_revolutions: tuple = (0.0, 0.25, 1.0, 4.0, 13.0)
    frames_per_revolution: int = 4       # d50 field frames for the animation
    feed_size_min_mm: float = 10.0
    feed_size_max_mm: float = 250.0
    c0_per_s: float = 0.05               # segregation rate c_o (Table 3)
    mixing_l: float = 10.0               # l of Eq. 9 (Table 3)
    grate_size_mm: float = 50.0
    n_tracers: int = 12
    crushing_law: dict = field(default_factory=dict)  # `model` and CrushingParameters overrides (SI)
    operation: str = "batch"             # batch: one charge; continuous: throughput through the grate every step
    grate_open_radius_fraction: float = 0.667   # continuous: cells this far out (of R) can reach the grate (2/3)
    steady_tolerance: float = 0.02       # continuous: largest change of % passing / 100 over a residence time
    steady_age_tolerance: float = 0.02   # continuous: largest change of the hold-up's mean age over a residence time τ, in τ
    pebble_port_mm: float | None = None  # continuous: pebble ports of this size in the grate (None: none)
    pebble_port_open_fraction: float = 0.1   # continuous: share of the grate's open area in pebble ports
    product_window_residence_times: float = 2.0  # continuous: product accumulated over this many mean residence times
    max_revolutions: float = 300.0       # continuous: end of the run if it never gets steady

    RANGES = {"M": "[1, 100000]", "seed": "[0, inf)", "swap_passes": "[1, 10000]", "revolutions": "(0, 1000]",
              "frames_per_revolution": "[1, 200]", "grate_size_mm": "(0, inf)", "n_tracers": "[0, 10000]",
              "grate_open_radius_fraction": "[0, 1)", "steady_tolerance": "(0, 1]",
              "steady_age_tolerance": "(0, 1]", "pebble_port_mm": "(0, inf)", "pebble_port_open_fraction": "(0, 1]",
              "product_window_residence_times": "(0, inf)", "max_revolutions": "(0, 100000]"}

    def __post_init__(self):
        if isinstance(self.seed, (list, tuple)):
            raise ValueError(f"mill: seed must be an integer (got {self.seed!r}; for an ensemble give the run "
                             "`seeds: [...]`, which the pipeline expands)")
        for f in fields(self):  # types first: a string "0.3" or "abc" is named, not compared
            value = getattr(self, f.name)
            allowed = _FIELD_TYPES[f.type]
            if value is None and "None" in f.type:
                continue
            if isinstance(value, bool) != (allowed == (bool,)) or not isinstance(value, allowed):
                raise ValueError(f"mill: {f.name} must be {f.type.replace(' | None', ' or null')} (got {value!r})")
            if isinstance(value, (float, np.floating)) and not np.isfinite(value):
                raise ValueError(f"mill: {f.name} must be finite (got {value})")
        if self.scheme not in ("pair", "paper"):
            raise ValueError(f"mill: scheme must be 'pair' or 'paper' (got {self.scheme!r})")
        problems = out_of_range(self.__dict__, self.RANGES)
        if problems:
            raise ValueError("mill: " + "; ".join(problems))
        op = (self.throughput_t_per_h, self.speed_rpm, self.charge_mass_t)
        if any(v is not None for v in op) and not all(v is not None and v > 0 for v in op):
            raise ValueError("mill: the operating point needs throughput_t_per_h, speed_rpm and charge_mass_t, "
                             f"all positive (got {op})")
        if self.operation not in ("batch", "continuous"):
            raise ValueError(f"mill: operation must be 'batch' or 'continuous' (got {self.operation!r})")
        if self.operation == "continuous":
            if self.throughput_t_per_h is None:
                raise ValueError("mill: operation 'continuous' needs the operating point "
                                 "(throughput_t_per_h, speed_rpm, charge_mass_t)")
        if self.pebble_port_mm is not None:
            if self.operation != "continuous":
                raise ValueError("mill: pebble_port_mm is a grate of continuous operation (operation: continuous)")
            if not self.pebble_port_mm > self.grate_size_mm:
                raise ValueError(f"mill: pebble_port_mm {self.pebble_port_mm} must exceed grate_size_mm "
                                 f"{self.grate_size_mm} (the ports pass what the grate holds back)")
        if not self.revolutions > 0:
            raise ValueError(f"mill: revolutions must be positive (got {self.revolutions})")
        if not 0 < self.feed_size_min_mm <= self.feed_size_max_mm:
            raise ValueError("mill: need 0 < feed_size_min_mm <= feed_size_max_mm")
        for key in ("c0_per_s", "mixing_l"):
            value = getattr(self, key)
            if not value > 0:
                raise ValueError(f"mill: {key} must be positive (got {value})")
        if not 0 < self.p_max <= 1:
            raise ValueError(f"mill: p_max must lie in (0, 1] (got {self.p_max})")
        if not all(np.isfinite(r) and r >= 0 for r in self.output_revolutions):
            raise ValueError(f"mill: output_revolutions must be finite and non-negative (got {self.output_revolutions})")
        CrushingParameters.from_dict(self.crushing_law)  # fail early on a bad key

    @classmethod
    def from_dict(cls, values: dict) -> "MillConfig":
        known = set(cls.__dataclass_fields__)
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"mill: unknown keys {sorted(unknown)}")
        values = dict(values)
        if "output_revolutions" in values:
            revolutions = values["output_revolutions"]
            if not isinstance(revolutions, (list, tuple)) or not all(
                    isinstance(r, (int, float)) and not isinstance(r, bool) for r in revolutions):
                raise ValueError(f"mill: output_revolutions must be a list of numbers (got {revolutions!r})")
            values["output_revolutions"] = tuple(float(r) for r in revolutions)
        config = cls(**values)
        # a snapshot past the end would silently be the last state: refused from a config
        # (the Python API clips, for short benchmark runs)
        # a continuous run lasts until its product window is full, at most max_revolutions
        end = config.max_revolutions if config.operation == "continuous" else config.residence_revolutions()
        late = [r for r in config.output_revolutions if r > end * (1 + 1e-9)]
        if late:
            raise ValueError(f"mill: output_revolutions {late} lie beyond the run's {end:.6g} revolutions "
                             "(revolutions, or the operating point's residence time)")
        return config

    def residence_revolutions(self) -> float:
        """Charge mass / mass through per revolution, or the configured number."""
        if self.throughput_t_per_h is None:
            return self.revolutions
        tonnes_per_revolution = self.throughput_t_per_h / (60.0 * self.speed_rpm)
        return self.charge_mass_t / tonnes_per_revolution

    def hash(self) -> str:
        return params_hash(asdict(self))


@dataclass
class MillHistory:
    """What the loop records (all by point, not slot), kept in the checkpoint."""

    output_steps: np.ndarray      # steps of the PSD snapshots
    output_sizes: np.ndarray      # (n_outputs, N, M) m, by point
    frame_steps: np.ndarray
    frame_d50: np.ndarray         # (n_frames, N) m, d50 of every point
    frame_mill_d50: np.ndarray    # (n_frames,) whole-mill d50, m
    tracer_point: np.ndarray      # (n_steps + 1, n_tracers) point of each tracer cell
    breaks: np.ndarray            # (n_steps + 1,) breaks in each step
    swaps: np.ndarray
    max_substeps: np.ndarray      # (n_steps + 1,) largest per-edge sub-steps of the step
    mean_substeps: np.ndarray     # (n_steps + 1,) mean over the active edges
    cell_substeps: np.ndarray     # (n_steps + 1,) Σ over active edges of sub-steps × M
    clipped_fraction: np.ndarray  # (n_steps + 1,) cells whose swap probability was clipped at 1
    wall_s: np.ndarray            # (n_steps + 1,) wall time of each step

    def end_at(self, state: MillState) -> None:
        """Cut the record at the state's step (a continuous run ends when its product window
        is full); the last snapshot and frame are that state."""
        n = state.step
        snapshot, frame = self.output_steps < n, self.frame_steps < n
        self.output_steps = np.append(self.output_steps[snapshot], n)
        self.output_sizes = np.concatenate([self.output_sizes[snapshot], state.at_points(state.sizes)[None]])
        self.frame_steps = np.append(self.frame_steps[frame], n)
        self.frame_d50 = np.concatenate([self.frame_d50[frame], state.at_points(row_medians(state.sizes))[None]])
        self.frame_mill_d50 = np.append(self.frame_mill_d50[frame], d50(state.sizes))
        for name in ("tracer_point", "breaks", "swaps", "max_substeps", "mean_substeps", "cell_substeps",
                     "clipped_fraction", "wall_s"):
            setattr(self, name, getattr(self, name)[:n + 1])

    def arrays(self) -> dict:
        return {f"history_{k}": v for k, v in self.__dict__.items()}

    @classmethod
    def from_arrays(cls, arrays: dict) -> "MillHistory":
        return cls(**{k[8:]: v for k, v in arrays.items() if k.startswith("history_")})


@dataclass
class MillResult:
    config: MillConfig
    kinematics: KinematicsResult
    state: MillState
    history: MillHistory
    n_steps: int
    steps_per_revolution: float
    operation: ContinuousOperation | None = None


@njit(cache=True)
def _tracer_slots(tracer_row, slots):
    """Slot of every tracer id (−1: none holds it), by one scan of the whole row."""
    slots[:] = -1
    for i in range(tracer_row.shape[0]):
        for z in range(tracer_row.shape[1]):
            if tracer_row[i, z] >= 0:
                slots[int(tracer_row[i, z])] = i


@njit(inline="always", cache=True)
def _holds(tracer_row, slot, tracer):
    for z in range(tracer_row.shape[1]):
        if tracer_row[slot, z] == tracer:
            return True
    return False


@njit(cache=True)
def _follow_tracers(tracer_row, slots, point_of_slot, slot_of_point, neighbour_start, neighbour_other):
    """Update slots[t] after a step: a tracer cell stays in its slot or swapped into
    the slot at a neighbouring point, so only those rows are read (a full scan reads
    N·M cells). Returns False when one is found in neither (more than one hop, with
    several swap passes): the caller then scans the whole row. A tracer id held by
    no cell (−1) stays absent: no step creates one."""
    for t in range(slots.shape[0]):
        slot = slots[t]
        if slot < 0 or _holds(tracer_row, slot, t):
            continue
        point = point_of_slot[slot]
        found = False
        for k in range(neighbour_start[point], neighbour_start[point + 1]):
            other = slot_of_point[neighbour_other[k]]
            if _holds(tracer_row, other, t):
                slots[t] = other
                found = True
                break
        if not found:
            return False
    return True


def _tracer_cells(start: np.ndarray, M: int, n_tracers: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(slot, z) of every tracer, all distinct: one per streamline in turn, at a random
    free cell of that ring (a full ring passes its turn to the next with room)."""
    n_cells = int(start[-1]) * M
    if n_tracers > n_cells:
        raise ValueError(f"mill: n_tracers = {n_tracers} exceeds the {n_cells} cells of the run "
                         f"({int(start[-1])} points x M = {M}): each tracer needs its own cell")
    rng = np.random.default_rng([seed, 7])
    taken = np.zeros((int(start[-1]), M), dtype=bool)
    free = np.diff(start) * M
    slots, cells = np.empty(n_tracers, dtype=np.int64), np.empty(n_tracers, dtype=np.int64)
    for t in range(n_tracers):
        ring = t % (start.size - 1)
        while free[ring] == 0:
            ring = (ring + 1) % (start.size - 1)
        if 2 * free[ring] >= (start[ring + 1] - start[ring]) * M:  # mostly free: draw until a free cell
            slot, z = rng.integers(start[ring], start[ring + 1]), rng.integers(M)
            while taken[slot, z]:
                slot, z = rng.integers(start[ring], start[ring + 1]), rng.integers(M)
        else:  # mostly taken: one draw among the free cells
            open_cells = np.flatnonzero(~taken[start[ring]:start[ring + 1]].ravel())
            slot, z = divmod(int(open_cells[rng.integers(open_cells.size)]), M)
            slot += start[ring]
        taken[slot, z] = True
        free[ring] -= 1
        slots[t], cells[t] = slot, z
    return slots, cells


def _check_fields(kin: KinematicsResult, config: MillConfig):
    needed = ["rho_b"]
    if config.crushing:
        needed.append("fluctuating_velocity")
    if config.segregation:
        needed += ["grad_pk_x", "grad_pk_y"]
    if config.mixing:
        needed += ["shear_rate", "pressure"]
    for name in needed:
        values = kin.point_fields.get(name)
        if values is None:
            raise ValueError(f"kinematics: point field {name!r} is missing")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"kinematics: point field {name!r} has non-finite values")


class MillSolver:
    """Builds the mechanisms for one kinematics result and advances a MillState."""

    def __init__(self, kin: KinematicsResult, config: MillConfig):
        _check_fields(kin, config)
        self.kin = kin
        self.config = config
        self.graph = kin.graph()
        self.steps_per_revolution = 2 * np.pi / kin.omega / kin.dt
        continuous = config.operation == "continuous"
        revolutions = config.max_revolutions if continuous else config.residence_revolutions()
        self.n_steps = int(round(revolutions * self.steps_per_revolution))
        if continuous and abs(config.speed_rpm * 2 * np.pi / 60 / kin.omega - 1) > 0.01:
            raise ValueError(f"mill: speed_rpm {config.speed_rpm} is not the kinematics' speed "
                             f"{kin.omega * 60 / (2 * np.pi):.4g} rpm (the DEM's): continuous operation runs in real time")
        f = kin.point_fields
        law = KineticCrushing(CrushingParameters.from_dict({"rho_m": kin.rho_m, **config.crushing_law}), config.seed)
        self.law = law if config.crushing else None
        # carried rows: the chosen law's properties (even with crushing off, so the layout
        # depends on the config only), then the tracer id (−1: none), then the colour label
        # when the initial state gives one
        self.tracer_row = law.n_properties
        self.colour_row = law.n_properties + 1
        self.fluctuating_velocity = f["fluctuating_velocity"] if config.crushing else None
        self.grad_pk = np.column_stack([f["grad_pk_x"], f["grad_pk_y"]]) if config.segregation else None
        # the paper scheme's log bins must hold fragments far below the feed's smallest size
        size_range = (1e-5, config.feed_size_max_mm * 1e-3)
        options = {"exact_substeps": config.exact_substeps} if config.scheme == "pair" else {}
        self.swaps = (make_scheme(config.scheme, self.graph, config.seed, config.M, size_range,
                                  p_max=config.p_max, **options)
                      if (config.segregation or config.mixing) else None)
        # What the swap schemes read: fixed fields, and D as Eq. 9 of the local mean size.
        self.inputs = SwapInputs(f["rho_b"], self.grad_pk, config.c0_per_s,
                                 Diffusivity.from_fields(f["shear_rate"], f["pressure"], kin.rho_m, config.mixing_l)
                                 if config.mixing else None)
        self._slot_speed = np.empty(kin.point_xy.shape[0]) if config.crushing else None
        g = self.graph
        ends = g.edges[g.neighbour_edge]  # CSR: the other end of every face of each point
        owner = np.repeat(np.arange(g.n_cells), np.diff(g.neighbour_start))
        self._neighbour_other = np.ascontiguousarray(np.where(ends[:, 0] == owner, ends[:, 1], ends[:, 0]))
        self._tracer_slot, self._tracer_step = None, -1  # slot of every tracer, followed from step to step
        self.operation = (ContinuousOperation(config, kin, self.law, kin.point_xy.shape[0] * config.M, self.n_steps,
                                              self.steps_per_revolution, self.tracer_row, AGE_ROW) if continuous else None)

    def initial_state(self, sizes: np.ndarray | None = None, colours: np.ndarray | None = None) -> MillState:
        """The feed (log-uniform, SPEC §6), or the given sizes (N, M) m by point; colours
        (N, M) by point, when given, ride along in carried row colour_row."""
        c = self.config
        n_carried = self.tracer_row + (1 if colours is None else 2) + (self.operation is not None)
        if sizes is None:
            state = MillState.feed(self.kin.streamline_start, c.M, (c.feed_size_min_mm * 1e-3, c.feed_size_max_mm * 1e-3),
                                   n_carried, c.seed)
        else:
            state = MillState.from_sizes(self.kin.streamline_start, sizes, n_carried)
        if colours is not None:
            if np.shape(colours) != state.sizes.shape:
                raise ValueError(f"initial colours have shape {np.shape(colours)}; expected {state.sizes.shape}")
            state.carried[self.colour_row] = colours  # slot i sits at point i before the first step
        if self.law is not None:
            self.law.initial_properties(state.sizes, state.carried)
        state.carried[self.tracer_row] = -1.0
        if self.operation is not None:
            state.carried[AGE_ROW] = 0.0  # the initial charge came in at step 0
        slots, cells = _tracer_cells(state.streamline_start, c.M, c.n_tracers, c.seed)
        state.carried[self.tracer_row, slots, cells] = np.arange(c.n_tracers)
        return state

    def new_history(self, state: MillState) -> MillHistory:
        c, n = self.config, self.n_steps
        revs = sorted({min(r, n / self.steps_per_revolution) for r in c.output_revolutions} | {n / self.steps_per_revolution})
        output_steps = np.unique(np.round(np.array(revs) * self.steps_per_revolution).astype(np.int64))
        frame_steps = np.unique(np.round(np.arange(0, n / self.steps_per_revolution + 1e-9, 1 / c.frames_per_revolution)
                                         * self.steps_per_revolution).astype(np.int64))
        frame_steps = np.unique(np.append(frame_steps[frame_steps <= n], n))
        N = state.sizes.shape[0]
        h = MillHistory(output_steps, np.zeros((output_steps.size, N, c.M)), frame_steps,
                        np.zeros((frame_steps.size, N)), np.zeros(frame_steps.size),
                        np.full((n + 1, c.n_tracers), -1, dtype=np.int64), np.zeros(n + 1, dtype=np.int64), np.zeros(n + 1, dtype=np.int64),
                        np.zeros(n + 1, dtype=np.int64), np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1))
        self._record(state, h)
        return h

    def swap_inputs(self, state: MillState, slot_of_point: np.ndarray) -> SwapInputs:
        """ρ_b, ∇p_k and D at the points, D (Eq. 9) evaluated from the current local mean size
        (the time loop hands the schemes `self.inputs`, which evaluate D themselves)."""
        law = self.inputs.diffusivity
        if law is None:
            return self.inputs
        mean = point_size_statistics(state.sizes)[1][slot_of_point]
        return SwapInputs(self.inputs.rho_b, self.inputs.grad_pk, self.inputs.c0, law(mean))

    def step(self, state: MillState, history: MillHistory) -> None:
        began = time.perf_counter()
        state.advect()
        n = state.step
        if self.law is not None:
            speed = np.take(self.fluctuating_velocity, state.point_of_slot(), out=self._slot_speed)
            history.breaks[n] = self.law.crush(state.sizes, state.carried, speed, self.kin.dt, n)
        if self.swaps is not None:
            slot_of_point = state.slot_of_point()
            passes = self.config.swap_passes
            for p in range(passes):
                self._swap_pass(state, history, slot_of_point, n, n * passes + p, passes)
        self._record(state, history)
        history.wall_s[n] = time.perf_counter() - began

    def _swap_pass(self, state, history, slot_of_point, n, counter, passes):
        """One pass of Δt/passes; counter (the step when passes = 1) keys its draws and matching."""
        report = self.swaps.advance(state.sizes, state.carried, self.kin.dt / passes, self.inputs, counter,
                                    slot_of_point)
        history.swaps[n] += report.swaps
        history.max_substeps[n] = max(history.max_substeps[n], report.max_substeps)
        history.mean_substeps[n] += report.mean_substeps / passes
        history.cell_substeps[n] += report.mean_substeps * report.active * self.config.M
        history.clipped_fraction[n] += report.clipped_fraction / passes

    def _record(self, state: MillState, h: MillHistory) -> None:
        n = state.step
        if self.config.n_tracers:
            row = state.carried[self.tracer_row]
            if self._tracer_slot is None or self._tracer_step != n - 1 or not _follow_tracers(
                    row, self._tracer_slot, state.point_of_slot(), state.slot_of_point(), self.graph.neighbour_start,
                    self._neighbour_other):
                self._tracer_slot = np.empty(self.config.n_tracers, dtype=np.int64)
                _tracer_slots(row, self._tracer_slot)
            self._tracer_step = n
            h.tracer_point[n] = state.point_of_slot()[self._tracer_slot]
        hit = np.flatnonzero(h.output_steps == n)
        if hit.size:
            h.output_sizes[hit[0]] = state.at_points(state.sizes)
        hit = np.flatnonzero(h.frame_steps == n)
        if hit.size:
            h.frame_d50[hit[0]] = state.at_points(row_medians(state.sizes))
            h.frame_mill_d50[hit[0]] = d50(state.sizes)


def _checkpoint_extra(config: MillConfig, history: MillHistory, operation: ContinuousOperation | None) -> dict:
    return {"config_hash": np.array(config.hash()), **history.arrays(), **(operation.arrays() if operation else {})}


def _available_memory_bytes() -> int | None:
    """MemAvailable of /proc/meminfo (None where there is none)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def memory_estimate_bytes(solver: MillSolver) -> int:
    """Bytes a run holds at once: the state (sizes + carried rows), the swap and crushing
    work arrays (about one more state), the PSD snapshots and the per-step history."""
    c, n = solver.config, solver.n_steps
    cells = solver.kin.point_xy.shape[0] * c.M
    state = 8 * cells * (1 + solver.tracer_row + 1)
    snapshots = 8 * cells * (len(c.output_revolutions) + 1)
    per_step = 8 * (n + 1) * (c.n_tracers + 9)
    return 2 * state + snapshots + per_step


def _check_memory(solver: MillSolver) -> None:
    needed, available = memory_estimate_bytes(solver), _available_memory_bytes()
    if available is not None and needed > 0.8 * available:
        c = solver.config
        raise ValueError(f"mill: M = {c.M} on {solver.kin.point_xy.shape[0]} points with "
                         f"{len(c.output_revolutions)} output revolutions and {c.n_tracers} tracers over "
                         f"{solver.n_steps} steps needs about {needed / 1e9:.3g} GB, more than 80 % of the "
                         f"{available / 1e9:.3g} GB available: lower M, output_revolutions or n_tracers")


def _resumed_history(solver: MillSolver, state: MillState, extra: dict, checkpoint: Path) -> MillHistory:
    """The checkpoint's history, refused unless it is the one this run would have at
    that step (same steps, shapes and tracers) and the step lies within the run."""
    if not 0 <= state.step <= solver.n_steps:
        raise ValueError(f"checkpoint {checkpoint}: step {state.step} lies outside the run's 0 to {solver.n_steps} steps")
    rows = solver.tracer_row + 1 + (solver.operation is not None)  # continuous operation adds the age row
    if state.carried.shape[0] != rows or state.sizes.shape != (solver.kin.point_xy.shape[0], solver.config.M):
        raise ValueError(f"checkpoint {checkpoint}: state of shape {state.sizes.shape} with {state.carried.shape[0]} "
                         "carried rows does not fit this run")
    if not np.array_equal(state.streamline_start, solver.kin.streamline_start):
        raise ValueError(f"checkpoint {checkpoint}: its streamlines are not those of the kinematics")
    ids = state.carried[solver.tracer_row]
    tracers = np.sort(ids[ids >= 0])
    if np.any(ids < -1) or not np.array_equal(tracers, np.arange(solver.config.n_tracers)):
        raise ValueError(f"checkpoint {checkpoint}: tracer ids are not 0 to {solver.config.n_tracers - 1}, once each")
    try:
        history = MillHistory.from_arrays(extra)
    except TypeError:
        raise ValueError(f"checkpoint {checkpoint} was written by another version of the solver; delete it") from None
    expected = solver.new_history(state)
    for name, value in expected.__dict__.items():
        got = getattr(history, name)
        if got.shape != value.shape or got.dtype != value.dtype:
            raise ValueError(f"checkpoint {checkpoint}: history {name!r} has shape {got.shape}, this run's {value.shape}")
    if not (np.array_equal(history.output_steps, expected.output_steps)
            and np.array_equal(history.frame_steps, expected.frame_steps)):
        raise ValueError(f"checkpoint {checkpoint}: its output steps are not this run's")
    return history


def run_mill(kin: KinematicsResult, config: MillConfig, checkpoint: Path | None = None,
             stop_after_step: int | None = None, progress: bool = True) -> MillResult:
    """Run (or resume) one mill. checkpoint: file written at the first whole revolution, then
    at a whole revolution once the loop has run CHECKPOINT_COST_RATIO times as long as the
    last write took (so writing costs at most 1/CHECKPOINT_COST_RATIO of the loop, and a kill
    loses about as little), and at the end; resumed at start; one made from another kinematics or config, or corrupt, or whose
    state is out of range, is refused naming it. The memory the run needs is estimated
    and checked first. stop_after_step ends the loop early (an interruption, for the
    resume test)."""
    solver = MillSolver(kin, config)
    _check_memory(solver)
    inputs_hash = stage_file.inputs_hash({"config": config.hash(), "kinematics": kin.checksum()})
    state = history = None
    if checkpoint is not None and Path(checkpoint).exists():
        try:
            state, extra = MillState.load(checkpoint, inputs_hash)
        except stage_file.StageFileError as error:
            raise ValueError(f"{error}; delete the checkpoint to start the run afresh") from None
        history = _resumed_history(solver, state, extra, checkpoint)
        if solver.operation is not None:
            solver.operation.restore(extra)
    if state is None:
        state = solver.initial_state()
        history = solver.new_history(state)
    last = solver.n_steps if stop_after_step is None else min(stop_after_step, solver.n_steps)
    per_revolution = solver.steps_per_revolution
    operation = solver.operation
    done = operation is not None and operation.finished(state.step)
    save_s = saved_at = None  # the last checkpoint write's duration, and when it ended
    with progress_bar(solver.n_steps, f"mill M={config.M}", enabled=progress) as bar:
        while state.step < last and not done:
            solver.step(state, history)
            done = operation is not None and operation.after_step(state)
            bar.update(state.step - bar.n)   # a resumed run starts past 0
            whole = int(state.step // per_revolution) != int((state.step - 1) // per_revolution)
            due = whole and (save_s is None or time.perf_counter() - saved_at >= CHECKPOINT_COST_RATIO * save_s)
            if checkpoint is not None and (due or done or state.step == solver.n_steps):
                began = time.perf_counter()
                state.save(checkpoint, inputs_hash, _checkpoint_extra(config, history, operation))
                saved_at = time.perf_counter()
                save_s = saved_at - began
    if operation is None:
        return MillResult(config, kin, state, history, solver.n_steps, per_revolution)
    history.end_at(state)
    return MillResult(config, kin, state, history, state.step, per_revolution, operation)
