"""The AG-mill studies on the DEM kinematics: mechanism comparison (Fig. 15),
M comparison (Fig. 16), seed spread, sub-step check and the rounding of N_k.

    python -m benchmarks.studies mill_study KINEMATICS_NPZ STUDY [STUDY ...]
    STUDY: mechanisms | M | timestep | rounding (rounding also needs FIELDS_NPZ as --fields)

Each study appends rows to benchmarks/results/mill_study.csv (one row per run, the run's
summary.json keys) and redraws benchmarks/results/mill_<study>.png. Timings are single runs on
a shared 2-core machine; the wall column is the time loop only.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.common import OUT, pyplot
from hetmill.common.fields import load_fields
from hetmill.kinematics import KinematicsResult, run_kinematics
from hetmill.model.config import MillConfig
from hetmill.model.screening import cdf
from hetmill.model.solver import run_mill
from hetmill.scenes.mill.output import SIZE_GRID_M, summary

TABLE = OUT / "mill_study.csv"
MECHANISMS = {"crush": (True, False, False), "crush+mix": (True, False, True),
              "crush+seg": (True, True, False), "all three": (True, True, True)}


def one_run(kin, study, label, **options):
    config = MillConfig(output_revolutions=(0, 1, 13), n_tracers=24, **options)
    began, cpu = time.perf_counter(), time.process_time()
    result = run_mill(kin, config, progress=False)
    wall, cpu = time.perf_counter() - began, time.process_time() - cpu
    info = summary(result, wall)
    row = {"study": study, "label": label, **{k: v for k, v in info.items() if not isinstance(v, (dict, list))},
           "cpu_s": cpu, "crushing": config.crushing, "segregation": config.segregation, "mixing": config.mixing,
           "p_max": config.p_max, "d50_mm_every_revolution": json.dumps([round(v, 3) for v in info["d50_mm_every_revolution"]]),
           "ring_lengths": json.dumps(np.asarray(kin.streamline_n_points).tolist()),
           "final_cdf": json.dumps(np.round(cdf(result.history.output_sizes[-1], SIZE_GRID_M), 6).tolist())}
    print(f"{study:10s} {label:22s} M={config.M:5d} seed={config.seed} d50={info['d50_mm']:.2f} mm "
          f"rev1={info['d50_mm_every_revolution'][1]:.2f} outer={info['outer_quarter_d50_mm']:.2f} "
          f"inner={info['inner_quarter_d50_mm']:.2f} wall={wall:.1f}s", flush=True)
    table = pd.DataFrame([row])
    if TABLE.exists():  # rewrite: rows of older versions may lack a column
        table = pd.concat([pd.read_csv(TABLE), table], ignore_index=True)
    table.to_csv(TABLE, index=False)
    return result


def cdf_plot(results: dict, path: Path, title: str, extra: dict | None = None):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for label, result in results.items():
        ax.semilogx(SIZE_GRID_M * 1e3, cdf(result.history.output_sizes[-1], SIZE_GRID_M), label=label)
    for label, finer in (extra or {}).items():
        ax.semilogx(SIZE_GRID_M * 1e3, finer, "--", label=label)
    first = next(iter(results.values()))
    ax.semilogx(SIZE_GRID_M * 1e3, cdf(first.history.output_sizes[0], SIZE_GRID_M), "k:", label="feed")
    ax.set_xlim(0.5, 300)
    ax.set_xlabel("size (mm)")
    ax.set_ylabel("mass fraction finer")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def study_mechanisms(kin, seeds=(1, 2, 3)):
    results = {}
    for seed in seeds:
        for label, (c, s, m) in MECHANISMS.items():
            r = one_run(kin, "mechanisms", label, M=100, seed=seed, crushing=c, segregation=s, mixing=m)
            if seed == seeds[0]:
                results[label] = r
    cdf_plot(results, OUT / "mill_mechanisms.png", "AG mill after 13 rev, M = 100 (Fig. 15)")


def study_M(kin, Ms=(10, 100, 1000), reference_psd=None):
    """reference_psd: psd.csv of an identical run made elsewhere (e.g. the CLI's
    ag_all_three at M = 100), drawn as a further curve instead of running it again."""
    results = {f"M = {M}": one_run(kin, "M", f"M={M}", M=M) for M in Ms}
    extra = {}
    if reference_psd:
        table = pd.read_csv(reference_psd)
        extra[f"{Path(reference_psd).parent.name} (psd.csv)"] = table[[c for c in table if c.startswith("finer_rev_")][-1]]
    cdf_plot(results, OUT / "mill_M.png", "AG mill, all three mechanisms, 13 rev (Fig. 16)", extra)


def study_timestep(kin):
    for seed in (1, 2, 3):
        one_run(kin, "timestep", "exact", M=10, seed=seed)
    for p_max in (0.5, 0.25):
        one_run(kin, "timestep", f"bounded p_max={p_max}", M=10, exact_substeps=False, p_max=p_max)


def study_rounding(fields_npz, n_streamlines=20, M=100):
    fields = load_fields(fields_npz)
    for steps in (180, 200, 220):
        kin = run_kinematics(fields, n_streamlines, steps)
        for label, (c, s, m) in (("crush", MECHANISMS["crush"]), ("crush+seg", MECHANISMS["crush+seg"])):
            one_run(kin, "rounding", f"{label} {steps}/rev", M=M, crushing=c, segregation=s, mixing=m)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("kinematics")
    parser.add_argument("studies", nargs="+", choices=["mechanisms", "M", "timestep", "rounding"])
    parser.add_argument("--fields", help="rounding: the fields.npz the kinematics came from")
    parser.add_argument("--M", type=int, nargs="+", default=[10, 100, 1000], help="M study: the M values")
    parser.add_argument("--reference-psd", help="M study: psd.csv of an identical run to draw as well")
    parser.add_argument("--rounding-M", type=int, default=100)
    args = parser.parse_args(argv)
    kin = KinematicsResult.load(args.kinematics)
    for study in args.studies:
        if study == "rounding":
            study_rounding(args.fields, M=args.rounding_M)
        elif study == "M":
            study_M(kin, args.M, args.reference_psd)
        else:
            globals()[f"study_{study}"](kin)


if __name__ == "__main__":
    main()
