"""The Numba cache folder is named by a digest of the kernels' sources (hetmill.common): Numba
checks a cached kernel against its own file only, so a change in a function it calls from
another module must move the cache."""
import os
import shutil
from pathlib import Path

import hetmill.common as common

REPO = Path(__file__).resolve().parents[1]


def test_this_process_caches_under_the_digest_of_its_sources():
    folder = Path(os.environ["NUMBA_CACHE_DIR"])
    assert folder.name == common._kernel_source_digest(REPO) and folder.is_dir()


def test_a_change_in_any_kernel_source_changes_the_digest(tmp_path):
    for package in ("hetmill", "coarse_grain"):
        shutil.copytree(REPO / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__"))
    before = common._kernel_source_digest(tmp_path)
    assert before == common._kernel_source_digest(REPO)
    callee = tmp_path / "hetmill" / "model" / "mechanisms" / "crushing" / "ore.py"  # called by kernel_ore.py's kernel
    callee.write_text(callee.read_text() + "\n# changed\n")
    assert common._kernel_source_digest(tmp_path) != before
