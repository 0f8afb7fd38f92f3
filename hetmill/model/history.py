"""What the mill's time loop records: PSD snapshots, d50 frames, per-step counts and the
tracer cells, followed from step to step (all by point, not slot; kept in the checkpoint)."""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from hetmill.model.screening import d50, row_medians
from hetmill.model.state import MillState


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
        for name in self.per_step_names():
            setattr(self, name, getattr(self, name)[:n + 1])

    # the record's arrays by what their rows are: one a snapshot, one a frame, one a step
    SNAPSHOT_ROWS = ("output_sizes",)
    FRAME_ROWS = ("frame_d50", "frame_mill_d50")
    STEPS = ("output_steps", "frame_steps")  # kept whole: they say which rows the run will have

    @classmethod
    def per_step_names(cls) -> list[str]:
        """The arrays with one row per step, 0 to n_steps: every one that is neither a snapshot, a frame nor the steps."""
        return [f.name for f in fields(cls) if f.name not in cls.SNAPSHOT_ROWS + cls.FRAME_ROWS + cls.STEPS]

    def recorded_rows(self, name: str, step: int) -> int:
        """Rows of array `name` recorded up to `step`: snapshots or frames at steps <= step, or steps 0..step."""
        if name in self.SNAPSHOT_ROWS:
            return int(np.count_nonzero(self.output_steps <= step))
        if name in self.FRAME_ROWS:
            return int(np.count_nonzero(self.frame_steps <= step))
        return step + 1

    def arrays(self, step: int | None = None) -> dict:
        """Every array by name; with `step`, only the rows recorded up to it (what a checkpoint keeps:
        the arrays are sized for the whole run, which for a long continuous run is most of its size)."""
        return {f"history_{f.name}": getattr(self, f.name) if step is None or f.name in self.STEPS
                else getattr(self, f.name)[:self.recorded_rows(f.name, step)] for f in fields(self)}

    @classmethod
    def from_arrays(cls, arrays: dict) -> "MillHistory":
        return cls(**{k[8:]: v for k, v in arrays.items() if k.startswith("history_")})

    def resume_from(self, saved: "MillHistory", step: int, source: str) -> None:
        """Take the rows `saved` recorded up to `step` (a checkpoint's history: those rows only, or
        every row as older checkpoints kept them); ValueError naming `source` when an array's shape,
        dtype or the steps of the snapshots and frames are not this run's."""
        if not all(np.array_equal(getattr(saved, name), getattr(self, name)) for name in self.STEPS):
            raise ValueError(f"{source}: its output steps are not this run's")
        for name in self.SNAPSHOT_ROWS + self.FRAME_ROWS + tuple(self.per_step_names()):
            mine, got = getattr(self, name), getattr(saved, name)
            rows = self.recorded_rows(name, step)
            if got.dtype != mine.dtype or got.shape[1:] != mine.shape[1:] or got.shape[0] not in (rows, mine.shape[0]):
                raise ValueError(f"{source}: history {name!r} has shape {got.shape}, this run's {(rows, *mine.shape[1:])} "
                                 f"at step {step}")
            mine[:rows] = got[:rows]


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


def place_tracers(start: np.ndarray, M: int, n_tracers: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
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


class TracerFollower:
    """The point of every tracer cell at each step. A tracer's slot is followed from the
    last step's (it stayed, or swapped to a neighbouring point's slot), so a step reads a
    few rows, not the N·M cells of a full scan; a scan runs at the start, after a skipped
    step, and when a tracer moved further (several swap passes)."""

    def __init__(self, graph, n_tracers: int):
        self.n_tracers = n_tracers
        ends = graph.edges[graph.neighbour_edge]  # CSR: the other end of every face of each point
        owner = np.repeat(np.arange(graph.n_cells), np.diff(graph.neighbour_start))
        self._neighbour_start = graph.neighbour_start
        self._neighbour_other = np.ascontiguousarray(np.where(ends[:, 0] == owner, ends[:, 1], ends[:, 0]))
        self._slot, self._step = None, -1  # slot of every tracer, at step _step

    def points(self, state: MillState, tracer_row: int) -> np.ndarray:
        """(n_tracers,) point of each tracer id at state.step (tracer ids ride in carried[tracer_row])."""
        row = state.carried[tracer_row]
        if self._slot is None or self._step != state.step - 1 or not _follow_tracers(
                row, self._slot, state.point_of_slot(), state.slot_of_point(), self._neighbour_start,
                self._neighbour_other):
            self._slot = np.empty(self.n_tracers, dtype=np.int64)
            _tracer_slots(row, self._slot)
        self._step = state.step
        return state.point_of_slot()[self._slot]
