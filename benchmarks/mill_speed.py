"""Mill run time where the user waits: AG mill, all three mechanisms, against the targets.

    python -m benchmarks mill_speed [--repeats 3] [--revolutions 13] [--M 100 1000]
                                    [--against REV] [--kinematics KIN.npz]

Each measurement is one `python -m hetmill mill` process (pair scheme, seed 1, the
config's defaults; --no-animation), so it counts what a user waits for: the loop wall
time the CLI reports, and the process's wall and CPU time (start-up, loading,
checkpoints and outputs included). Per M: a warm-up run (Numba loads or fills its
cache), then `repeats` runs; the median is the figure. Then:
- first compile: the same short run (0.05 revolution) in a process with an empty
  NUMBA_CACHE_DIR and with the warm cache; the difference is the JIT compile time;
- throughput: the mill loop's cell-steps/s (points × M × steps / loop wall) beside the
  lattice pair kernel's (PairScheme.advance on the 100 × 100 validation lattice, M = 100,
  segregation and mixing, 40 steps after a warm-up), measured in the same invocation.
--against REV runs every measurement with the code of git revision REV as well
(exported as by mill_identity), interleaved with the working tree's, for a before/after
in one run. The 1-minute load average is recorded with every row.
Writes benchmarks/mill_speed.csv (every run), benchmarks/mill_speed_summary.csv
(medians) and benchmarks/mill_speed.png.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hetmill.common.plotting import plt
import numpy as np
import pandas as pd

import inspect

from benchmarks.common import HERE, KINEMATICS_HELP, REPO, ag_kinematics, load_average, load_kinematics
from benchmarks.mill_identity import export_tree

TARGET_WALL_S = {100: 10.0, 1000: 90.0}
N_POINTS_LINE = re.compile(r"steps=(\d+) wall_s=([0-9.]+)")

# Lattice kernel throughput, run inside the tree under test (its own hetmill).
LATTICE = """
import json, time
import numpy as np
from hetmill.model.mechanisms.swaps import make_scheme
from hetmill.scenes.validation.run import ValidationConfig, build_lattice, initial_sizes, swap_inputs
rows = []
for mechanism in ("segregation", "mixing"):
    config = ValidationConfig(mechanism=mechanism, scheme="pair", M=100)
    graph = build_lattice(config)
    sizes = initial_sizes(config, graph)
    inputs = swap_inputs(config, graph)
    scheme = make_scheme("pair", graph, 1, 100, (0.5e-3, 1e-3), n_species=2)
    dt = scheme.stable_dt(sizes, inputs, 1.0)
    carried = np.zeros((0,) + sizes.shape)
    scheme.advance(sizes, carried, dt, inputs, 0)
    wall, cpu = time.perf_counter(), time.process_time()
    for step in range(1, 41):
        scheme.advance(sizes, carried, dt, inputs, step)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    rows.append({"case": f"lattice pair {mechanism}", "cells": sizes.size, "steps": 40, "loop_wall_s": wall,
                 "loop_cpu_s": cpu})
print(json.dumps(rows))
"""


def child_env(tree: Path, cache_dir: str | None = None) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}  # each tree's own threading-layer default
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    return env


def mill_process(tree: Path, kinematics: str, M: int, revolutions: float, cache_dir: str | None = None) -> dict:
    """One `hetmill mill` process: loop wall (as the CLI reports it), process wall and CPU."""
    with tempfile.TemporaryDirectory() as out:
        run_file = Path(out) / "run.yaml"  # one flat run: what every revision's `hetmill mill` reads
        # snapshots at the start and the end only: a config's snapshot past the end is refused
        run_file.write_text(json.dumps({"M": M, "revolutions": revolutions, "output_revolutions": [0.0, revolutions]}))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        load = load_average()
        began = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "hetmill", "mill", str(run_file), "--kinematics",
                               kinematics, "--out", str(Path(out) / "run"), "--quiet", "--no-animation"], cwd=tree,
                              env=child_env(tree, cache_dir), check=True, capture_output=True, text=True)
        wall = time.perf_counter() - began
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        summary = json.loads((Path(out) / "run" / "summary.json").read_text())
    match = N_POINTS_LINE.search(done.stdout)
    if match is None:
        raise RuntimeError(f"no 'steps=... wall_s=...' line in the output of hetmill mill:\n{done.stdout}")
    return {"steps": int(match.group(1)), "loop_wall_s": float(match.group(2)), "process_wall_s": wall,
            "process_cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
            "d50_mm": summary.get("d50_mm"), "load_average": load}


def tree_kinematics(tree: Path, source: str, folder: Path) -> str:
    """The kinematics re-saved by the tree's own code, in the file format its CLI reads."""
    path = folder / f"kinematics-{abs(hash(str(tree)))}.npz"
    code = inspect.getsource(load_kinematics) + "\nimport sys\nload_kinematics(sys.argv[1]).save(sys.argv[2])\n"
    subprocess.run([sys.executable, "-c", code, source, str(path)], cwd=tree, env=child_env(tree), check=True)
    return str(path)


def lattice_process(tree: Path) -> list[dict]:
    done = subprocess.run([sys.executable, "-c", LATTICE], cwd=tree, env=child_env(tree), check=True,
                          capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--revolutions", type=float, default=13.0)
    parser.add_argument("--M", type=int, nargs="+", default=[100, 1000])
    parser.add_argument("--against", help="git revision to measure beside the working tree")
    parser.add_argument("--kinematics", help=KINEMATICS_HELP)
    parser.add_argument("--tag", default="", help="suffix of the output files (e.g. a before/after study)")
    args = parser.parse_args()
    args.kinematics = ag_kinematics(args.kinematics)
    n_points = int(np.load(args.kinematics)["point_xy"].shape[0])
    trees = {"working tree": REPO}
    if args.against:
        trees[f"at {args.against}"] = export_tree(args.against)
    scratch = tempfile.TemporaryDirectory()
    kinematics = {code: tree_kinematics(tree, args.kinematics, Path(scratch.name)) for code, tree in trees.items()}
    rows = []

    def add(code, case, M, repeat, measured):
        rows.append({"code": code, "case": case, "M": M, "repeat": repeat, **measured})
        print(rows[-1], flush=True)

    for code, tree in trees.items():  # compile time: an empty cache against the warm one
        with tempfile.TemporaryDirectory() as empty:
            add(code, "short run, empty Numba cache", 100, 0, mill_process(tree, kinematics[code], 100, 0.05, empty))
        add(code, "short run, warm Numba cache", 100, 0, mill_process(tree, kinematics[code], 100, 0.05))
    for M in args.M:
        for code, tree in trees.items():
            add(code, "warm-up", M, 0, mill_process(tree, kinematics[code], M, min(args.revolutions, 0.5)))
        for repeat in range(1, args.repeats + 1):
            for code, tree in trees.items():
                add(code, f"{args.revolutions:g} revolutions", M, repeat,
                    mill_process(tree, kinematics[code], M, args.revolutions))
    for code, tree in trees.items():
        for measured in lattice_process(tree):
            add(code, measured.pop("case"), 100, 1, {**measured, "load_average": load_average()})

    raw = pd.DataFrame(rows)
    measured = raw["case"].str.endswith("revolutions") | raw["case"].str.startswith("lattice")
    raw["cells"] = raw["cells"].fillna(n_points * raw["M"])
    raw["cell_steps_per_s"] = (raw["cells"] * raw["steps"] / raw["loop_wall_s"]).where(measured)
    raw.to_csv(HERE / f"mill_speed{args.tag}.csv", index=False, float_format="%.4g")
    summary = summarise(raw)
    summary.to_csv(HERE / f"mill_speed{args.tag}_summary.csv", index=False, float_format="%.4g")
    print(summary.to_string(index=False))
    plot(summary, HERE / f"mill_speed{args.tag}.png")


def summarise(raw: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (code, case, M), part in raw.groupby(["code", "case", "M"], sort=False):
        if case == "warm-up":
            continue
        row = {"code": code, "case": case, "M": M, "runs": len(part)}
        for column in ("loop_wall_s", "process_wall_s", "process_cpu_s", "cell_steps_per_s", "d50_mm",
                       "load_average"):
            if column in part and part[column].notna().any():
                row[f"{column}_median"] = float(part[column].median())
        if case.endswith("revolutions"):
            row["target_wall_s"] = TARGET_WALL_S.get(M, np.nan)
        rows.append(row)
    summary = pd.DataFrame(rows)
    for code in summary["code"].unique():  # the JIT compile: empty cache minus warm cache
        mine = summary[summary["code"] == code].set_index("case")
        if {"short run, empty Numba cache", "short run, warm Numba cache"} <= set(mine.index):
            empty, warm = mine.loc["short run, empty Numba cache"], mine.loc["short run, warm Numba cache"]
            summary.loc[len(summary)] = {"code": code, "case": "JIT compile (empty minus warm cache)", "M": 100,
                                         "runs": 1,
                                         "process_wall_s_median": empty["process_wall_s_median"]
                                         - warm["process_wall_s_median"],
                                         "process_cpu_s_median": empty["process_cpu_s_median"]
                                         - warm["process_cpu_s_median"]}
    return summary


def plot(summary: pd.DataFrame, path: Path):
    fig, (ax_time, ax_rate) = plt.subplots(1, 2, figsize=(11, 4))
    mill = summary[summary["case"].str.endswith("revolutions")]
    codes = list(summary["code"].unique())
    width = 0.8 / max(len(codes), 1)
    Ms = sorted(mill["M"].unique())
    for k, code in enumerate(codes):
        part = mill[mill["code"] == code].set_index("M")
        x = np.arange(len(Ms)) + (k - (len(codes) - 1) / 2) * width
        ax_time.bar(x, [part.loc[M, "loop_wall_s_median"] for M in Ms], width, label=f"{code}: loop")
        ax_time.scatter(x, [part.loc[M, "process_wall_s_median"] for M in Ms], color="k", marker="_", s=200, zorder=3)
    for m, M in enumerate(Ms):
        ax_time.hlines(TARGET_WALL_S.get(M, np.nan), m - 0.45, m + 0.45, colors="r", linestyles="--")
    ax_time.set_xticks(np.arange(len(Ms)), [f"M = {M}" for M in Ms])
    ax_time.set_yscale("log")
    ax_time.set_ylabel("wall time, s (bars: loop; black: whole process; red: target)")
    ax_time.set_title(f"AG mill, all three mechanisms, {mill['case'].iloc[0]}, median")
    ax_time.legend(fontsize=8)
    rate = summary[summary["cell_steps_per_s_median"].notna()]
    labels = [f"{c}\n{case.replace(' revolutions', ' rev')}\nM={M}" for c, case, M in rate[["code", "case", "M"]].values]
    ax_rate.barh(np.arange(len(rate)), rate["cell_steps_per_s_median"])
    ax_rate.set_yticks(np.arange(len(rate)), labels, fontsize=6)
    ax_rate.set_xscale("log")
    ax_rate.set_xlabel("cell-steps/s (wall)")
    ax_rate.set_title(f"throughput; load average ≈ {summary['load_average_median'].median():.1f}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
