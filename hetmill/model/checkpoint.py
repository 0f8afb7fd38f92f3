"""Checkpoint and resume of a mill run: what rides in the checkpoint beside the state, and
the checks that a checkpoint's history is the one this run would have at its step."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hetmill.model.history import MillHistory
from hetmill.model.state import MillState


def checkpoint_arrays(config, history: MillHistory, operation, step: int) -> dict:
    """What rides in the checkpoint beside the state at `step`: the config's hash, the history
    recorded so far and, in continuous operation, its record."""
    return {"config_hash": np.array(config.hash()), **history.arrays(step), **(operation.arrays() if operation else {})}


def resumed_history(solver, state: MillState, extra: dict, checkpoint: Path) -> MillHistory:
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
        saved = MillHistory.from_arrays(extra)
    except TypeError:
        raise ValueError(f"checkpoint {checkpoint} was written by another version of the solver; delete it") from None
    history = solver.new_history(state)
    history.resume_from(saved, state.step, f"checkpoint {checkpoint}")
    return history
