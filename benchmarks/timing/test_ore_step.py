"""The cost of breakage from ore tests: one mill step at M = 10 with the `t10` law against the
default Table 3 law (`coordination`), both in the same run (same load).

    python -m pytest benchmarks/timing/test_ore_step.py --benchmark-only [--revolutions 1]

The AG mill at the plant runs' M = 10 and 8 swap passes, all three mechanisms, a batch charge from the Rosin–Rammler feed
(fines to 1 mm, which the t10 law breaks and abrades), seed 1. Each round is one
MillSolver.step over the steps after the first of `--revolutions` (1) revolutions; the set-up
and the first step (Numba's cache load) are outside the timing. extra_info: the law, breaks per
step, cells.
"""
from __future__ import annotations

import pytest

FEED = dict(feed_distribution="rosin_rammler", feed_size_min_mm=1.0, feed_x63_mm=100.0, feed_spread=1.0)


@pytest.mark.parametrize("law", ["coordination", "t10"])
def test_ore_step(benchmark, kinematics, revolutions, law):
    from benchmarks.common import ag_file
    from hetmill.model.config import MillConfig
    from hetmill.model.solver import MillSolver
    from liggghts_inputs.runner import charge_power_per_mass_w_kg

    dem_summary = ag_file("dem", "dem_summary.json")  # the t10 law's strikes share the DEM's net power

    n_revolutions = revolutions(1.0)
    # M = 10 and 8 swap passes: the plant runs' setting (config/config.yaml)
    config = MillConfig(M=10, swap_passes=8, revolutions=n_revolutions, output_revolutions=(0.0, n_revolutions),
                        crushing_law={"model": law}, **FEED).with_dem_power(charge_power_per_mass_w_kg(dem_summary))
    solver = MillSolver(kinematics, config)
    state = solver.initial_state()
    history = solver.new_history(state)
    solver.step(state, history)
    steps = max(1, solver.n_steps - 1)
    benchmark.pedantic(solver.step, args=(state, history), rounds=steps)
    benchmark.extra_info.update(law=law, cells=int(state.sizes.size), steps=steps,
                                breaks_per_step=float(history.breaks[1:state.step + 1].mean()))
