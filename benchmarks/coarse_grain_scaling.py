"""Cost of coarse-graining one frame against the particle count (synthetic frames).

Writes benchmarks/coarse_grain_scaling.csv and .png: median over repeats of
(1) parsing the frame from a dump file and (2) both kernel passes
(coarse_grain on frames in memory, per frame). Run from the repository root:

    PYTHONPATH=. NUMBA_NUM_THREADS=2 .venv/bin/python benchmarks/coarse_grain_scaling.py
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from hetmill.common.plotting import plt
import numba
import numpy as np
import pandas as pd

from coarse_grain import CoarseGrainParams, MillSlab, coarse_grain
from hetmill.common.dump import Frame, iter_frames, write_dump
from hetmill.common.dump import STRESS_COLUMNS

HERE = Path(__file__).parent
RADIUS = 3.0  # m, AG mill


def synthetic_frame(rng, n, timestep):
    """n particles, uniform in the lower half of the mill, 0.3 m slab, random velocities."""
    r = RADIUS * np.sqrt(rng.uniform(0, 1, n))
    theta = rng.uniform(np.pi, 2 * np.pi, n)
    x, y = r * np.cos(theta), r * np.sin(theta)
    diameter = np.sqrt(0.5 * np.pi * RADIUS ** 2 * 0.6 / n)  # ~ a packed monolayer per slab
    columns = {"id": np.arange(n, dtype=float), "type": np.ones(n), "x": x, "y": y,
               "z": rng.uniform(0, 0.3, n), "vx": rng.normal(size=n), "vy": rng.normal(size=n),
               "vz": rng.normal(size=n), "radius": np.full(n, diameter / 2),
               "mass": np.full(n, 2500 * np.pi / 6 * diameter ** 3)}
    for name in STRESS_COLUMNS:
        columns[name] = rng.normal(size=n)
    box = np.array([[-RADIUS, RADIUS], [-RADIUS, RADIUS], [0, 0.3]])
    return Frame(timestep, box, columns, "synthetic")


def main(counts=(3_000, 10_000, 30_000, 100_000, 300_000), n_frames=4, repeats=3):
    rng = np.random.default_rng(1)
    slab = MillSlab(mill_radius=RADIUS, slab_thickness=0.3, omega=1.4, rho_m=2500)
    # a fixed grid (AG mill: W = 0.13 m, h = 0.065 m) so that only the particle count varies
    params = CoarseGrainParams(kernel_width_diameters=1.0, grid_spacing_m=0.065)
    rows = []
    coarse_grain([synthetic_frame(rng, 100, 1)], slab, params, mean_diameter=0.13)  # compile
    for n in counts:
        frames = [synthetic_frame(rng, n, k + 1) for k in range(n_frames)]
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "particles.dump"
            for k, f in enumerate(frames):
                write_dump(path, f.timestep, f.box, f.columns, append=k > 0)
            size_mb = path.stat().st_size / 1e6
            parse, kernel = [], []
            for _ in range(repeats):
                start = time.perf_counter()
                for _frame in iter_frames(path):
                    pass
                parse.append((time.perf_counter() - start) / n_frames)
                start = time.perf_counter()
                fields = coarse_grain(frames, slab, params, mean_diameter=0.13)
                kernel.append((time.perf_counter() - start) / n_frames)
        rows.append({"particles": n, "frames": n_frames, "dump_mb_per_frame": size_mb / n_frames,
                     "parse_s_per_frame": float(np.median(parse)),
                     "coarse_grain_s_per_frame": float(np.median(kernel)),
                     "grid_nx": len(fields.x), "numba_threads": numba.get_num_threads(),
                     "repeats": repeats})
        print(rows[-1])
    table = pd.DataFrame(rows)
    table.to_csv(HERE / "coarse_grain_scaling.csv", index=False)
    fig, ax = plt.subplots(figsize=(5.5, 4), dpi=120)
    ax.loglog(table.particles, table.parse_s_per_frame, "o-", label="parse dump text")
    ax.loglog(table.particles, table.coarse_grain_s_per_frame, "s-", label="two kernel passes")
    ref = table.coarse_grain_s_per_frame.iloc[-1] * table.particles / table.particles.iloc[-1]
    ax.loglog(table.particles, ref, "k:", label="linear")
    ax.set_xlabel("particles per frame")
    ax.set_ylabel("seconds per frame (median)")
    n = table.grid_nx.iloc[0]
    ax.set_title(f"coarse_grain cost, {numba.get_num_threads()} threads, {n}x{n} grid, W/h = 2", fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(HERE / "coarse_grain_scaling.png")


if __name__ == "__main__":
    main()
