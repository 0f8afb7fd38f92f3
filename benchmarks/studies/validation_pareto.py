"""Validation lattices: run time against L1 error over M, for every scheme, lattice and mechanism.

    python -m benchmarks.studies validation_pareto results/validation/<name>_errors.csv

TABLE is a validation summary table (the Snakemake target results/validation/<name>_errors.csv;
`paper_errors.csv` for the paper cases). Copies it to benchmarks/results/validation_errors.csv
and plots wall time against the L1 error of the mean size, one line per lattice and scheme,
into benchmarks/results/validation_pareto.png.
"""
from __future__ import annotations

import argparse

import pandas as pd

from benchmarks.common import OUT, pyplot


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("table", help="results/validation/<name>_errors.csv")
    args = parser.parse_args(argv)
    plt = pyplot()
    table = pd.read_csv(args.table)
    table.to_csv(OUT / "validation_errors.csv", index=False, float_format="%.5g")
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
        ax.set_xlabel("wall time (s, one thread)")
        ax.set_ylabel("L1 error of mean size (mm)")
        ax.set_title(mechanism)
        ax.legend(fontsize=7)
    fig.savefig(OUT / "validation_pareto.png", dpi=110)
    plt.close(fig)
    print(f"wrote {OUT / 'validation_pareto.png'}")


if __name__ == "__main__":
    main()
