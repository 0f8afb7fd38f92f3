"""Serial LIGGGHTS against `mpirun -np 2` on a short slice of the AG mill.

    python -m pytest benchmarks/timing/test_dem.py --benchmark-only [--rounds 3]

The AG mill of config/config.yaml with 0.5 revolution of run-up and 0.2 sampled (the
settling tolerances relaxed so the slice always runs the same steps). Each round is one
LIGGGHTS run in a fresh folder; extra_info: particles, steps and the particle-steps/s of
every round as LIGGGHTS reports them. Skipped when no LIGGGHTS binary is found.
"""
from __future__ import annotations

import dataclasses
import shutil
import tempfile
from pathlib import Path

import pytest

from benchmarks.common import REPO


@pytest.mark.parametrize("n_processes", [1, 2])
def test_dem_slice(benchmark, rounds, n_processes):
    from liggghts_inputs.__main__ import mill_from_config
    from liggghts_inputs.prepare import prepare_run_folder
    from liggghts_inputs.runner import run_liggghts

    if shutil.which("liggghts") is None:
        pytest.skip("no liggghts on PATH (make liggghts)")
    if n_processes > 1 and shutil.which("mpirun") is None:
        pytest.skip("no mpirun")
    params = dataclasses.replace(mill_from_config(str(REPO / "config" / "config.yaml"), "ag_mill"),
                                 runup_revolutions=0.5, sampling_revolutions=0.2,
                                 settle_ke_tolerance=100.0, settle_com_tolerance=100.0)
    summaries = []
    with tempfile.TemporaryDirectory() as scratch:
        def fresh_folder():
            return (prepare_run_folder(params, Path(tempfile.mkdtemp(dir=scratch))),), {}

        def run(folder):
            summaries.append(run_liggghts(folder, params, n_processes, show_progress=False))

        benchmark.pedantic(run, setup=fresh_folder, rounds=rounds)
    benchmark.extra_info.update(particles=summaries[0]["particle_count"], steps=summaries[0]["total_steps"],
                                particle_steps_per_s=[s["particle_steps_per_s"] for s in summaries])
