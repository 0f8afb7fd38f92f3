"""The coordination law's cushion from a pooled Sauter mean: does it take the M-dependence away?

    python -m benchmarks.studies cushion_pooling run [--kinematics K]
    python -m benchmarks.studies cushion_pooling report

Crush + mix is the one mechanism set whose d50 moves with M (docs/mill.md, convergence): the
cushion χ of a cell is set by the Sauter mean of its point's M cells, and mixing redraws those
cells every step, so a cell's quenched strength meets the largest χ of many noisy estimates.
This study replaces that estimate by one pooled over more cells, in a mechanism of its own (a
`KineticCrushing` whose cushion takes a pooled size, registered in the crushing law's place for
the study's runs: the one-file way of hetmill.model.mechanisms.base):
  point      the point's own M cells (the law as defined; the same bits as the plain law);
  time w     an exponential average over the row's steps, weight w per step (1/s of its cells);
  graph k    the mean 1/s of the point and its graph neighbours, smoothed k times (k hops);
  ring k     the mean 1/s of the 2k + 1 slots of the point's streamline centred on it.
Each run (AG mill, 13 revolutions, batch, 4 swap passes, seed 1, 200 steps per revolution, the
coordination law) appends a row to benchmarks/results/cushion_pooling.csv (skipped when there);
`report` draws d50 against M per pool and mechanism set (cushion_pooling.png).
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import pandas as pd

from benchmarks.common import KINEMATICS_HELP, OUT, ag_kinematics, load_kinematics, pyplot
from hetmill.model import solver
from hetmill.model.mechanisms.crushing import KineticCrushing

TABLE = OUT / "cushion_pooling.csv"
PLOT = OUT / "cushion_pooling.png"
KEY = ["mechanisms", "pool", "pool_parameter", "M"]
# (mechanism sets, pool, its parameter, M values), run in this order
PLAN = [
    (["crush+mix"], "point", 0, [10, 100]),
    (["crush+mix"], "time", 0.1, [10]),
    (["crush+mix"], "time", 0.01, [10]),
    (["crush+mix"], "graph", 1, [10]),
    (["crush+mix"], "graph", 3, [10, 100]),
    (["crush+mix"], "graph", 10, [10, 100]),
    (["crush+mix"], "ring", 5, [10, 100]),
    (["crush+seg"], "point", 0, [10, 100]),
    (["crush+seg"], "graph", 10, [100]),
    (["crush+seg"], "ring", 5, [10, 100]),
    (["crush+mix", "crush+seg"], "ring", 2, [10, 100]),
]


class PooledCushionCrushing(KineticCrushing):
    """The crushing mechanism with each slot's cushion taken from a pooled Sauter mean (the
    module docstring's pools); `pool` and `parameter` are set on the class for a run."""

    pool, parameter = "point", 0

    @classmethod
    def build(cls, config, kin, graph):
        law = super().build(config, kin, graph)
        if law is not None:
            law._edges, law._ring_start, law._average = graph.edges, None, None
        return law

    def advance(self, state, history) -> None:
        self._point_of_slot, self._slot_of_point = state.point_of_slot(), state.slot_of_point()
        self._ring_start = state.streamline_start
        super().advance(state, history)

    def crush(self, sizes, carried, fluctuating_speed, dt, step, cushion_size=None):
        if self.pool == "point":
            return super().crush(sizes, carried, fluctuating_speed, dt, step)
        return super().crush(sizes, carried, fluctuating_speed, dt, step, 1.0 / self._pooled_inverse(sizes))

    def _pooled_inverse(self, sizes) -> np.ndarray:
        """The pooled mean 1/s by slot (1 over it is the pooled Sauter mean of equal-mass cells)."""
        inverse = np.mean(1.0 / sizes, axis=1)
        if self.pool == "time":
            if self._average is None:
                self._average = inverse.copy()
            else:
                self._average *= 1.0 - self.parameter
                self._average += self.parameter * inverse
            return self._average
        if self.pool == "graph":
            by_point, (i, j), n = inverse[self._slot_of_point], self._edges.T, inverse.shape[0]
            neighbours = 1.0 + np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
            for _ in range(int(self.parameter)):
                by_point = (by_point + np.bincount(i, weights=by_point[j], minlength=n)
                            + np.bincount(j, weights=by_point[i], minlength=n)) / neighbours
            return by_point[self._point_of_slot]
        pooled = np.empty_like(inverse)  # ring: slots of a ring sit at consecutive points of its streamline
        for start, stop in zip(self._ring_start[:-1], self._ring_start[1:]):
            half = min(int(self.parameter), (stop - start - 1) // 2)
            total = np.zeros(stop - start)
            for shift in range(-half, half + 1):
                total += np.roll(inverse[start:stop], shift)
            pooled[start:stop] = total / (2 * half + 1)
        return pooled


def one_run(kin, mechanisms: str, pool: str, parameter: float, M: int) -> dict:
    from benchmarks.studies import mill_convergence

    PooledCushionCrushing.pool, PooledCushionCrushing.parameter = pool, parameter
    registered = list(solver.MECHANISMS)
    solver.MECHANISMS[:] = [PooledCushionCrushing if m is KineticCrushing else m for m in registered]
    try:
        row = mill_convergence.one_run(kin, {"mechanisms": mechanisms, "M": M, "swap_passes": 4,
                                             "steps_per_revolution": 200, "seed": 1})
    finally:
        solver.MECHANISMS[:] = registered
    return {"mechanisms": mechanisms, "pool": pool, "pool_parameter": parameter, **row}


def run(args) -> None:
    kin = load_kinematics(ag_kinematics(args.kinematics))
    done = pd.read_csv(TABLE) if TABLE.exists() else pd.DataFrame(columns=KEY)
    seen = {tuple(map(str, row)) for row in done[KEY].itertuples(index=False)}
    for sets, pool, parameter, Ms in PLAN:
        for M in Ms:
            for mechanisms in sets:
                key = tuple(map(str, (mechanisms, pool, float(parameter), M)))
                if key in seen:
                    continue
                row = one_run(kin, mechanisms, pool, float(parameter), M)
                print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
                table = pd.concat([pd.read_csv(TABLE), pd.DataFrame([row])], ignore_index=True) if TABLE.exists() \
                    else pd.DataFrame([row])
                table.to_csv(TABLE, index=False)
                seen.add(key)


def report(_args) -> None:
    table = pd.read_csv(TABLE)
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    pools = list(table.groupby(["pool", "pool_parameter"]).groups)
    colours = {pool: "k" if pool[0] == "point" else f"C{n}" for n, pool in enumerate(pools)}  # one colour a pool
    for ax, mechanisms in zip(axes, ["crush+mix", "crush+seg"]):
        part = table[table.mechanisms == mechanisms]
        for (pool, parameter), runs in part.groupby(["pool", "pool_parameter"]):
            runs = runs.sort_values("M")
            ax.semilogx(runs.M, runs.d50_mm, "o-", color=colours[pool, parameter],
                        label="the point's own cells (the law)" if pool == "point" else f"{pool} {parameter:g}")
        ax.set_xlabel("M (cells per point)")
        ax.set_ylabel("d50 after 13 revolutions (mm)")
        ax.set_title(f"{mechanisms}, 4 passes, seed 1: cushion's Sauter mean pooled", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(PLOT, dpi=130)
    plt.close(fig)
    print(table[KEY + ["d50_mm", "inner_quarter_d50_mm", "outer_quarter_d50_mm", "cpu_s"]].round(3).to_string())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run_parser = sub.add_parser("run", help="run the plan's runs not yet in the table")
    run_parser.add_argument("--kinematics", help=KINEMATICS_HELP)
    sub.add_parser("report", help="plot and print the table")
    args = parser.parse_args(argv)
    (run if args.command == "run" else report)(args)
