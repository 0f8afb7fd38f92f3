"""Mill run time where the user waits: `hetmill mill` processes on the AG mill, against the targets.

    python -m pytest benchmarks/timing/test_mill_speed.py --benchmark-only [--rounds 3] [--revolutions 13]

Each round is one `python -m hetmill mill` process (all three mechanisms, pair scheme, seed 1,
the config's defaults, --no-animation), so it times what a user waits for: the benchmark's
figure is the process wall time (start-up, loading, checkpoints and outputs included);
extra_info adds the loop wall time the CLI reports, the process's CPU time and d50, per round,
and the target of the loop wall time. One warm-up process first (Numba loads or fills its cache).
test_jit_compile: a 0.05-revolution run at M = 100 in a process with an empty NUMBA_CACHE_DIR
and with the warm cache; the difference of the two medians is the JIT compile time.
"""
from __future__ import annotations

import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from benchmarks.common import REPO, load_kinematics

TARGET_WALL_S = {100: 10.0, 1000: 90.0}  # loop wall time of 13 revolutions
STEPS_LINE = re.compile(r"steps=(\d+) wall_s=([0-9.]+)")


@pytest.fixture(scope="module")
def cli_kinematics(kinematics_path, tmp_path_factory) -> str:
    """The kinematics re-saved in the file format the CLI reads (the cached AG-mill file has
    no format record)."""
    path = tmp_path_factory.mktemp("kinematics") / "kinematics.npz"
    load_kinematics(kinematics_path).save(path)
    return str(path)


def mill_process(kinematics: str, M: int, revolutions: float, cache_dir: str | None = None) -> dict:
    """One `hetmill mill` process: loop wall (as the CLI reports it), process wall and CPU, d50."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    with tempfile.TemporaryDirectory() as out:
        run_file = Path(out) / "run.yaml"
        # snapshots at the start and the end only: a snapshot past the end is refused
        run_file.write_text(json.dumps({"M": M, "revolutions": revolutions, "output_revolutions": [0.0, revolutions]}))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        began = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "hetmill", "mill", str(run_file), "--kinematics", kinematics,
                               "--out", str(Path(out) / "run"), "--quiet", "--no-animation"], cwd=REPO, env=env,
                              check=True, capture_output=True, text=True)
        wall = time.perf_counter() - began
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        summary = json.loads((Path(out) / "run" / "summary.json").read_text())
    match = STEPS_LINE.search(done.stdout)
    if match is None:
        raise RuntimeError(f"no 'steps=... wall_s=...' line in the output of hetmill mill:\n{done.stdout}")
    return {"steps": int(match.group(1)), "loop_wall_s": float(match.group(2)), "process_wall_s": wall,
            "process_cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
            "d50_mm": summary.get("d50_mm")}


@pytest.mark.parametrize("M", [100, 1000])
def test_mill_process(benchmark, cli_kinematics, rounds, revolutions, M):
    runs = []
    n_revolutions = revolutions(13.0)
    mill_process(cli_kinematics, M, min(n_revolutions, 0.5))  # warm-up: the Numba cache
    benchmark.pedantic(lambda: runs.append(mill_process(cli_kinematics, M, n_revolutions)), rounds=rounds)
    loop = sorted(run["loop_wall_s"] for run in runs)
    benchmark.extra_info.update(revolutions=n_revolutions, runs=runs, loop_wall_s_median=loop[len(loop) // 2],
                                target_loop_wall_s=TARGET_WALL_S[M] if n_revolutions == 13.0 else None)


@pytest.mark.parametrize("cache", ["empty", "warm"])
def test_jit_compile(benchmark, cli_kinematics, rounds, cache):
    runs = []
    if cache == "warm":
        mill_process(cli_kinematics, 100, 0.05)

    def fresh_cache():
        return (tempfile.mkdtemp(prefix="numba-cache-"),), {}

    def short_run(cache_dir=None):
        try:
            runs.append(mill_process(cli_kinematics, 100, 0.05, cache_dir))
        finally:
            if cache_dir is not None:
                shutil.rmtree(cache_dir, ignore_errors=True)

    if cache == "empty":
        benchmark.pedantic(short_run, setup=fresh_cache, rounds=rounds)
    else:
        benchmark.pedantic(short_run, rounds=rounds)
    benchmark.extra_info["runs"] = runs
