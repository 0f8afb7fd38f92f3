"""The heterarchical run against a DEM of the same mill for the same 13 revolutions.

    python -m benchmarks.studies dem_ratio [--dem-summary results/dem/ag_mill-*/dem_summary.json]

The DEM time is an EXTRAPOLATION, not a 13-revolution run: 13 × (steps per revolution) ×
(particles) / (particle-steps per second), with the rate measured two ways — the serial
runs of benchmarks/results/dem_threads.csv (median), and the AG-mill run of dem_summary.json (3 rev
run-up + 2 sampled) per CPU second (the rule's Snakemake benchmark file) and per wall second
(which depends on the load it met). The DEM is the 0.3 m slab of
1332 rocks of 100–200 mm that the kinematics come from; it neither breaks rocks nor holds
fragments. The heterarchical time is that of 13 revolutions of the AG mill, all three
mechanisms, M = 100 (2961 points): benchmarks/results/mill_timing.csv (measured over 13
revolutions before the crushing kernel's speed-up) and benchmarks/results/mill_pareto.csv
(2 revolutions, scaled by 13/2). Writes benchmarks/results/dem_ratio.csv.
"""
from __future__ import annotations

import argparse
import json

import pandas as pd

from benchmarks.common import OUT, RESULTS, ag_file

REVOLUTIONS = 13


def dem_cpu_s(dem_summary) -> float:
    """CPU s of the dem_run rule: results/benchmarks/dem/<run>.run.tsv (Snakemake's benchmark file)."""
    tsv = RESULTS / "benchmarks" / "dem" / f"{dem_summary.parent.name}.run.tsv"
    return float(pd.read_csv(tsv, sep="\t")["cpu_time"].iloc[0])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dem-summary")
    args = parser.parse_args(argv)
    dem_file = ag_file("dem", "dem_summary.json", args.dem_summary)
    dem = json.loads(dem_file.read_text())
    particle_steps = REVOLUTIONS * dem["steps_per_revolution"] * dem["particle_count"]
    serial = pd.read_csv(OUT / "dem_threads.csv")
    run_steps = dem["total_steps"] * dem["particle_count"]
    rates = {"serial, benchmarks/results/dem_threads.csv (median)":
             float(serial[serial["threads"] == 1]["particle_steps_per_s"].median()),
             "this AG-mill DEM run, per CPU s (Snakemake benchmark cpu_time)": run_steps / dem_cpu_s(dem_file),
             "this AG-mill DEM run, wall (dem_summary.json; the load it met)": dem["particle_steps_per_s"]}
    timing = pd.read_csv(OUT / "mill_timing.csv")
    exact = timing[(timing["mode"] == "exact") & (timing["M"] == 100)].iloc[0]
    pareto = pd.read_csv(OUT / "mill_pareto.csv")
    default = pareto[(pareto["series"] == "M") & (pareto["M"] == 100)].iloc[0]
    scale = REVOLUTIONS / default["revolutions"]
    heterarchical = {"mill_timing.csv, 13 rev measured, wall": float(exact["wall_s"]),
                     "mill_timing.csv, 13 rev measured, CPU": float(exact["cpu_s"]),
                     f"mill_pareto.csv, {default['revolutions']:g} rev × {scale:g}, wall": float(default["wall_s"]) * scale,
                     f"mill_pareto.csv, {default['revolutions']:g} rev × {scale:g}, CPU": float(default["cpu_s"]) * scale}
    rows = []
    for rate_label, rate in rates.items():
        dem_s = particle_steps / rate
        for label, seconds in heterarchical.items():
            rows.append({"dem_rate": rate_label, "dem_particle_steps_per_s": rate,
                         "dem_particle_steps_13_rev": particle_steps, "dem_s_13_rev_extrapolated": dem_s,
                         "heterarchical": label, "heterarchical_s_13_rev": seconds, "dem_over_heterarchical": dem_s / seconds})
    table = pd.DataFrame(rows)
    table.to_csv(OUT / "dem_ratio.csv", index=False, float_format="%.4g")
    print(table.to_string(index=False))


if __name__ == "__main__":
    main()
