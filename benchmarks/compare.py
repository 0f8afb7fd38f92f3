"""Before/after: this tree's timing suites on the code of another git revision, then on this tree.

    python -m benchmarks.compare REV [PYTEST OPTIONS ...]
    python -m benchmarks.compare main benchmarks/timing/test_mill_step.py --revolutions 1

REV is checked out in a temporary `git worktree`; this tree's benchmarks/ is copied over
its own (so both sides run the same suite, even when REV predates it) and
`python -m pytest benchmarks/timing --benchmark-only --benchmark-save=REV` runs there, the
code of REV imported. Then the same suite runs here with `--benchmark-save=worktree
--benchmark-compare=<the run of REV>`, so pytest-benchmark prints each benchmark beside REV's.
Both saved runs land in benchmarks/results/timing/ (NNNN_<REV>.json, NNNN_worktree.json);
`pytest-benchmark compare` re-reads them later. Options after REV go to both runs (select
benchmarks with paths or -k, shorten them with --rounds or --revolutions). REV's code must
offer what the suites import (the hetmill.model / hetmill.scenes layout). The two sides run
one after the other, not interleaved: on a shared machine, compare their load averages
(extra_info) before reading a difference below ~20 %.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.common import HERE, OUT, REPO

STORAGE = OUT / "timing"


def pytest_command(options: list[str]) -> list[str]:
    paths = [o for o in options if o.startswith("benchmarks/")]
    rest = [o for o in options if o not in paths]
    return [sys.executable, "-m", "pytest", *(paths or ["benchmarks/timing"]), "--benchmark-only",
            f"--benchmark-storage=file://{STORAGE}", "-p", "no:cacheprovider", *rest]


def saved_runs() -> set[Path]:
    return set(STORAGE.rglob("*.json"))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    revision, options = argv[0], argv[1:]
    commit = subprocess.run(["git", "rev-parse", "--short", "--verify", f"{revision}^{{commit}}"], cwd=REPO,
                            check=True, capture_output=True, text=True).stdout.strip()
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", f"{revision}-{commit}" if revision != commit else commit)
    STORAGE.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="hetmill-compare-") as scratch:
        tree = Path(scratch) / "tree"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(tree), commit], cwd=REPO, check=True)
        try:
            shutil.rmtree(tree / "benchmarks", ignore_errors=True)
            shutil.copytree(HERE, tree / "benchmarks", ignore=shutil.ignore_patterns("results", "__pycache__"))
            before = saved_runs()
            done = subprocess.run([*pytest_command(options), f"--benchmark-save={name}"], cwd=tree)
            if done.returncode:
                return done.returncode
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=REPO, check=True)
    saved = sorted(saved_runs() - before)
    if not saved:  # e.g. --collect-only: nothing was measured
        return 0
    number = saved[-1].name.split("_", 1)[0]
    return subprocess.run([*pytest_command(options), "--benchmark-save=worktree", f"--benchmark-compare={number}"],
                          cwd=REPO).returncode


if __name__ == "__main__":
    sys.exit(main())
