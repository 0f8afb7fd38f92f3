"""CPU time of one swap pass of the AG mill, git revision REV against the working tree.

    python -m benchmarks swap_pass REV [--repeats 2] [--M 100 1000] [--threads 1]

The pass as the time loop runs it (MillSolver._swap_pass: statistics, D of Eq. 9, rates,
swaps; all three mechanisms, pair scheme, exact sub-steps) from the state after a
quarter revolution, on one Numba thread by default (CPU time, which a shared machine
disturbs less than wall time). Each measurement is a process running the code of one
tree (REV exported as by mill_identity), the trees alternating, so the two are measured
side by side; the swaps counted must agree. Writes benchmarks/swap_pass_before_after.csv.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import pandas as pd

import inspect

from benchmarks.common import HERE, KINEMATICS_HELP, REPO, ag_kinematics, load_average, load_kinematics
from benchmarks.mill_identity import export_tree

RUNNER = inspect.getsource(load_kinematics) + """
import json, sys, time
import numba, numpy as np
from hetmill.model.config import MillConfig
from hetmill.model.solver import MillSolver, run_mill
kinematics, M, threads = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
kin = load_kinematics(kinematics)
state = run_mill(kin, MillConfig(M=M, revolutions=0.25, output_revolutions=(0.0, 0.25)), progress=False).state
numba.set_num_threads(threads)
solver = MillSolver(kin, MillConfig(M=M))
history = solver.new_history(state)
steps = 20 if M <= 100 else 4
state.advect(); solver._swap_pass(state, history, state.slot_of_point(), 0, state.step, 1)  # warm
history.swaps[:] = 0
cpu, wall = time.process_time(), time.perf_counter()
for _ in range(steps):
    state.advect()
    solver._swap_pass(state, history, state.slot_of_point(), 0, state.step, 1)
print(json.dumps({"cpu_ms_per_pass": (time.process_time() - cpu) / steps * 1e3,
                  "wall_ms_per_pass": (time.perf_counter() - wall) / steps * 1e3, "passes": steps,
                  "swaps": int(history.swaps[0])}))
"""


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("revision")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--M", type=int, nargs="+", default=[100, 1000])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--kinematics", help=KINEMATICS_HELP)
    args = parser.parse_args()
    args.kinematics = ag_kinematics(args.kinematics)
    trees = {f"at {args.revision}": export_tree(args.revision), "working tree": REPO}
    rows = []
    for M in args.M:
        for repeat in range(args.repeats):
            for code, tree in trees.items():
                env = {**os.environ, "PYTHONPATH": str(tree)}
                load = load_average()
                out = subprocess.run([sys.executable, "-c", RUNNER, args.kinematics, str(M), str(args.threads)],
                                     cwd=tree, env=env, check=True, capture_output=True, text=True).stdout
                rows.append({"code": code, "M": M, "repeat": repeat, "threads": args.threads, "load_average": load,
                             **json.loads(out.strip().splitlines()[-1])})
                print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    for M, part in table.groupby("M"):
        if part["swaps"].nunique() != 1:
            raise SystemExit(f"M = {M}: the trees' swap counts differ ({sorted(part['swaps'].unique())})")
    table.to_csv(HERE / "swap_pass_before_after.csv", index=False, float_format="%.4g")
    print(table.groupby(["M", "code"])[["cpu_ms_per_pass", "wall_ms_per_pass"]].median())


if __name__ == "__main__":
    main()
