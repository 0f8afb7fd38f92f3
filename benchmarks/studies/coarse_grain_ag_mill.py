"""Wall time of coarse-graining a DEM run (the AG mill sampling window), median of repeats.

    NUMBA_NUM_THREADS=2 python -m benchmarks.studies coarse_grain_ag_mill RUN_FOLDER OUT_FOLDER [--repeats 3]

RUN_FOLDER holds dump/particles.dump and dem_summary.json. Each repeat is the
whole stage as the rule runs it (parse, two kernel passes, fields.npz, .vti,
PNG maps); the first repeat loads the Numba cache. Appends a row to
benchmarks/results/coarse_grain_ag_mill.csv.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd

from benchmarks.common import OUT
from coarse_grain.cli import run
from hetmill.common.dump import iter_frames


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_folder", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    dump = args.run_folder / "dump" / "particles.dump"
    times, kernel_times = [], []
    for _ in range(args.repeats):
        start = time.perf_counter()
        record = run(dump, args.run_folder / "dem_summary.json", args.out)
        times.append(time.perf_counter() - start)
        kernel_times.append(record["coarse_grain_wall_time_s"])
    row = {"run": args.run_folder.name, "frames": record["n_frames"],
           "dump_mb": dump.stat().st_size / 1e6,
           "grid_nx": record["grid"]["nx"], "grid_ny": record["grid"]["ny"],
           "kernel_width_m": record["kernel_width_m"], "numba_threads": numba.get_num_threads(),
           "cpu_count": os.cpu_count(), "repeats": args.repeats,
           "stage_wall_s_median": float(np.median(times)), "stage_wall_s_max": float(np.max(times)),
           "read_and_coarse_grain_s_median": float(np.median(kernel_times))}
    row["particles_per_frame"] = next(iter_frames(dump, ["x"])).n_atoms
    print(row)
    csv = OUT / "coarse_grain_ag_mill.csv"
    table = pd.DataFrame([row])
    if csv.exists():
        table = pd.concat([pd.read_csv(csv), table], ignore_index=True)
    table.to_csv(csv, index=False)


if __name__ == "__main__":
    main()
