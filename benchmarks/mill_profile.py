"""Where the mill's time goes: cProfile of the AG-mill loop, before/after of the fix, and
the proof that mechanisms switched off cost nothing (docs/model.md §1).

    python -m benchmarks mill_profile [--label LABEL] [--repeats 5] [--kinematics KIN.npz]

One Numba thread and cProfile on the process CPU clock (time.process_time), so the shares
do not depend on what else the shared machine runs. Writes
- benchmarks/mill_profile.csv: the 12 functions of largest own time, one revolution of the
  AG mill (M = 100, all three mechanisms, pair scheme), rows tagged with LABEL;
- benchmarks/mill_profile_repeats.csv: CPU s of one revolution (all three mechanisms; and
  crushing alone), median/min/max of the repeats, per LABEL (run once with the code
  before a change and once after: the two labels side by side);
- benchmarks/mill_skip.csv: calls and own time of every histogram / gradient / swap /
  size-statistics function for each scheme with all mechanisms on and with segregation
  and mixing off (zero calls: that work is skipped).
"""
from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import numba
import pandas as pd

from benchmarks.common import HERE, ag_file, load_average
from hetmill.kinematics import KinematicsResult
from hetmill.model.config import MillConfig

# The functions a run with segregation and mixing off must never enter.
from hetmill.model.solver import run_mill

# The functions a run with segregation and mixing off must never enter.
SWAP_WORK = ("_histogram", "_least_squares_gradients", "_pair_pass", "_paper_apply", "_paper_late_substeps",
             "_max_total_rates", "point_size_statistics", "point_mean_sizes", "edge_rates", "point_fields",
             "swap_inputs", "diffusivity", "__call__", "_paper_choose_impl")


def profile(kin, config) -> pstats.Stats:
    profiler = cProfile.Profile(timer=time.process_time)
    profiler.runcall(run_mill, kin, config, progress=False)
    return pstats.Stats(profiler)


def own_times(stats: pstats.Stats) -> pd.DataFrame:
    rows = [{"function": f"{path.split('/')[-1]}:{name}", "name": name, "calls": calls, "own_cpu_s": own,
             "cumulative_cpu_s": cumulative}
            for (path, _, name), (_, calls, own, cumulative, _) in stats.stats.items()]
    table = pd.DataFrame(rows).sort_values("own_cpu_s", ascending=False)
    table["share"] = table["own_cpu_s"] / stats.total_tt
    return table


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--label", default="current")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--kinematics")
    args = parser.parse_args()
    numba.set_num_threads(1)
    kin = KinematicsResult.load(ag_file("kinematics", "kinematics.npz", args.kinematics))
    one_rev = dict(M=100, revolutions=1.0, output_revolutions=(0, 1), n_tracers=12)
    run_mill(kin, MillConfig(**{**one_rev, "revolutions": 0.05}), progress=False)  # compile / load the caches

    top = own_times(profile(kin, MillConfig(**one_rev))).head(12)
    top.insert(0, "label", args.label)
    top.insert(1, "load_average", load_average())
    write_rows(HERE / "mill_profile.csv", top, args.label)
    print(top.to_string(index=False))

    rows = []
    cases = {"all three": {}, "crushing alone": {"segregation": False, "mixing": False}}
    for repeat in range(args.repeats):
        for case, options in cases.items():
            began = time.process_time()
            run_mill(kin, MillConfig(**one_rev, **options), progress=False)
            rows.append({"case": case, "cpu_s": time.process_time() - began, "load_average": load_average()})
    timings = pd.DataFrame(rows).groupby("case")
    summary = timings["cpu_s"].agg(cpu_s_median="median", cpu_s_min="min", cpu_s_max="max",
                                   repeats="count").reset_index()
    summary["load_average_median"] = timings["load_average"].median().values
    summary.insert(0, "label", args.label)
    write_rows(HERE / "mill_profile_repeats.csv", summary, args.label)
    print(summary.to_string(index=False))

    skip = []
    for scheme in ("pair", "paper"):
        for mechanisms, options in (("all three", {}), ("crushing alone", {"segregation": False, "mixing": False})):
            table = own_times(profile(kin, MillConfig(**{**one_rev, "revolutions": 0.25}, scheme=scheme, **options)))
            for name in SWAP_WORK:
                hit = table[table["name"] == name]
                skip.append({"scheme": scheme, "mechanisms": mechanisms, "function": name,
                             "calls": int(hit["calls"].sum()), "own_cpu_s": float(hit["own_cpu_s"].sum())})
    skip = pd.DataFrame(skip)
    skip.to_csv(HERE / "mill_skip.csv", index=False, float_format="%.4g")
    print(skip.groupby(["scheme", "mechanisms"])[["calls", "own_cpu_s"]].sum())


def write_rows(path, rows: pd.DataFrame, label: str):
    """Replace the rows of `label` in the table at `path`, keep the others."""
    if path.exists():
        old = pd.read_csv(path)
        rows = pd.concat([old[old["label"] != label], rows], ignore_index=True)
    rows.to_csv(path, index=False, float_format="%.4g")


if __name__ == "__main__":
    main()
