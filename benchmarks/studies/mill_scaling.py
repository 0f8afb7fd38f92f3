"""How the AG mill's run time grows with M and with the number of material points.

    python -m benchmarks.studies mill_scaling      # after the study mill_pareto

Fits t ∝ x^a by least squares in log–log to the runs of benchmarks/results/mill_pareto.csv (CPU s
of all threads, the steadier clock on a shared machine):
- M (20 streamlines, 200 steps/rev): CPU s per revolution against M;
- points at fixed Δt (streamlines 10/20/40, 200 steps/rev): per revolution against N;
- points with Δt (steps/rev 100…800 at 20 streamlines: N ∝ steps/rev): per step against N,
  and per revolution against N (one more factor N from the number of steps).
Writes benchmarks/results/mill_scaling.csv (exponents) and mill_scaling.png.
"""
from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from benchmarks.common import OUT, pyplot

FITS = [  # (series, x column, per, label)
    ("M", "M", "revolution", "CPU s / rev against M"),
    ("n_streamlines", "n_points", "revolution", "CPU s / rev against N (fixed Δt)"),
    ("steps_per_revolution", "n_points", "step", "CPU s / step against N (N ∝ steps/rev)"),
    ("steps_per_revolution", "n_points", "revolution", "CPU s / rev against N (N ∝ steps/rev)"),
]


def main(argv=None):
    plt = pyplot()
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--table", default=str(OUT / "mill_pareto.csv"), help="the runs to fit")
    args = parser.parse_args(argv)
    table = pd.read_csv(args.table)
    table["cpu_s_per_revolution"] = table["cpu_s"] / table["revolutions"]
    table["cpu_s_per_step"] = table["cpu_s"] / table["n_steps"]
    rows = []
    fig, axes = plt.subplots(1, len(FITS), figsize=(4 * len(FITS), 3.8), constrained_layout=True)
    for ax, (series, x_column, per, label) in zip(axes, FITS):
        part = table[table["series"] == series].sort_values(x_column)
        x, y = part[x_column].to_numpy(float), part[f"cpu_s_per_{per}"].to_numpy(float)
        exponent, log_prefactor = np.polyfit(np.log(x), np.log(y), 1)
        rows.append({"series": series, "x": x_column, "time": f"cpu_s_per_{per}", "exponent": exponent,
                     "prefactor": np.exp(log_prefactor), "x_min": x.min(), "x_max": x.max(), "runs": len(x)})
        ax.loglog(x, y, "o", label="measured")
        ax.loglog(x, np.exp(log_prefactor) * x ** exponent, "-", label=f"fit, exponent {exponent:.2f}")
        ax.set_xlabel(x_column)
        ax.set_ylabel(f"CPU s per {per}")
        ax.set_title(label, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    pd.DataFrame(rows).to_csv(OUT / "mill_scaling.csv", index=False, float_format="%.4g")
    print(pd.DataFrame(rows).to_string(index=False))
    fig.savefig(OUT / "mill_scaling.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
