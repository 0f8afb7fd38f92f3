"""Cost of coarse-graining one frame against the particle count (synthetic frames).

    NUMBA_NUM_THREADS=2 python -m pytest benchmarks/timing/test_coarse_grain.py --benchmark-only [--rounds 3]

Four synthetic frames of n particles (uniform in the lower half of a 3 m AG mill, a 0.3 m
slab, solid fraction 0.3, random velocities and stresses) on a fixed grid (W = 0.13 m, h = 0.065 m), so only the
particle count varies. test_parse_dump: reading the frames back from a dump file;
test_coarse_grain: both kernel passes on the frames in memory. Each round handles all four
frames; extra_info has the seconds per frame of the median round and the dump's size.
"""
from __future__ import annotations

import numpy as np
import pytest

RADIUS = 3.0  # m, AG mill
N_FRAMES = 4
COUNTS = [3_000, 10_000, 30_000, 100_000, 300_000]


def synthetic_frame(rng, n, timestep):
    """n particles, uniform in the lower half of the mill, 0.3 m slab, random velocities."""
    from hetmill.common.dump import STRESS_COLUMNS, Frame

    r = RADIUS * np.sqrt(rng.uniform(0, 1, n))
    theta = rng.uniform(np.pi, 2 * np.pi, n)
    # a solid fraction of 0.3 over the half disc at every n (the mask needs ν > 0.01), so the
    # grains shrink as n grows; the kernels' cost depends on n and the grid, not on the size
    diameter = (0.3 * 0.5 * np.pi * RADIUS ** 2 * 0.3 * 6 / (np.pi * n)) ** (1 / 3)
    columns = {"id": np.arange(n, dtype=float), "type": np.ones(n), "x": r * np.cos(theta), "y": r * np.sin(theta),
               "z": rng.uniform(0, 0.3, n), "vx": rng.normal(size=n), "vy": rng.normal(size=n),
               "vz": rng.normal(size=n), "radius": np.full(n, diameter / 2),
               "mass": np.full(n, 2500 * np.pi / 6 * diameter ** 3)}
    for name in STRESS_COLUMNS:
        columns[name] = rng.normal(size=n)
    box = np.array([[-RADIUS, RADIUS], [-RADIUS, RADIUS], [0, 0.3]])
    return Frame(timestep, box, columns, "synthetic")


@pytest.fixture(scope="module")
def setting():
    from coarse_grain import CoarseGrainParams, MillSlab, coarse_grain

    slab = MillSlab(mill_radius=RADIUS, slab_thickness=0.3, omega=1.4, rho_m=2500)
    params = CoarseGrainParams(kernel_width_diameters=1.0, grid_spacing_m=0.065)
    coarse_grain([synthetic_frame(np.random.default_rng(0), 100, 1)], slab, params, mean_diameter=0.13)  # compile
    return slab, params


def frames(n):
    rng = np.random.default_rng(1)
    return [synthetic_frame(rng, n, k + 1) for k in range(N_FRAMES)]


@pytest.mark.parametrize("particles", COUNTS)
def test_parse_dump(benchmark, tmp_path, rounds, particles):
    from hetmill.common.dump import iter_frames, write_dump

    path = tmp_path / "particles.dump"
    for k, f in enumerate(frames(particles)):
        write_dump(path, f.timestep, f.box, f.columns, append=k > 0)
    benchmark.pedantic(lambda: sum(1 for _ in iter_frames(path)), rounds=rounds)
    benchmark.extra_info.update(frames=N_FRAMES, dump_mb_per_frame=path.stat().st_size / 1e6 / N_FRAMES,
                                s_per_frame=benchmark.stats.stats.median / N_FRAMES)


@pytest.mark.parametrize("particles", COUNTS)
def test_coarse_grain(benchmark, setting, rounds, particles):
    from coarse_grain import coarse_grain

    slab, params = setting
    fields = benchmark.pedantic(coarse_grain, args=(frames(particles), slab, params), kwargs={"mean_diameter": 0.13},
                                rounds=rounds)
    benchmark.extra_info.update(frames=N_FRAMES, grid_nx=len(fields.x), s_per_frame=benchmark.stats.stats.median / N_FRAMES)
