"""Bit-identity of a fixed-seed mill run between a git revision and the working tree.

    python -m benchmarks mill_identity REV [--revolutions 2] [--kinematics KIN.npz]

Runs the same short AG mill (all three mechanisms, seed 1; pair scheme at M = 100 and
M = 10, paper scheme at M = 10, and the quenched, damage and annealed crushing laws on the
pair scheme at M = 10) once with the code of REV (exported with `git archive`
into a temporary folder, run with this interpreter) and once with the working tree, in
this one invocation, and compares every final array exactly: the sizes, every carried
row, the ring offsets and the step, and every history array (PSD snapshots, d50 frames,
tracer points, breaks, swaps, sub-step counts; not the per-step wall times). Exits 1 and
names the arrays on any difference. The exported tree of a revision is kept under
$TMPDIR/hetmill-identity/<commit> so its Numba cache survives between invocations.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import inspect

from benchmarks.common import KINEMATICS_HELP, REPO, ag_kinematics, load_kinematics

CASES = {"pair_M100": {"M": 100}, "pair_M10": {"M": 10}, "paper_M10": {"M": 10, "scheme": "paper"},
         # the other crushing laws (the default is coordination), on the pair scheme
         **{f"{law}_M10": {"M": 10, "crushing_law": {"model": law}} for law in ("quenched", "damage", "annealed")}}
NOT_COMPARED = {"history_wall_s"}  # timings differ by nature

# Run inside the tree under test (its own imports): only the public API every revision has.
RUNNER = inspect.getsource(load_kinematics) + """
import json, sys
import numpy as np
from hetmill.model.config import MillConfig
from hetmill.model.solver import run_mill
kinematics, out, options = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
result = run_mill(load_kinematics(kinematics), MillConfig.from_dict(options), progress=False)
state, history = result.state, result.history
np.savez(out, state_sizes=state.sizes, state_carried=state.carried, state_offsets=state.offsets,
         state_step=np.array(state.step),
         **{f"history_{k}": np.asarray(v) for k, v in history.__dict__.items()})
"""


def export_tree(revision: str) -> Path:
    """The files of `revision` in a folder of their own (re-used for the same commit)."""
    commit = subprocess.run(["git", "rev-parse", "--verify", f"{revision}^{{commit}}"], cwd=REPO, check=True,
                            capture_output=True, text=True).stdout.strip()
    folder = Path(tempfile.gettempdir()) / "hetmill-identity" / commit
    if not (folder / "hetmill" / "solver.py").is_file():
        folder.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "archive", commit], cwd=REPO, check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder


def run_case(tree: Path, kinematics: str, options: dict, out: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    subprocess.run([sys.executable, "-c", RUNNER, kinematics, str(out), json.dumps(options)], cwd=tree, env=env,
                   check=True)
    with np.load(out) as data:
        return {k: data[k] for k in data.files}


def differences(before: dict, after: dict) -> list[str]:
    problems = []
    for name in sorted(set(before) | set(after)):
        if name in NOT_COMPARED:
            continue
        if name not in before or name not in after:
            problems.append(f"{name}: only in {'the revision' if name in before else 'the working tree'}")
        elif before[name].shape != after[name].shape:
            problems.append(f"{name}: shape {before[name].shape} -> {after[name].shape}")
        elif not np.array_equal(before[name], after[name]):
            changed = int(np.sum(before[name] != after[name]))
            problems.append(f"{name}: {changed} of {before[name].size} values differ")
    return problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("revision")
    parser.add_argument("--revolutions", type=float, default=2.0)
    parser.add_argument("--kinematics", help=KINEMATICS_HELP)
    parser.add_argument("--cases", nargs="+", choices=sorted(CASES), default=list(CASES))
    args = parser.parse_args()
    args.kinematics = ag_kinematics(args.kinematics)
    old_tree = export_tree(args.revision)
    failed = False
    with tempfile.TemporaryDirectory() as scratch:
        for case in args.cases:
            options = {**CASES[case], "seed": 1, "revolutions": args.revolutions,
                       "output_revolutions": [0.0, args.revolutions / 2, args.revolutions]}
            before = run_case(old_tree, args.kinematics, options, Path(scratch) / f"{case}_before.npz")
            after = run_case(REPO, args.kinematics, options, Path(scratch) / f"{case}_after.npz")
            problems = differences(before, after)
            compared = len(set(before) - NOT_COMPARED)
            print(f"{case}: {'IDENTICAL' if not problems else 'DIFFERENT'} ({compared} arrays, "
                  f"{int(before['state_step'])} steps, {int(before['history_breaks'].sum())} breaks, "
                  f"{int(before['history_swaps'].sum())} swaps)", flush=True)
            for problem in problems:
                print(f"  {problem}")
            failed |= bool(problems)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
