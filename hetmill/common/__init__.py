"""Contracts and utilities under every stage: the DEM dump format (dump.py), the
field contract (fields.py), provenance (provenance.py), progress bars (progress.py)
and, here, the Numba threading set-up. Nothing in this package imports a stage.

Numba's threading layer is OpenMP with passive waiting: on this machine, 2 revolutions of
the AG mill at M = 100 with 2 threads took 1.44–1.58 s with `omp` (its threads spin
between parallel regions), 1.59–1.91 s with `omp` and OMP_WAIT_POLICY=passive (they
sleep, so they cost nothing to other jobs under load, where spinning `omp` was once
measured 5× slower than `workqueue`) and 2.14–2.46 s with `workqueue` (three alternating
rounds, idle machine; docs/benchmarks.md). TBB left finished processes spinning at exit
here. GNU OpenMP is not fork-safe, so process pools that run kernels use the spawn start
method. Both must be set before the first parallel kernel runs, so every package with
Numba kernels imports this one first. An explicit user setting wins.

Numba's `cache=True` checks a cached kernel against its own source file only: a kernel that
calls a changed function of another module would keep its old machine code and run it,
silently. So the cache lives in a folder named by a digest of every source file of the
kernels' packages (hetmill/, coarse_grain/): any change of any of them compiles afresh.
It is .numba_cache/<digest>/ in the checkout (or the user's cache folder when the checkout
is read-only); folders of other digests untouched for a day are removed.
"""
import hashlib
import os
import shutil
import sys
import time
from pathlib import Path

STALE_CACHE_S = 86400.0


def _kernel_source_digest(root: Path) -> str:
    digest = hashlib.sha1()
    for package in ("hetmill", "coarse_grain"):
        for path in sorted((root / package).rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _numba_cache_dir() -> str:
    root = Path(__file__).resolve().parents[2]
    base = root / ".numba_cache" if os.access(root, os.W_OK) else \
        Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "hetmill-numba"
    folder = base / _kernel_source_digest(root)
    if not folder.is_dir():
        folder.mkdir(parents=True, exist_ok=True)
        for other in base.iterdir():
            if other != folder and other.is_dir() and time.time() - other.stat().st_mtime > STALE_CACHE_S:
                shutil.rmtree(other, ignore_errors=True)
    return str(folder)


os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")
os.environ.setdefault("OMP_WAIT_POLICY", "passive")
if "NUMBA_CACHE_DIR" not in os.environ:
    os.environ["NUMBA_CACHE_DIR"] = _numba_cache_dir()
if "numba" in sys.modules:  # imported before this package: its config has read the environment already
    sys.modules["numba"].config.THREADING_LAYER = os.environ["NUMBA_THREADING_LAYER"]
    sys.modules["numba"].config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
