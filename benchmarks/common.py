"""What the new benchmarks share: the AG-mill inputs, the machine load, median timing."""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
RESULTS = REPO / "results"


def ag_file(kind: str, name: str, given: str | None = None) -> Path:
    """results/<kind>/ag_mill-*/<name> (the Snakemake target; `snakemake --cores 2
    results/kinematics/...` builds it), or the path given."""
    if given:
        return Path(given)
    found = sorted((RESULTS / kind).glob(f"ag_mill-*/{name}"))
    if not found:
        raise SystemExit(f"no results/{kind}/ag_mill-*/{name}: build the AG-mill kinematics first "
                         "(snakemake --cores 2 <the kinematics target of docs/kinematics.md>)")
    return found[-1]


def load_average() -> float:
    """1-minute load average, quoted beside every timing (the machine is shared)."""
    return os.getloadavg()[0]


def cpu_and_wall(function, *args, **kwargs):
    """(result, CPU s of this process (all threads), wall s)."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = function(*args, **kwargs)
    return result, time.process_time() - cpu, time.perf_counter() - wall


def median(values) -> float:
    return float(np.median(np.asarray(values, dtype=float)))
