"""Wall time of the kinematics stage against the number of material points.

    python -m pytest benchmarks/timing/test_kinematics.py --benchmark-only [--rounds 3]

run_kinematics on the analytic mixing drum (200 grid cells across, 15 stream tubes), steps
per revolution 100 … 3200 (the number of points grows with them); one warm-up run first
(Numba compiled or loaded from its cache). extra_info: points, edges and the fraction of
V_i ρ_b within 10 % of Δψ Δt.
"""
from __future__ import annotations

import pytest

DRUM = dict(diameter=0.138, speed_rpm=4.5, fill_fraction=0.5, repose_angle_deg=20.6, grain_size=1.8e-3,
            particle_density=1100.0, layer_thickness_ratio=0.2, grid_cells=200)


@pytest.fixture(scope="module")
def drum_fields():
    from hetmill.kinematics.drum import DrumParameters, rolling_drum_fields
    from hetmill.kinematics.pipeline import run_kinematics

    fields = rolling_drum_fields(DrumParameters(**DRUM))
    run_kinematics(fields, 15, 200)  # warm-up
    return fields


@pytest.mark.parametrize("steps_per_revolution", [100, 200, 400, 800, 1600, 3200])
def test_run_kinematics(benchmark, drum_fields, rounds, steps_per_revolution):
    from hetmill.kinematics.pipeline import run_kinematics

    result = benchmark.pedantic(run_kinematics, args=(drum_fields, 15, steps_per_revolution), rounds=rounds)
    benchmark.extra_info.update(n_points=int(result.point_xy.shape[0]), n_edges=int(result.edges.shape[0]),
                                fraction_within_10pct=float(result.report["fraction_within_10pct"]))
