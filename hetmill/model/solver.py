"""The mill time loop: advection, crushing, segregation + mixing (docs/model.md §2–§4, §6).

One step of Δt = T_rev / steps_per_revolution (the kinematics' Δt), in this
operator-split order:
  1. advection: every ring's offset moves one point along the flow (exact);
  2. crushing at the points where the cells now sit (docs/model.md §4);
  3. segregation + mixing as one combined swap pass (docs/model.md §3) on the same
     positions: the swap scheme keeps every swap probability ≤ p_max = 1/2
     by local sub-steps (per edge), or, with exact_substeps, takes the
     closed-form limit of those sub-steps (one draw per pair). Sub-steps of
     one pair cannot move a cell further than the neighbour it is paired
     with, so where D Δt or û Δt spans several cells (the lab drums' flowing
     layer) `swap_passes` > 1 runs that many passes of Δt/n per step, each on
     the next matching of the edge colouring.
Steps 2 and 3 are the registered mechanisms (hetmill.model.mechanisms.registry), each
behind the interface of hetmill.model.mechanisms.base; the loop knows nothing else of them.
A mechanism switched off is not built at all: no mixing, no D (P and γ̇ never
read); no segregation, ∇p_k never read; no crushing, v' never read.

All random draws are counter-based (seed, step, stream, index): the result
does not depend on the thread count, and a run resumed from a checkpoint
(written at whole revolutions, see run_mill) continues exactly as an uninterrupted one.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hetmill.common import stage_file
from hetmill.common.progress import progress_bar
from hetmill.kinematics.result import KinematicsResult
from hetmill.model.checkpoint import checkpoint_arrays, resumed_history
from hetmill.model.config import MillConfig
from hetmill.model.continuous import ContinuousOperation
from hetmill.model.history import MillHistory, TracerFollower, place_tracers
from hetmill.model.mechanisms.registry import MECHANISMS
from hetmill.model.screening import d50, row_medians
from hetmill.model.state import MillState

AGE_ROW = -1  # last carried row, in continuous operation only: the step each cell was fed at
# A checkpoint holds the state and every PSD snapshot so far (M = 1000: ≈ 0.2 GB, a second or
# more to write and hash): written once the loop has run this many times as long as the last
# write took, at most 5 % of the loop's time.
CHECKPOINT_COST_RATIO = 20.0


@dataclass
class MillResult:
    config: MillConfig
    kinematics: KinematicsResult
    state: MillState
    history: MillHistory
    n_steps: int
    steps_per_revolution: float
    operation: ContinuousOperation | None = None


def _check_fields(kin: KinematicsResult, config: MillConfig):
    """Every point field a mechanism of this run reads is there and finite (ρ_b always:
    it is the kinematics' own)."""
    needed = ["rho_b"] + [name for mechanism in MECHANISMS for name in mechanism.point_fields(config)]
    for name in needed:
        values = kin.point_fields.get(name)
        if values is None:
            raise ValueError(f"kinematics: point field {name!r} is missing")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"kinematics: point field {name!r} has non-finite values")


class MillSolver:
    """Builds the registered mechanisms for one kinematics result and advances a MillState."""

    def __init__(self, kin: KinematicsResult, config: MillConfig):
        _check_fields(kin, config)
        self.kin = kin
        self.config = config
        self.graph = kin.graph()
        self.steps_per_revolution = 2 * np.pi / kin.omega / kin.dt
        continuous = config.operation == "continuous"
        revolutions = config.max_revolutions if continuous else config.residence_revolutions()
        self.n_steps = int(round(revolutions * self.steps_per_revolution))
        # an operating point's speed sets the run's length in revolutions (batch: the residence
        # time in revolutions) or its real time (continuous): it must be the speed the DEM turned at
        if config.speed_rpm is not None and abs(config.speed_rpm * 2 * np.pi / 60 / kin.omega - 1) > 0.01:
            raise ValueError(f"mill: speed_rpm {config.speed_rpm} is not the kinematics' speed "
                             f"{kin.omega * 60 / (2 * np.pi):.4g} rpm (the DEM's): the operating point's "
                             "residence time would be counted in revolutions the mill does not turn")
        built = (mechanism.build(config, kin, self.graph) for mechanism in MECHANISMS)
        self.mechanisms = [m for m in built if m is not None]
        # carried rows: each mechanism's, in the registry's order, then the tracer id (−1:
        # none), then the colour label when the initial state gives one; the age row of
        # continuous operation is the last (AGE_ROW)
        row = 0
        for mechanism in self.mechanisms:
            mechanism.rows = slice(row, row + mechanism.n_rows)
            row += mechanism.n_rows
        self.tracer_row = row
        self.colour_row = row + 1
        self.tracers = TracerFollower(self.graph, config.n_tracers)
        self.operation = (ContinuousOperation(config, kin, self.mechanisms, kin.point_xy.shape[0] * config.M, self.n_steps,
                                              self.steps_per_revolution, self.tracer_row, AGE_ROW) if continuous else None)

    def initial_state(self, sizes: np.ndarray | None = None, colours: np.ndarray | None = None) -> MillState:
        """The feed (log-uniform, docs/model.md §6), or the given sizes (N, M) m by point; colours
        (N, M) by point, when given, ride along in carried row colour_row."""
        c = self.config
        n_carried = self.tracer_row + (1 if colours is None else 2) + (self.operation is not None)
        if sizes is None:
            distribution, size_range, *shape = c.feed
            state = MillState.feed(self.kin.streamline_start, c.M, size_range, n_carried, c.seed,
                                   (distribution, *shape))
        else:
            state = MillState.from_sizes(self.kin.streamline_start, sizes, n_carried)
        if colours is not None:
            if np.shape(colours) != state.sizes.shape:
                raise ValueError(f"initial colours have shape {np.shape(colours)}; expected {state.sizes.shape}")
            state.carried[self.colour_row] = colours  # slot i sits at point i before the first step
        for mechanism in self.mechanisms:
            mechanism.initial_properties(state.sizes, state.carried[mechanism.rows], c.seed)
        state.carried[self.tracer_row] = -1.0
        if self.operation is not None:
            state.carried[AGE_ROW] = 0.0  # the initial charge came in at step 0
        slots, cells = place_tracers(state.streamline_start, c.M, c.n_tracers, c.seed)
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

    def step(self, state: MillState, history: MillHistory) -> None:
        """Advection, then every mechanism in turn on the new positions; the record."""
        began = time.perf_counter()
        state.advect()
        for mechanism in self.mechanisms:
            mechanism.advance(state, history)
        self._record(state, history)
        history.wall_s[state.step] = time.perf_counter() - began

    def _record(self, state: MillState, h: MillHistory) -> None:
        n = state.step
        if self.config.n_tracers:
            h.tracer_point[n] = self.tracers.points(state, self.tracer_row)
        hit = np.flatnonzero(h.output_steps == n)
        if hit.size:
            h.output_sizes[hit[0]] = state.at_points(state.sizes)
        hit = np.flatnonzero(h.frame_steps == n)
        if hit.size:
            h.frame_d50[hit[0]] = state.at_points(row_medians(state.sizes))
            h.frame_mill_d50[hit[0]] = d50(state.sizes)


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


def run_mill(kin: KinematicsResult, config: MillConfig, checkpoint: Path | None = None,
             stop_after_step: int | None = None, progress: bool = True, *,
             initial_sizes: np.ndarray | None = None, initial_colours: np.ndarray | None = None,
             observer=None, label: str | None = None) -> MillResult:
    """Run (or resume) one mill. checkpoint: file written at the first whole revolution, then
    at a whole revolution once the loop has run CHECKPOINT_COST_RATIO times as long as the
    last write took (so writing costs at most 1/CHECKPOINT_COST_RATIO of the loop, and a kill
    loses about as little), and at the end; resumed at start; one made from another kinematics or config, or corrupt, or whose
    state is out of range, is refused naming it. The memory the run needs is estimated
    and checked first. stop_after_step ends the loop early (an interruption, for the
    resume test). initial_sizes and initial_colours (N, M) by point replace the feed (see
    MillSolver.initial_state); observer(solver, state), when given, is called on the initial
    state and after every step (how a scene reads the run as it goes: the lab drums' indices)."""
    solver = MillSolver(kin, config)
    _check_memory(solver)
    inputs_hash = stage_file.inputs_hash({"config": config.hash(), "kinematics": kin.checksum()})
    state = history = None
    if checkpoint is not None and Path(checkpoint).exists():
        try:
            state, extra = MillState.load(checkpoint, inputs_hash)
        except stage_file.StageFileError as error:
            raise ValueError(f"{error}; delete the checkpoint to start the run afresh") from None
        history = resumed_history(solver, state, extra, checkpoint)
        if solver.operation is not None:
            solver.operation.restore(extra)
    if state is None:
        state = solver.initial_state(initial_sizes, initial_colours)
        history = solver.new_history(state)
    if observer is not None:
        observer(solver, state)
    last = solver.n_steps if stop_after_step is None else min(stop_after_step, solver.n_steps)
    per_revolution = solver.steps_per_revolution
    operation = solver.operation
    done = operation is not None and operation.finished(state.step)
    save_s = saved_at = None  # the last checkpoint write's duration, and when it ended
    with progress_bar(solver.n_steps, label or f"mill M={config.M}", enabled=progress) as bar:
        while state.step < last and not done:
            solver.step(state, history)
            done = operation is not None and operation.after_step(state)
            if observer is not None:
                observer(solver, state)
            bar.update(state.step - bar.n)   # a resumed run starts past 0
            whole = int(state.step // per_revolution) != int((state.step - 1) // per_revolution)
            due = whole and (save_s is None or time.perf_counter() - saved_at >= CHECKPOINT_COST_RATIO * save_s)
            if checkpoint is not None and (due or done or state.step == solver.n_steps):
                began = time.perf_counter()
                state.save(checkpoint, inputs_hash, checkpoint_arrays(config, history, operation, state.step))
                saved_at = time.perf_counter()
                save_s = saved_at - began
    if operation is None:
        return MillResult(config, kin, state, history, solver.n_steps, per_revolution)
    history.end_at(state)
    return MillResult(config, kin, state, history, state.step, per_revolution, operation)
