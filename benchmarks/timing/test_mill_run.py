"""Whole AG-mill runs in process: exact against bounded segregation/mixing sub-steps.

    python -m pytest benchmarks/timing/test_mill_run.py --benchmark-only [--rounds 3] [--revolutions 13]

All three mechanisms, M = 100, 12 tracers: exact sub-steps (the default) over 13 revolutions,
and bounded sub-steps (every sub-step taken, p_max = 1/2) over a quarter revolution (they
cost about 20× more per step). Each round is one run_mill; extra_info has the steps, the
sub-step counts and the seconds per revolution of the median run. Add
`--benchmark-timer time.process_time` for CPU time of all threads.
"""
from __future__ import annotations

import pytest

CASES = {"exact": 13.0, "bounded": 0.25}


@pytest.mark.parametrize("mode", list(CASES))
def test_mill_run(benchmark, kinematics, rounds, revolutions, mode):
    from hetmill.model.config import MillConfig
    from hetmill.model.solver import run_mill

    n_revolutions = revolutions(CASES[mode])
    config = MillConfig(M=100, revolutions=n_revolutions, exact_substeps=mode == "exact",
                        output_revolutions=(0, n_revolutions), n_tracers=12)
    run_mill(kinematics, MillConfig(M=100, revolutions=0.05, output_revolutions=(0,)), progress=False)  # compile
    result = benchmark.pedantic(run_mill, args=(kinematics, config), kwargs={"progress": False}, rounds=rounds)
    h = result.history
    per_revolution = result.steps_per_revolution / result.n_steps
    benchmark.extra_info.update(revolutions=n_revolutions, steps=int(result.n_steps),
                                s_per_revolution_median=benchmark.stats.stats.median * per_revolution,
                                substeps_max=int(h.max_substeps.max()),
                                substeps_mean_active_edge=float(h.mean_substeps[1:].mean()),
                                cell_substeps_per_step=float(h.cell_substeps[1:].mean()))
