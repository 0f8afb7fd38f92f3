"""Each AG-mill kernel alone, as the time loop calls it, in cell-steps/s; and one swap pass.

    python -m pytest benchmarks/timing/test_mill_kernels.py --benchmark-only [--kinematics KIN.npz]

From the state after one revolution of all three mechanisms at M = 100 (the stalled regime
the long runs spend their time in), on 1 and 2 Numba threads:
- advection: MillState.advect plus the point_of_slot / slot_of_point look-ups a step makes
  (an offset per ring: its cost is per point, not per cell);
- crushing: KineticCrushing.crush;
- segregation, mixing: the swap scheme's advance with only ∇p_k, or only D (mixing includes
  computing D from the local mean size), for the pair and the paper scheme.
test_swap_pass: one swap pass as the loop runs it (statistics, D of Eq. 9, rates, swaps; all
three mechanisms, pair scheme, exact sub-steps) from the state after a quarter revolution,
at M = 100 and 1000. extra_info: cells and cell_steps_per_s of the median call.
"""
from __future__ import annotations

import itertools

import pytest

from benchmarks.timing import per_second

M = 100
KERNELS = [("advection", "-"), ("crushing", "-"), ("segregation", "pair"), ("mixing", "pair"),
           ("segregation", "paper"), ("mixing", "paper")]


@pytest.fixture(scope="module")
def stalled_state(kinematics):
    from hetmill.model.config import MillConfig
    from hetmill.model.solver import run_mill

    return run_mill(kinematics, MillConfig(M=M, revolutions=1, output_revolutions=(0, 1)), progress=False).state


def kernel(kin, state, name, scheme):
    """A function of the step number that runs the kernel once."""
    from hetmill.model.config import MillConfig
    from hetmill.model.mechanisms.crushing import KineticCrushing
    from hetmill.model.mechanisms.swaps import SwapInputs, SwapTransport
    from hetmill.model.solver import MillSolver

    solver = MillSolver(kin, MillConfig(M=M, scheme=scheme if scheme != "-" else "pair"))
    law = next(m for m in solver.mechanisms if isinstance(m, KineticCrushing))
    transport = next(m for m in solver.mechanisms if isinstance(m, SwapTransport))
    f = kin.point_fields
    if name == "advection":
        def run(step):
            state.advect()
            state.point_of_slot()
            state.slot_of_point()
    elif name == "crushing":
        def run(step):
            law.crush(state.sizes, state.carried[law.rows], f["fluctuating_velocity"][state.point_of_slot()], kin.dt,
                      step)
    else:
        if name == "segregation":
            inputs = SwapInputs(f["rho_b"], transport.inputs.grad_pk, solver.config.c0_per_s)
        else:  # D of Eq. 9, evaluated by the scheme from the local mean size
            inputs = SwapInputs(f["rho_b"], None, solver.config.c0_per_s, transport.inputs.diffusivity)

        def run(step):
            transport.scheme.advance(state.sizes, state.carried, kin.dt, inputs, step, state.slot_of_point())
    return run


@pytest.mark.parametrize("n_threads", [1, 2])
@pytest.mark.parametrize("name,scheme", KERNELS, ids=[f"{k}-{s}" if s != "-" else k for k, s in KERNELS])
def test_mill_kernel(benchmark, kinematics, stalled_state, threads, name, scheme, n_threads):
    run = kernel(kinematics, stalled_state, name, scheme)
    threads(n_threads)
    step = itertools.count(2 * 10**6)  # draws keyed past the run's own steps
    run(next(step))  # compile this thread count's path
    benchmark.pedantic(lambda: run(next(step)), rounds=4 if scheme == "paper" else 20, warmup_rounds=1)
    cells = stalled_state.sizes.size
    benchmark.extra_info["cells"] = int(cells)
    per_second(benchmark, cells, "cell_steps_per_s")


@pytest.mark.parametrize("swap_M", [100, 1000])
def test_swap_pass(benchmark, kinematics, threads, swap_M):
    from hetmill.model.config import MillConfig
    from hetmill.model.mechanisms.swaps import SwapTransport
    from hetmill.model.solver import MillSolver, run_mill

    threads(1)  # one thread: the pass's own cost, which a shared machine disturbs least
    state = run_mill(kinematics, MillConfig(M=swap_M, revolutions=0.25, output_revolutions=(0.0, 0.25)),
                     progress=False).state
    solver = MillSolver(kinematics, MillConfig(M=swap_M))
    transport = next(m for m in solver.mechanisms if isinstance(m, SwapTransport))
    history = solver.new_history(state)

    def one_pass():
        state.advect()
        # the swap mechanism's step (one pass): the unit of work between advection steps
        transport.advance(state, history)

    benchmark.pedantic(one_pass, rounds=20 if swap_M <= 100 else 4, warmup_rounds=1)
    benchmark.extra_info.update(cells=int(state.sizes.size), swaps=int(history.swaps.sum()))
    per_second(benchmark, state.sizes.size, "cell_steps_per_s")
