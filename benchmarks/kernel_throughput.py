"""Throughput of each mill kernel in cell-steps per second, on 1 and 2 Numba threads.

    python -m benchmarks kernel_throughput [--repeats 5] [--steps 20] [--kinematics KIN.npz]

On the AG mill (2961 points, M = 100: 296 100 cells) from the state after one revolution
of all three mechanisms (the stalled regime the long runs spend their time in), each
kernel alone as the time loop calls it:
- advection: MillState.advect plus the point_of_slot / slot_of_point look-ups a step makes
  (an offset per ring: its cost is per point, not per cell);
- crushing: KineticCrushing.crush;
- segregation, mixing: the swap scheme's advance with only ∇p_k, or only D (mixing
  includes computing D from the local mean size), for the pair and the paper scheme.
Configurations interleaved, median of the repeats; wall time (cell-steps/s) and CPU time
of all threads. benchmarks/swap_kernels.csv has the swap kernels on the validation lattice.
Writes benchmarks/kernel_throughput.csv and benchmarks/kernel_throughput.png.
"""
from __future__ import annotations

import argparse
import time

from hetmill.common.plotting import plt
import numba
import numpy as np
import pandas as pd

from benchmarks.common import HERE, ag_file, load_average
from hetmill.kinematics import KinematicsResult
from hetmill.model.mechanisms.swaps import SwapInputs
from hetmill.model.config import MillConfig
from hetmill.model.solver import MillSolver, run_mill

M = 100


def kernels(kin, state):
    """name -> (scheme, function of the step number that runs the kernel once)."""
    pair = MillSolver(kin, MillConfig(M=M))
    paper = MillSolver(kin, MillConfig(M=M, scheme="paper"))
    dt = kin.dt
    f = kin.point_fields

    def advection(step):
        state.advect()
        state.point_of_slot()
        state.slot_of_point()

    def crushing(step):
        pair.law.crush(state.sizes, state.carried, f["fluctuating_velocity"][state.point_of_slot()], dt, step)

    def swaps(solver, mechanism):
        if mechanism == "segregation":
            inputs = SwapInputs(f["rho_b"], solver.grad_pk, solver.config.c0_per_s)
        else:  # D of Eq. 9, evaluated by the scheme from the local mean size
            inputs = SwapInputs(f["rho_b"], None, solver.config.c0_per_s, solver.inputs.diffusivity)

        def run(step):
            solver.swaps.advance(state.sizes, state.carried, dt, inputs, step, state.slot_of_point())
        return run

    return {("advection", "-"): advection, ("crushing", "-"): crushing,
            ("segregation", "pair"): swaps(pair, "segregation"), ("mixing", "pair"): swaps(pair, "mixing"),
            ("segregation", "paper"): swaps(paper, "segregation"), ("mixing", "paper"): swaps(paper, "mixing")}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--kinematics")
    args = parser.parse_args()
    kin = KinematicsResult.load(ag_file("kinematics", "kinematics.npz", args.kinematics))
    state = run_mill(kin, MillConfig(M=M, revolutions=1, output_revolutions=(0, 1)), progress=False).state
    cells = state.sizes.size
    runs = kernels(kin, state)
    for run in runs.values():  # compile both thread counts' paths
        run(10**6)
    rows = []
    step = 2 * 10**6
    for repeat in range(args.repeats):
        for threads in (1, 2):
            numba.set_num_threads(threads)
            for (kernel, scheme), run in runs.items():
                steps = args.steps if scheme != "paper" else max(2, args.steps // 5)
                load = load_average()
                wall, cpu = time.perf_counter(), time.process_time()
                for _ in range(steps):
                    step += 1
                    run(step)
                wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
                rows.append({"kernel": kernel, "scheme": scheme, "threads": threads, "repeat": repeat,
                             "steps": steps, "cells": cells, "wall_s_per_step": wall / steps,
                             "cpu_s_per_step": cpu / steps, "load_average": load})
        print(f"repeat {repeat} done", flush=True)
    raw = pd.DataFrame(rows)
    raw["cell_steps_per_s_wall"] = raw["cells"] / raw["wall_s_per_step"]
    raw["cell_steps_per_cpu_s"] = raw["cells"] / raw["cpu_s_per_step"]
    table = (raw.groupby(["kernel", "scheme", "threads"], sort=False)
             .agg(cells=("cells", "first"), repeats=("repeat", "count"),
                  wall_ms_per_step_median=("wall_s_per_step", lambda s: 1e3 * s.median()),
                  cell_steps_per_s_median=("cell_steps_per_s_wall", "median"),
                  cell_steps_per_s_min=("cell_steps_per_s_wall", "min"),
                  cell_steps_per_s_max=("cell_steps_per_s_wall", "max"),
                  cell_steps_per_cpu_s_median=("cell_steps_per_cpu_s", "median"),
                  load_average_median=("load_average", "median"))
             .reset_index())
    table.to_csv(HERE / "kernel_throughput.csv", index=False, float_format="%.4g")
    print(table.to_string(index=False))
    fig, ax = plt.subplots(figsize=(8, 4))
    labels = [f"{k}\n{s}" if s != "-" else k for k, s in table[table["threads"] == 1][["kernel", "scheme"]].values]
    x = np.arange(len(labels))
    for offset, threads in ((-0.2, 1), (0.2, 2)):
        part = table[table["threads"] == threads]
        ax.bar(x + offset, part["cell_steps_per_s_median"], 0.4, label=f"{threads} thread{'s' * (threads > 1)}")
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("cell-steps/s (wall, median)")
    ax.set_title(f"AG mill kernels, {cells} cells (M = {M}); load average ≈ {raw['load_average'].median():.0f}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(HERE / "kernel_throughput.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
