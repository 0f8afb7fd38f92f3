"""Batch against continuous in their common limit (docs/engineering.md): a size-blind grate
(`ag_continuous_600_open`) against the batch run sampled every revolution (`ag_batch_M10_long`),
averaged over the exponential RTD of the well-mixed section, F(s) = ∫ E(t) F_b(s, t) dt.

    python -m benchmarks.studies batch_continuous_limit RESULTS/mill/ag_batch_M10_long-<hash> \\
        RESULTS/mill/ag_continuous_600_open-<hash> [--out CSV]

Both runs come from `snakemake paper`. Writes benchmarks/results/batch_continuous_limit.csv.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.common import OUT


def size_at(grid_mm, finer, q):
    return float(np.interp(q, finer, grid_mm))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("batch_dir", help="results/mill/ag_batch_M10_long-<hash>")
    parser.add_argument("continuous_dir", help="results/mill/ag_continuous_600_open-<hash>")
    parser.add_argument("--out", type=Path, default=OUT / "batch_continuous_limit.csv")
    args = parser.parse_args(argv)
    batch_dir, continuous_dir, out_csv = args.batch_dir, args.continuous_dir, args.out
    batch = pd.read_csv(Path(batch_dir) / "psd.csv")
    grid = batch["size_mm"].to_numpy()
    revs = np.array([float(c[10:]) for c in batch if c.startswith("finer_rev_")])
    curves = np.array([batch[f"finer_rev_{r:g}"] for r in revs])
    summary = json.loads((Path(continuous_dir) / "summary.json").read_text())
    cont = summary["engineering"]["continuous"]
    speed_rpm = json.loads((Path(continuous_dir) / "run.json").read_text())["mill"]["speed_rpm"]
    tau_rev = cont["residence_time_expected_s"] * speed_rpm / 60.0
    # E(t) = e^(-t/τ)/τ over the sampled revolutions: each snapshot takes the RTD mass of the
    # interval around it; the tail beyond the last goes to the last
    edges = np.concatenate([[0.0], 0.5 * (revs[1:] + revs[:-1]), [np.inf]])
    weights = np.exp(-edges[:-1] / tau_rev) - np.exp(-edges[1:] / tau_rev)
    averaged = weights @ curves
    product = pd.read_csv(Path(continuous_dir) / "rtd.csv")["size_mm"].to_numpy()
    continuous = np.searchsorted(np.sort(product), grid, side="right") / product.size
    at_tau = np.array([np.interp(tau_rev, revs, curves[:, k]) for k in range(grid.size)])
    rows = []
    for name, finer in (("batch at t = tau", at_tau), ("batch averaged over E(t)", averaged),
                        ("continuous, size-blind grate: product", continuous)):
        rows.append({"distribution": name, "p80_mm": size_at(grid, finer, 0.8), "p50_mm": size_at(grid, finer, 0.5),
                     "max_abs_cdf_difference_to_continuous": float(np.abs(finer - continuous).max())})
    table = pd.DataFrame(rows)
    table.to_csv(out_csv, index=False, float_format="%.4g")
    print(f"tau = {tau_rev:.2f} rev; mean age / tau = {cont['residence_time_mean_over_expected']:.3f}, "
          f"steady = {cont['steady']}")
    print(table.to_string(index=False))


if __name__ == "__main__":
    main()
