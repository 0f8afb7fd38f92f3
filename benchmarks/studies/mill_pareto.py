"""AG mill: run time against error over M, steps per revolution and streamlines.

    python -m benchmarks.studies mill_pareto [--revolutions 2] [--fields FIELDS.npz] [--kinematics KIN.npz]

All three mechanisms, pair scheme, seed 1, REDUCED to `--revolutions` (2) revolutions
(crushing stalls after the first; the full 13 are in mill_timing / mill_study). Three
series, each measured against its own finest affordable setting:
- M = 10, 30, 100, 300, 1000 (20 streamlines, 200 steps/rev; reference M = 1000);
- steps per revolution 100, 200, 400, 800 (M = 100, 20 streamlines; reference 800);
- streamlines 10, 20, 40 (M = 100, 200 steps/rev; reference 40).
The kinematics of other steps/rev and streamline counts come from the AG mill's
fields.npz through hetmill.kinematics.run_kinematics (the kinematics stage's own
function). Errors: |d50 − d50_ref|/d50_ref and the largest CDF difference of the
whole-mill PSD (Kolmogorov distance) after the last revolution. Times: CPU s of all
threads and wall s of the loop, Numba's default thread count; the load average beside.
Writes benchmarks/results/mill_pareto.csv and mill_pareto.png; the study mill_scaling fits
the growth of the time with M and with the number of points from the same table.
"""
from __future__ import annotations

import argparse
import json

import numba
import numpy as np
import pandas as pd

from benchmarks.common import OUT, ag_file, cpu_and_wall, load_average, pyplot
from hetmill.common.fields import load_fields
from hetmill.kinematics import KinematicsResult, run_kinematics
from hetmill.model.config import MillConfig
from hetmill.model.screening import cdf, d50
from hetmill.model.solver import run_mill
from hetmill.scenes.mill.output import SIZE_GRID_M

TABLE = OUT / "mill_pareto.csv"
SERIES = {  # name: (values, reference, (M, n_streamlines, steps_per_revolution) of a value)
    "M": ([10, 30, 100, 300, 1000], 1000, lambda v: (v, 20, 200)),
    "steps_per_revolution": ([100, 200, 400, 800], 800, lambda v: (100, 20, v)),
    "n_streamlines": ([10, 20, 40], 40, lambda v: (100, v, 200)),
}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--revolutions", type=float, default=2.0)
    parser.add_argument("--fields")
    parser.add_argument("--kinematics", help="the default (20 streamlines, 200 steps/rev) kinematics.npz")
    args = parser.parse_args(argv)
    fields = load_fields(ag_file("fields", "fields.npz", args.fields))
    kinematics = {(20, 200): KinematicsResult.load(ag_file("kinematics", "kinematics.npz", args.kinematics))}
    run_mill(kinematics[(20, 200)], MillConfig(M=10, revolutions=0.05, output_revolutions=(0,)), progress=False)
    rows, finals = [], {}
    for series, (values, _, setting) in SERIES.items():
        for value in values:
            M, n_streamlines, steps = setting(value)
            if (n_streamlines, steps) not in kinematics:
                kinematics[(n_streamlines, steps)] = run_kinematics(fields, n_streamlines, steps)
            kin = kinematics[(n_streamlines, steps)]
            config = MillConfig(M=M, revolutions=args.revolutions, output_revolutions=(0, args.revolutions),
                                n_tracers=12)
            load = load_average()
            result, cpu, wall = cpu_and_wall(run_mill, kin, config, progress=False)
            final = result.history.output_sizes[-1]
            finals[(series, value)] = final
            rows.append({"series": series, "value": value, "M": M, "n_streamlines": n_streamlines,
                         "steps_per_revolution": steps, "n_points": final.shape[0], "n_steps": result.n_steps,
                         "revolutions": args.revolutions, "threads": numba.get_num_threads(),
                         "cpu_s": cpu, "wall_s": wall, "load_average": load, "d50_mm": d50(final) * 1e3,
                         "cdf": json.dumps(np.round(cdf(final, SIZE_GRID_M), 6).tolist())})
            print({k: v for k, v in rows[-1].items() if k != "cdf"}, flush=True)
    table = pd.DataFrame(rows)
    d50_error, psd_error = [], []
    for row in table.itertuples():
        reference = finals[(row.series, SERIES[row.series][1])]
        d50_error.append(abs(row.d50_mm / (d50(reference) * 1e3) - 1))
        psd_error.append(float(np.max(np.abs(np.array(json.loads(row.cdf)) - cdf(reference, SIZE_GRID_M)))))
    table.insert(table.columns.get_loc("d50_mm") + 1, "d50_relative_error", d50_error)
    table.insert(table.columns.get_loc("d50_mm") + 2, "psd_max_cdf_difference", psd_error)
    table.to_csv(TABLE, index=False, float_format="%.6g")
    plot(table)


def plot(table: pd.DataFrame):
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for ax, error, label in zip(axes, ("d50_relative_error", "psd_max_cdf_difference"),
                                ("|d50 − d50_ref| / d50_ref", "max |CDF − CDF_ref| (whole-mill PSD)")):
        for series, group in table.groupby("series", sort=False):
            reference = SERIES[series][1]
            shown = group[group["value"] != reference]
            ax.plot(shown["cpu_s"], shown[error], marker="o", label=f"{series} (ref. {reference})")
            for row in shown.itertuples():
                ax.annotate(f"{row.value}", (row.cpu_s, getattr(row, error)), fontsize=7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"CPU s for {table['revolutions'].iloc[0]:g} revolutions (all threads)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("AG mill, all three mechanisms: run time against error (each series against its finest setting)")
    fig.savefig(OUT / "mill_pareto.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
