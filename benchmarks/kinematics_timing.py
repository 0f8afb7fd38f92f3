"""Wall time of the kinematics stage against the number of material points.

    python benchmarks/kinematics_timing.py   ->  benchmarks/kinematics_timing.{csv,png}

Mixing drum (200 grid cells across), 15 stream tubes, steps per revolution
varied; the median of 3 runs after one warm-up (Numba compiled, cached).
"""
from __future__ import annotations

import time
from pathlib import Path

from hetmill.common.plotting import plt
import numpy as np
import pandas as pd

from hetmill.kinematics.drum import DrumParameters, rolling_drum_fields
from hetmill.kinematics.pipeline import run_kinematics

HERE = Path(__file__).parent
DRUM = DrumParameters(diameter=0.138, speed_rpm=4.5, fill_fraction=0.5, repose_angle_deg=20.6,
                      grain_size=1.8e-3, particle_density=1100.0, layer_thickness_ratio=0.2, grid_cells=200)


def main():
    fields = rolling_drum_fields(DRUM)
    run_kinematics(fields, 15, 200)     # warm-up
    rows = []
    for steps in (100, 200, 400, 800, 1600, 3200):
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            result = run_kinematics(fields, 15, steps)
            times.append(time.perf_counter() - t0)
        rows.append({"steps_per_revolution": steps, "n_points": result.point_xy.shape[0],
                     "n_edges": result.edges.shape[0], "wall_time_s": float(np.median(times)),
                     "fraction_within_10pct": result.report["fraction_within_10pct"]})
        print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    table.to_csv(HERE / "kinematics_timing.csv", index=False)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].loglog(table.n_points, table.wall_time_s, "o-")
    ax[0].set_xlabel("material points")
    ax[0].set_ylabel("wall time (s), median of 3")
    ax[0].set_title("run_kinematics, mixing drum, 15 tubes")
    ax[1].semilogx(table.steps_per_revolution, table.fraction_within_10pct, "o-")
    ax[1].axhline(0.9, color="k", lw=0.5)
    ax[1].set_xlabel("steps per revolution")
    ax[1].set_ylabel("fraction of V_i ρ_b within 10 % of Δψ Δt")
    fig.tight_layout()
    fig.savefig(HERE / "kinematics_timing.png", dpi=120)


if __name__ == "__main__":
    main()
