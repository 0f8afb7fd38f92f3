"""Run time of the AG mill (all three mechanisms, 13 revolutions) and the cost of the
segregation/mixing sub-steps.

    /work/main/.venv/bin/python benchmarks/mill_timing.py KINEMATICS_NPZ [repeats]

Rows: exact sub-steps (the default) at M = 100 over 13 revolutions, and the
bounded sub-steps (every sub-step taken, p_max = 1/2) at M = 100 over a quarter
revolution, extrapolated per revolution. wall_s and cpu_s (all threads) of the loop;
the machine is shared, so cpu_s is the steadier number. Writes benchmarks/mill_timing.csv
and benchmarks/mill_timing.png.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from hetmill.common.plotting import plt
import numba
import numpy as np
import pandas as pd

from hetmill.kinematics import KinematicsResult
from hetmill.model.config import MillConfig
from hetmill.model.solver import run_mill

HERE = Path(__file__).resolve().parent

# M = 1000 over 13 revolutions is the "M" row of benchmarks/mill_study.py (one run each).
CASES = [("exact", 100, 13.0), ("bounded", 100, 0.25)]


def main(kinematics: str, repeats: int = 1):
    kin = KinematicsResult.load(kinematics)
    rows = []
    for repeat in range(repeats):
        for mode, M, revolutions in CASES:
            config = MillConfig(M=M, revolutions=revolutions, exact_substeps=mode == "exact",
                                output_revolutions=(0, revolutions), n_tracers=12)
            wall, cpu = time.perf_counter(), time.process_time()
            result = run_mill(kin, config, progress=False)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            h = result.history
            per_rev = result.steps_per_revolution / result.n_steps
            rows.append({"mode": mode, "M": M, "revolutions": revolutions, "repeat": repeat,
                         "threads": numba.get_num_threads(), "wall_s": wall, "cpu_s": cpu,
                         "wall_s_per_revolution": wall * per_rev, "cpu_s_per_revolution": cpu * per_rev,
                         "substeps_max": int(h.max_substeps.max()),
                         "substeps_mean_active_edge": float(h.mean_substeps[1:].mean()),
                         "cell_substeps_per_step": float(h.cell_substeps[1:].mean()),
                         "cell_substeps_per_s": float(h.cell_substeps.sum() / wall)})
            print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    table.to_csv(HERE / "mill_timing.csv", index=False)
    median = table.groupby(["mode", "M"], as_index=False)[["wall_s_per_revolution", "cpu_s_per_revolution"]].median()
    fig, ax = plt.subplots(figsize=(6, 4))
    labels = [f"{m} M={M}" for m, M in zip(median["mode"], median["M"])]
    x = np.arange(len(labels))
    ax.bar(x - 0.2, median["wall_s_per_revolution"] * 13, 0.4, label="wall")
    ax.bar(x + 0.2, median["cpu_s_per_revolution"] * 13, 0.4, label="CPU (all threads)")
    ax.axhline(60, color="k", ls=":", lw=0.8)
    ax.axhline(600, color="k", ls="--", lw=0.8)
    ax.set_xticks(x, labels)
    ax.set_yscale("log")
    ax.set_ylabel("s per 13 revolutions (dotted 60 s, dashed 600 s)")
    ax.set_title("AG mill, all three mechanisms, 2961 points")
    ax.legend()
    fig.tight_layout()
    fig.savefig(HERE / "mill_timing.png", dpi=150)
    plt.close(fig)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 1)
