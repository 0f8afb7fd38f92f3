"""Per-rule times of one pipeline run, from the files of Snakemake's `benchmark:` directive.

    python -m benchmarks.studies pipeline_stages [RESULTS_DIR] [--out CSV]   # benchmarks/results/pipeline_stages.csv

Every rule writes <results>/benchmarks/<stage>/<job>.tsv (columns s, cpu_time, max_rss,
mean_load, ...). The table has one row per job (rule, job, wall_s, cpu_s, max_rss_mb,
mean_load_pct) sorted by wall time, then one `total` row per rule and a `total` of all
jobs (the sum of job times: jobs on the two cores overlap, so it exceeds the run's wall
time). Rules run under `snakemake --cache` keep no benchmark (docs/pipeline.md).
"""
from __future__ import annotations

import argparse
import csv
import re
from pathlib import Path

from benchmarks.common import OUT

# benchmark folder -> rule; the folder holds one file per job
RULE_OF_FOLDER = {"dem": "dem_run", "fields": "coarse_grain", "mill": "mill_run", "validation": "validation_run",
                  "lab_drums": "lab_drum_run", "numba": "numba_cache"}
LAB_DRUM_RULES = {"summary": "lab_drum_summary", "sweep": "lab_drum_sweep", "calibration": "lab_drum_calibration"}
KINEMATICS_OF_DEM = re.compile(r"^[A-Za-z0-9_]+-[0-9a-f]{8}-[0-9a-f]{8}-[0-9a-f]{8}$")


def rule_of(stage: str, job: str) -> str:
    """The rule a benchmark file belongs to, from its folder and file name."""
    if stage == "kinematics":
        return "kinematics_fields" if KINEMATICS_OF_DEM.match(job) else "kinematics_drum"
    if stage == "validation" and job.endswith("_summary"):
        return "validation_summary"
    if stage == "lab_drums" and job.split("_", 1)[0] in LAB_DRUM_RULES:
        return LAB_DRUM_RULES[job.split("_", 1)[0]]
    if stage == "dem" and "." in job:  # <run>.prepare / .run / .snapshot: the DEM as three rules
        return f"dem_{job.rsplit('.', 1)[1]}"
    return RULE_OF_FOLDER.get(stage, stage)


def read_benchmark(path: Path) -> dict:
    with path.open() as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    if not rows:
        raise ValueError(f"{path}: no benchmark row")
    row = rows[-1]  # a repeated benchmark keeps one row per repeat; the last is the latest

    def number(key):
        value = row.get(key, "NA")
        return float(value) if value not in ("NA", "", "-") else float("nan")

    return {"wall_s": number("s"), "cpu_s": number("cpu_time"), "max_rss_mb": number("max_rss"),
            "mean_load_pct": number("mean_load")}


def stage_table(results: Path) -> list[dict]:
    root = Path(results) / "benchmarks"
    files = sorted(root.rglob("*.tsv"))
    if not files:
        raise ValueError(f"no benchmark files under {root}")
    rows = []
    for path in files:
        stage = path.relative_to(root).parts[0]
        rows.append({"rule": rule_of(stage, path.stem), "job": path.stem, **read_benchmark(path)})
    rows.sort(key=lambda row: -row["wall_s"])
    totals = {}
    for row in rows:
        total = totals.setdefault(row["rule"], {"rule": row["rule"], "job": "total", "wall_s": 0.0, "cpu_s": 0.0,
                                                 "max_rss_mb": 0.0, "mean_load_pct": float("nan"), "jobs": 0})
        total["wall_s"] += row["wall_s"]
        total["cpu_s"] += row["cpu_s"]
        total["max_rss_mb"] = max(total["max_rss_mb"], row["max_rss_mb"])
        total["jobs"] += 1
    for row in rows:
        row["jobs"] = 1
    everything = {"rule": "all rules", "job": "total", "wall_s": sum(r["wall_s"] for r in rows),
                  "cpu_s": sum(r["cpu_s"] for r in rows), "max_rss_mb": max(r["max_rss_mb"] for r in rows),
                  "mean_load_pct": float("nan"), "jobs": len(rows)}
    return rows + sorted(totals.values(), key=lambda row: -row["wall_s"]) + [everything]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", nargs="?", default="results", help="results_dir of the run")
    parser.add_argument("--out", default=str(OUT / "pipeline_stages.csv"))
    args = parser.parse_args(argv)
    rows = stage_table(Path(args.results))
    columns = ["rule", "job", "jobs", "wall_s", "cpu_s", "max_rss_mb", "mean_load_pct"]
    with open(args.out, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({key: (f"{row[key]:.1f}" if isinstance(row[key], float) else row[key]) for key in columns})
    for row in rows:
        if row["job"] == "total":
            print(f"{row['rule']:<20} {row['jobs']:>3} jobs  {row['wall_s']:8.1f} s wall  {row['cpu_s']:8.1f} s CPU")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
