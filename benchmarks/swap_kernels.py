"""Throughput of the swap schemes, and run time against L1 error of the validation runs.

    python benchmarks/swap_kernels.py kernels [repeats]     # cell-steps/s, 1 and 2 threads
    python benchmarks/swap_kernels.py pareto TABLE.csv      # run time vs L1 (from the validation table)

`kernels` times `advance` on the 100 × 100 validation lattice at M = 100 for
both schemes and both mechanisms, from the validation scenes' own initial
states (after a warm-up that compiles the kernels), interleaving the
configurations and taking the median of the repeats because the machine is
shared. Writes benchmarks/swap_kernels.csv. `pareto` plots wall time against
L1 error over M for every scheme/lattice/mechanism of a validation summary
table (the Snakemake target results/validation/<name>_errors.csv) and
writes benchmarks/validation_pareto.png plus a copy of the table.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
from hetmill.mechanisms.swaps import make_scheme  # noqa: E402
from hetmill.validation import ValidationConfig, build_lattice, initial_sizes, swap_inputs  # noqa: E402

STEPS = 40


def time_steps(mechanism: str, scheme_name: str, threads: int, M: int = 100) -> float:
    numba.set_num_threads(threads)
    config = ValidationConfig(mechanism=mechanism, scheme=scheme_name, M=M)
    graph = build_lattice(config)
    sizes = initial_sizes(config, graph)
    inputs = swap_inputs(config, graph)
    scheme = make_scheme(scheme_name, graph, 1, M, (0.5e-3, 1e-3), n_species=2)
    dt = scheme.stable_dt(sizes, inputs) if scheme_name == "paper" else scheme.stable_dt(sizes, inputs, 1.0)
    carried = np.zeros((0,) + sizes.shape)
    scheme.advance(sizes, carried, dt, inputs, 0)  # compile
    start = time.perf_counter()
    for step in range(1, STEPS + 1):
        scheme.advance(sizes, carried, dt, inputs, step)
    return STEPS * sizes.size / (time.perf_counter() - start)


def kernels(repeats: int = 3):
    rows = []
    configurations = [(m, s, t) for m in ("segregation", "mixing") for s in ("pair", "paper") for t in (1, 2)]
    for _ in range(repeats):
        for mechanism, scheme, threads in configurations:
            rows.append(dict(mechanism=mechanism, scheme=scheme, threads=threads,
                             cell_steps_per_s=time_steps(mechanism, scheme, threads)))
    table = (pd.DataFrame(rows).groupby(["mechanism", "scheme", "threads"])["cell_steps_per_s"]
             .agg(median="median", min="min", max="max", repeats="count").reset_index())
    table.to_csv(HERE / "swap_kernels.csv", index=False, float_format="%.4g")
    print(table.to_string(index=False))


def pareto(table_csv: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = pd.read_csv(table_csv)
    table.to_csv(HERE / "validation_errors.csv", index=False, float_format="%.5g")
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for ax, mechanism in zip(axes, ("segregation", "mixing")):
        part = table[table["mechanism"] == mechanism]
        for (lattice, scheme), group in part.groupby(["lattice", "scheme"]):
            group = group.groupby("M")[["wall_time_s", "l1_error_mm"]].median().reset_index()
            ax.plot(group["wall_time_s"], group["l1_error_mm"], marker="o", label=f"{lattice}, {scheme}")
            for _, row in group.iterrows():
                ax.annotate(f"M={int(row['M'])}", (row["wall_time_s"], row["l1_error_mm"]), fontsize=6)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time (s, 2 threads, shared machine)")
        ax.set_ylabel("L1 error of mean size (mm)")
        ax.set_title(mechanism)
        ax.legend(fontsize=7)
    fig.savefig(HERE / "validation_pareto.png", dpi=110)
    print(f"wrote {HERE / 'validation_pareto.png'}")


if __name__ == "__main__":
    verb = sys.argv[1] if len(sys.argv) > 1 else "kernels"
    if verb == "kernels":
        kernels(int(sys.argv[2]) if len(sys.argv) > 2 else 3)
    elif verb == "pareto":
        pareto(sys.argv[2])
    else:
        raise SystemExit(__doc__)
