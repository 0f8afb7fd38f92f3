"""How a continuous run approaches its steady state, read from its checkpoint (while it runs, or
after it was interrupted).

    python -m benchmarks.studies continuous_approach RUN_FOLDER [RUN_FOLDER ...] [--feed-top-mm 250] [--every 50]

A continuous run checks its hold-up at every revolution (% passing each √2 sieve and the mean
age) and keeps those checks in its checkpoint, with the cells fed and discharged at every step.
From them, every `--every` revolutions and at the last check: the time in residence times τ (τ = hold-up cells / cells
fed per step, the run's own), the hold-up's mean age / τ, the largest change of a sieve's passing
over the last τ and of the mean age over the last τ (/ τ: what the steady criterion tests against
its tolerances), the hold-up's P80 and its share above the largest sieve below the pebble ports'
size (the rocks that cannot leave), and the pebbles' share of the discharge over the last τ. Rows
go to benchmarks/results/continuous_approach.csv (replacing the run's earlier rows), and
continuous_approach.png draws mean age / τ and hold-up P80 against t / τ. `--feed-top-mm` is the
feed's top size, which sets the sieves (hetmill.model.engineering.sqrt2_sieves_mm).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.common import OUT, pyplot
from hetmill.model.continuous import age_change, sieve_change
from hetmill.model.engineering import sqrt2_sieves_mm

TABLE = OUT / "continuous_approach.csv"
PLOT = OUT / "continuous_approach.png"


def passing_size_mm(passing: np.ndarray, sieves_mm: np.ndarray, fraction: float) -> float:
    """The size (mm) the hold-up passes `fraction` of, log-linear between the sieves."""
    order = np.argsort(sieves_mm)
    return float(np.exp(np.interp(fraction, passing[order], np.log(sieves_mm[order]))))


def approach(folder: Path, sieves_mm: np.ndarray, every: int, port_mm: float) -> pd.DataFrame:
    with np.load(folder / "checkpoint.npz") as data:
        step = int(data["step"])
        cells = data["sizes"].size
        fed = data["continuous_fed"][:step + 1]
        discharged = data["continuous_discharged"][:step + 1]
        pebbles = data["continuous_pebbles"][:step + 1]
        checks = data["continuous_check_steps"]
        passing = data["continuous_holdup_passing"]
        age_steps = data["continuous_holdup_age_steps"]
    tau_steps = cells / (fed[1:].sum() / step)
    steps_per_revolution = float(np.median(np.diff(checks)))
    lag = max(1, int(round(tau_steps / steps_per_revolution)))  # checks in one τ
    coarse = sieves_mm[sieves_mm < port_mm].max()
    rows = []
    for k in sorted(set(range(lag, checks.size, every)) | {checks.size - 1}):  # and the last check
        n = checks[k]
        window = slice(max(1, n - int(tau_steps)), n + 1)
        rows.append({"run": folder.name, "revolution": n / steps_per_revolution, "t_over_tau": n / tau_steps,
                     "tau_revolutions": tau_steps / steps_per_revolution,
                     "mean_age_over_tau": age_steps[k] / tau_steps,
                     # none before one τ of checks (the run's last check may come earlier)
                     "largest_sieve_change_over_tau": sieve_change(passing, k, lag) if k >= lag else np.nan,
                     "mean_age_change_over_tau": age_change(age_steps, k, lag, tau_steps) if k >= lag else np.nan,
                     "holdup_p80_mm": passing_size_mm(passing[k], sieves_mm, 0.8),
                     f"holdup_above_{coarse:.4g}_mm": 1.0 - float(passing[k][np.argmin(np.abs(sieves_mm - coarse))]),
                     "pebble_share_of_discharge": pebbles[window].sum() / max(1, discharged[window].sum())})
    return pd.DataFrame(rows)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="+", type=Path, help="continuous runs' output folders (with checkpoint.npz)")
    parser.add_argument("--feed-top-mm", type=float, default=250.0, help="the feed's top size (mm; sets the sieves)")
    parser.add_argument("--pebble-port-mm", type=float, default=100.0, help="the pebble ports' size (mm)")
    parser.add_argument("--every", type=int, default=50, help="a row every this many revolutions")
    args = parser.parse_args(argv)
    sieves_mm = sqrt2_sieves_mm(args.feed_top_mm)
    new = pd.concat([approach(f, sieves_mm, args.every, args.pebble_port_mm) for f in args.folders], ignore_index=True)
    table = new
    if TABLE.exists():
        old = pd.read_csv(TABLE)
        table = pd.concat([old[~old.run.isin(new.run)], new], ignore_index=True)
    table.to_csv(TABLE, index=False, float_format="%.6g")
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for run, part in table.groupby("run"):
        axes[0].plot(part.t_over_tau, part.mean_age_over_tau, "o-", ms=3, label=run)
        axes[1].plot(part.t_over_tau, part.holdup_p80_mm, "o-", ms=3, label=run)
    axes[0].set_ylabel("hold-up mean age / τ (steady: level)")
    axes[1].set_ylabel("hold-up P80 (mm)")
    for ax in axes:
        ax.set_xlabel("time / τ (residence times)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(PLOT, dpi=130)
    plt.close(fig)
    print(new.round(4).to_string())
