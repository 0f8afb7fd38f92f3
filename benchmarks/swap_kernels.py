"""Throughput of the swap schemes, and run time against L1 error of the validation runs.

    python benchmarks/swap_kernels.py kernels [repeats]     # cell-steps/s, 1 and 2 threads
    python benchmarks/swap_kernels.py pareto TABLE.csv      # run time vs L1 (from the validation table)
    python benchmarks/swap_kernels.py before-after REV [repeats]  # CPU per step: commit REV vs this tree

`before-after` checks REV out in a temporary git worktree and times
`advance` there and here in alternating single-thread subprocesses (CPU
time, which a shared machine disturbs less than wall time), at M = 100 and
1000 on the structured lattice, and writes benchmarks/swap_kernels_before_after.csv.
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

from hetmill.model.mechanisms.swaps import make_scheme
from hetmill.scenes.validation.run import ValidationConfig, build_lattice, initial_sizes, swap_inputs

HERE = Path(__file__).resolve().parent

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


# Run in the tree being measured (its own hetmill): CPU seconds per step, one thread.
_CPU_PER_STEP = """
import json, sys, time
import numba, numpy as np
numba.set_num_threads(1)
from hetmill.model.mechanisms.swaps import make_scheme
from hetmill.scenes.validation.run import ValidationConfig, build_lattice, initial_sizes, swap_inputs
mechanism, scheme_name, M, steps = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
config = ValidationConfig(mechanism=mechanism, scheme=scheme_name, M=M)
graph = build_lattice(config)
sizes = initial_sizes(config, graph)
inputs = swap_inputs(config, graph)
scheme = make_scheme(scheme_name, graph, 1, M, (0.5e-3, 1e-3), n_species=2, p_max=config.p_max)
dt = scheme.stable_dt(sizes, inputs)
carried = np.zeros((0,) + sizes.shape)
scheme.advance(sizes, carried, dt, inputs, 0)
cpu = time.process_time()
for step in range(1, steps + 1):
    scheme.advance(sizes, carried, dt, inputs, step)
print(json.dumps({"cpu_s_per_step": (time.process_time() - cpu) / steps}))
"""


def before_after(revision: str, repeats: int = 3):
    import json
    import os
    import subprocess

    repo = HERE.parent
    before = Path("/tmp") / f"hetmill-before-{revision}"
    if not before.exists():
        subprocess.run(["git", "-C", str(repo), "worktree", "add", "--detach", str(before), revision], check=True)
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    rows = []
    cases = [(m, s, M) for M in (100, 1000) for m in ("segregation", "mixing") for s in ("pair", "paper")]
    for _ in range(repeats):
        for mechanism, scheme, M in cases:
            steps = 10 if M == 1000 else 40
            for tree, label in ((before, f"before ({revision})"), (repo, "after")):
                out = subprocess.run([sys.executable, "-c", _CPU_PER_STEP, mechanism, scheme, str(M), str(steps)],
                                     cwd=tree, env=env | {"PYTHONPATH": str(tree)}, check=True,
                                     capture_output=True, text=True).stdout
                rows.append(dict(mechanism=mechanism, scheme=scheme, M=M, code=label,
                                 cpu_s_per_step=json.loads(out.strip().splitlines()[-1])["cpu_s_per_step"]))
    table = (pd.DataFrame(rows).groupby(["mechanism", "scheme", "M", "code"])["cpu_s_per_step"]
             .agg(median="median", min="min", max="max", repeats="count").reset_index())
    wide = table.pivot_table(index=["mechanism", "scheme", "M"], columns="code", values="median")
    wide["speed_up"] = wide[f"before ({revision})"] / wide["after"]
    table.to_csv(HERE / "swap_kernels_before_after.csv", index=False, float_format="%.4g")
    print(wide.to_string(float_format=lambda v: f"{v:.4g}"))


def pareto(table_csv: str):
    from hetmill.common.plotting import plt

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
        ax.set_xlabel("wall time (s, one thread, machine shared at load 8-14)")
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
    elif verb == "before-after":
        before_after(sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 3)
    else:
        raise SystemExit(__doc__)
