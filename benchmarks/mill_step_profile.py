"""Where the mill step's milliseconds go, by stage, at M = 100 and M = 1000.

    python -m benchmarks mill_step_profile [--label LABEL] [--revolutions 2] [--M 100 1000]
                                           [--kinematics KIN.npz]

The AG mill with all three mechanisms (pair scheme, exact sub-steps, seed 1). Every
function the step calls that belongs to a stage below is wrapped by a timer that keeps
its *own* time (its callees' wrapped time subtracted), on the wall clock (perf_counter);
the time of a step not spent in any wrapped function is "Python between kernels". The
set-up (solver, feed, history) and first step of a run, where Numba loads its cache or
compiles, are reported apart as their time above one step, with a warm cache and, in a
fresh process with an empty NUMBA_CACHE_DIR, with none (the JIT compile). Rows are tagged with LABEL,
so a run with the code before a change and one after sit side by side in
benchmarks/mill_step_profile.csv (columns: label, M, stage, ms_per_step, share, steps,
load_average). The wrappers cost ~1 µs per call; they are part of the figures.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict

import numba
import numpy as np
import pandas as pd

from benchmarks.common import HERE, KINEMATICS_HELP, ag_kinematics, load_average, load_kinematics

# (module, attribute or Class.method) -> stage; names a revision lacks are skipped, so the
# same table profiles the code before and after a change.
STAGES = {
    ("hetmill.model.mechanisms.crushing", "KineticCrushing.crush"): "crushing",
    ("hetmill.model.mechanisms.crushing", "_crush"): "crushing",
    ("hetmill.model.mechanisms.segregation", "point_size_statistics"): "point statistics",
    ("hetmill.model.mechanisms.swaps", "_point_statistics"): "point statistics",
    ("hetmill.model.mechanisms.mixing", "diffusivity"): "D of Eq. 9",
    ("hetmill.model.mechanisms.swaps", "PairScheme.edge_rates"): "edge rates",
    ("hetmill.model.mechanisms.swaps", "SwapInputs.__init__"): "edge rates",
    ("hetmill.model.mechanisms.swaps", "PairScheme.active_class"): "pairing (class, partners)",
    ("hetmill.model.mechanisms.swaps", "_pair_swap_class"): "swap kernel",
    # the fused pass: statistics and rates of the active edges' points inside the swap kernel
    ("hetmill.model.mechanisms.swaps.pair", "_pair_pass"): "swap kernel",
    ("hetmill.model.mechanisms.swaps.pair", "PairScheme.active_class"): "pairing (class, partners)",
    ("hetmill.model.mechanisms.swaps.pair", "PairScheme._segregation_drift"): "edge rates",
    ("hetmill.model.mechanisms.segregation", "point_mean_sizes"): "point statistics",
    ("hetmill.model.mechanisms.mixing", "Diffusivity.__call__"): "D of Eq. 9",
    ("hetmill.model.state", "MillState.advect"): "bookkeeping (advection, slots, record)",
    ("hetmill.model.state", "MillState.point_of_slot"): "bookkeeping (advection, slots, record)",
    ("hetmill.model.state", "MillState.slot_of_point"): "bookkeeping (advection, slots, record)",
    ("hetmill.model.solver", "MillSolver._record"): "bookkeeping (advection, slots, record)",
    ("hetmill.model.solver", "_tracer_slots"): "bookkeeping (advection, slots, record)",
}


class StageTimer:
    """Own wall time per stage of the wrapped functions (nested calls subtracted)."""

    def __init__(self):
        self.own = defaultdict(float)
        self.own_cpu = defaultdict(float)
        self._child = [[0.0, 0.0]]

    def wrap(self, function, stage):
        def timed(*args, **kwargs):
            self._child.append([0.0, 0.0])
            began, began_cpu = time.perf_counter(), time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                elapsed, elapsed_cpu = time.perf_counter() - began, time.process_time() - began_cpu
                children, children_cpu = self._child.pop()
                self.own[stage] += elapsed - children
                self.own_cpu[stage] += elapsed_cpu - children_cpu
                self._child[-1][0] += elapsed
                self._child[-1][1] += elapsed_cpu
        return timed

    def reset(self):
        self.own.clear()
        self.own_cpu.clear()
        self._child = [[0.0, 0.0]]

    def install(self):
        """Wrap every STAGES function wherever a loaded hetmill module refers to it."""
        import importlib

        for (module_name, name), stage in STAGES.items():
            try:
                module = importlib.import_module(module_name)
            except ModuleNotFoundError:  # a stage of another revision's layout
                continue
            owner, _, attribute = name.rpartition(".")
            holder = getattr(module, owner, None) if owner else module
            if holder is None or not hasattr(holder, attribute):
                continue
            original = getattr(holder, attribute)
            timed = self.wrap(original, stage)
            setattr(holder, attribute, timed)
            if not owner:  # module functions are also imported by name elsewhere
                for other in list(sys.modules.values()):
                    if getattr(other, "__name__", "").startswith("hetmill") and getattr(other, attribute, None) is original:
                        setattr(other, attribute, timed)


def profile_run(kin, M: int, revolutions: float) -> tuple[dict, float, int]:
    """(wall, CPU) s per step of each stage over the steps after the first; wall s of the
    set-up and first step."""
    from hetmill.model.config import MillConfig
    from hetmill.model.solver import MillSolver

    timer = StageTimer()
    timer.install()
    began = time.perf_counter()
    solver = MillSolver(kin, MillConfig(M=M, revolutions=revolutions, output_revolutions=(0.0, revolutions)))
    state = solver.initial_state()
    history = solver.new_history(state)
    solver.step(state, history)
    first = time.perf_counter() - began
    timer.reset()
    steps = solver.n_steps - 1
    began, began_cpu = time.perf_counter(), time.process_time()
    while state.step < solver.n_steps:
        solver.step(state, history)
    total, total_cpu = time.perf_counter() - began, time.process_time() - began_cpu
    stages = {stage: (own / steps, timer.own_cpu[stage] / steps) for stage, own in timer.own.items()}
    stages["Python between kernels"] = (total / steps - sum(w for w, _ in stages.values()),
                                        total_cpu / steps - sum(c for _, c in stages.values()))
    stages["step (total)"] = (total / steps, total_cpu / steps)
    return stages, first, steps


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--label", default="current")
    parser.add_argument("--revolutions", type=float, default=2.0)
    parser.add_argument("--M", type=int, nargs="+", default=[100, 1000])
    parser.add_argument("--kinematics", help=KINEMATICS_HELP)
    parser.add_argument("--code", help="a source tree whose hetmill to profile instead of this one's "
                                           "(e.g. the export of mill_identity)")
    parser.add_argument("--first-step-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    args.kinematics = ag_kinematics(args.kinematics)
    if args.code:
        sys.path.insert(0, args.code)
    kin = load_kinematics(args.kinematics)
    if args.first_step_only:  # the child of the cold-cache measurement
        _, first, _ = profile_run(kin, args.M[0], 0.05)
        print(json.dumps({"first_step_s": first}))
        return
    rows = []
    for M in args.M:
        stages, first, steps = profile_run(kin, M, args.revolutions)
        load = load_average()
        total, total_cpu = stages["step (total)"]
        common = {"label": args.label, "M": M, "threads": numba.get_num_threads(), "load_average": load}
        for stage, (seconds, cpu) in sorted(stages.items(), key=lambda item: -item[1][0]):
            rows.append({**common, "stage": stage, "ms_per_step": 1e3 * seconds, "cpu_ms_per_step": 1e3 * cpu,
                         "share": seconds / total, "steps": steps})
        rows.append({**common, "stage": "set-up + first step, warm cache (extra)", "ms_per_step": 1e3 * (first - total),
                     "cpu_ms_per_step": np.nan, "share": np.nan, "steps": 1})
        if M == args.M[0]:
            cold = cold_first_step(args.kinematics, M, args.code)
            rows.append({**common, "stage": "set-up + first step, empty cache (extra): JIT compile",
                         "ms_per_step": 1e3 * (cold - total), "cpu_ms_per_step": np.nan, "share": np.nan,
                         "steps": 1})
    table = pd.DataFrame(rows)
    path = HERE / "mill_step_profile.csv"
    if path.exists():
        old = pd.read_csv(path)
        table = pd.concat([old[old["label"] != args.label], table], ignore_index=True)
    table.to_csv(path, index=False, float_format="%.4g")
    print(table[table["label"] == args.label].to_string(index=False))


def cold_first_step(kinematics: str, M: int, code: str | None) -> float:
    """Set-up and first step's wall time in a fresh process whose Numba cache is empty."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-m", "benchmarks.mill_step_profile", "--first-step-only",
                              "--M", str(M), "--kinematics", kinematics, *(["--code", code] if code else [])],
                             env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])["first_step_s"]


if __name__ == "__main__":
    main()
