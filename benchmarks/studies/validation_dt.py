"""Validation lattice: run time against L1 error over Δt (the swap probability bound p_max).

    python -m benchmarks.studies validation_dt [--M 100]

Segregation on the 100 × 100 structured lattice (the scene of benchmarks/results/validation_errors.csv,
which varies M at p_max = 1/4), pair and paper schemes, seed 1, p_max = 1/2 … 1/20: Δt is
p_max over the largest rate, so halving p_max halves Δt. CPU s (all threads) and wall s;
the load average beside. Writes benchmarks/results/validation_dt.csv and validation_dt.png.
"""
from __future__ import annotations

import argparse

import pandas as pd

from benchmarks.common import OUT, cpu_and_wall, load_average, pyplot
from hetmill.scenes.validation.run import ValidationConfig, run_validation

P_MAX = {"pair": (0.5, 0.25, 0.1, 0.05), "paper": (0.5, 0.25, 0.1)}


def main(argv=None):
    plt = pyplot()
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--M", type=int, default=100)
    args = parser.parse_args(argv)
    run_validation(ValidationConfig(M=2, cells_per_side=10), progress=False)  # compile
    rows = []
    for scheme, values in P_MAX.items():
        for p_max in values:
            load = load_average()
            result, cpu, wall = cpu_and_wall(run_validation, ValidationConfig(scheme=scheme, M=args.M, p_max=p_max),
                                             progress=False)
            rows.append({"mechanism": "segregation", "lattice": "structured", "scheme": scheme, "M": args.M,
                         "p_max": p_max, "dt_s": result.dt_s, "n_steps": result.n_steps,
                         "max_substeps": result.max_substeps, "l1_error_mm": result.l1_error_mm,
                         "cpu_s": cpu, "wall_s": wall, "load_average": load})
            print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    table.to_csv(OUT / "validation_dt.csv", index=False, float_format="%.5g")
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for scheme, group in table.groupby("scheme"):
        ax.plot(group["cpu_s"], group["l1_error_mm"], marker="o", label=scheme)
        for row in group.itertuples():
            ax.annotate(f"p_max={row.p_max:g}", (row.cpu_s, row.l1_error_mm), fontsize=7)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("CPU s (all threads)")
    ax.set_ylabel("L1 error of mean size (mm)")
    ax.set_title(f"segregation, 100 × 100 lattice, M = {args.M}: error against Δt")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "validation_dt.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
