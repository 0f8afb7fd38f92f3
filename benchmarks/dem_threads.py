"""Serial LIGGGHTS vs `mpirun -np 2` on a short slice of the AG mill (0.5 rev run-up + 0.2 sampled).

    /work/main/.venv/bin/python benchmarks/dem_threads.py [repeats]

Writes benchmarks/dem_threads.csv and benchmarks/dem_threads.png (median of the repeats).
The machine is shared, so repeats are interleaved and the median is what counts.
"""
from __future__ import annotations

import csv
import dataclasses
import sys
import tempfile
from pathlib import Path

from hetmill.common.plotting import plt
import numpy as np

from liggghts_inputs.__main__ import mill_from_config
from liggghts_inputs.prepare import prepare_run_folder
from liggghts_inputs.runner import run_liggghts

HERE = Path(__file__).resolve().parent


def main(repeats: int = 3):
    params = dataclasses.replace(mill_from_config(str(HERE.parent / "config" / "config.yaml"), "ag_mill"),
                                 runup_revolutions=0.5, sampling_revolutions=0.2,
                                 settle_ke_tolerance=100.0, settle_com_tolerance=100.0)
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for repeat in range(repeats):
            for threads in (1, 2):
                folder = prepare_run_folder(params, Path(scratch) / f"np{threads}-{repeat}")
                summary = run_liggghts(folder, params, threads, show_progress=False)
                rows.append({"threads": threads, "repeat": repeat, "particles": summary["particle_count"],
                             "steps": summary["total_steps"], "wall_time_s": summary["wall_time_s"],
                             "particle_steps_per_s": summary["particle_steps_per_s"]})
                print(rows[-1], flush=True)
    with open(HERE / "dem_threads.csv", "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    figure, axes = plt.subplots(figsize=(4.5, 3.2))
    for threads in (1, 2):
        rates = [r["particle_steps_per_s"] / 1e6 for r in rows if r["threads"] == threads]
        axes.scatter([threads] * len(rates), rates, color="0.5", s=12)
        axes.bar(threads, np.median(rates), width=0.5, alpha=0.6, label=f"np {threads}: median {np.median(rates):.2f}")
    axes.set_xticks([1, 2], ["serial", "mpirun -np 2"])
    axes.set_ylabel("million particle-steps / s")
    axes.set_title(f"AG mill slice, {rows[0]['particles']} rocks, {rows[0]['steps']} steps", fontsize=9)
    axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(HERE / "dem_threads.png", dpi=100)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
