"""Shared fixtures: a small synthetic mill kinematics (rigid rotation, made-up fields:
hetmill.kinematics.synthetic, imported here by the tests that build their own).

`make test` runs the suite on two pytest-xdist workers (pyproject's addopts: `-n 2 --dist
loadgroup`), one a core. Two hooks here keep that honest and quick: each worker starts every
test on one Numba thread, and the tests that share a module-scoped fixture run on one worker."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hetmill.kinematics import synthetic_mill_kinematics

# The commands the tests start (snakemake, its jobs, the stage CLIs) import this checkout's
# code, whichever checkout the installed `hetmill` points to.
REPO = Path(__file__).resolve().parents[1]
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")]))


def pytest_sessionstart(session):
    """With workers (-n): fill the Numba cache of the mill's kernels once, before they start
    (as the pipeline's numba_cache rule does first). Otherwise, in a fresh clone, both
    workers' first mill tests and the pipeline tests' jobs would each compile the same
    kernels at the same time. Seconds once the cache is full."""
    if getattr(session.config.option, "numprocesses", None) and not hasattr(session.config, "workerinput"):
        done = subprocess.run([sys.executable, "-m", "hetmill.scenes.warmup"], cwd=REPO, capture_output=True, text=True,
                              env=dict(os.environ, NUMBA_NUM_THREADS="1"))
        if done.returncode != 0:
            raise pytest.UsageError(f"filling the Numba cache (python -m hetmill.scenes.warmup) failed:\n{done.stderr[-3000:]}")


@pytest.fixture(scope="session")
def mill_kinematics():
    return synthetic_mill_kinematics()


@pytest.fixture(autouse=True)
def one_numba_thread_per_worker():
    """Two workers on two cores: a test's parallel kernels start on one thread each, not two
    (four threads on two cores wait on each other). NUMBA_NUM_THREADS, the pool, is left as
    it is, so the tests that compare one thread with numba.config.NUMBA_NUM_THREADS still
    compare 1 with 2. Set before each test because those tests restore the pool's size."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        import numba

        numba.set_num_threads(1)
    yield


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Under --dist loadgroup a module-scoped fixture (a LIGGGHTS run, a whole pipeline run,
    a SLURM cluster, a finished mill folder) would be built once on each worker that runs a
    test of it. So the tests of a module that use one of its module-scoped fixtures form one
    xdist group (one worker, one build); the module's other tests are spread as usual.
    Runs before xdist's own hook, which reads the groups. Then the groups of the `slow`
    modules go first, so that the longest work starts at once and the short tests fill the
    end of both workers (with --no-loadscope-reorder xdist keeps this order)."""
    for item in items:
        module = item.nodeid.split("::", 1)[0]
        fixtures = item._fixtureinfo.name2fixturedefs
        if any(defs[-1].scope == "module" and defs[-1].baseid == module for defs in fixtures.values()):
            item.add_marker(pytest.mark.xdist_group(Path(module).stem))

    def first(item):
        grouped = item.get_closest_marker("xdist_group") is not None
        return 0 if grouped and item.get_closest_marker("slow") else 1 if grouped else 2

    items.sort(key=first)


def built_once(tmp_path_factory, name: str, build):
    """build(folder) once in a session and its folder, whichever worker asks first: the
    others wait on the lock of the session's shared temporary folder and take the finished
    one (xdist's own recipe for a session fixture made once). One process: its own folder."""
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        folder = tmp_path_factory.mktemp(name)
        build(folder)
        return folder
    from hetmill.common.folder_lock import acquire

    shared = tmp_path_factory.getbasetemp().parent / name  # the session's folder, above each worker's
    lock = acquire(shared, f"tests/conftest.py building {name}", wait_s=3600)
    try:
        if not (shared / "built").exists():
            build(shared / "folder")
            (shared / "built").touch()
    finally:
        os.close(lock)
    return shared / "folder"


def short_test_mill(mill: dict) -> dict:
    """A test mill's parameters cut to 3/4 of a revolution with a longer time step (~6 000 steps,
    seconds on an idle machine; two MPI processes on busy cores are many times slower) and loose
    settle bands: for the tests of scheduling and recovery (test_liggghts_inputs tests the DEM)."""
    return dict(mill, speed_fraction_of_critical=0.8, runup_revolutions=0.5, sampling_revolutions=0.25,
                rayleigh_fraction=0.35, settle_ke_tolerance=0.5, settle_com_tolerance=0.2)


@pytest.fixture(scope="session")
def test_mill_dem(tmp_path_factory):
    """The test mill of config/config.yaml through LIGGGHTS, serial (run-up, then half a
    revolution sampled): its parameters, run folder and summary. Made once for
    test_liggghts_inputs and test_coarse_grain_liggghts, which only read it."""
    import yaml

    from liggghts_inputs import MillParameters, prepare_run_folder, run_liggghts
    from liggghts_inputs.runner import read_summary

    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    params = MillParameters.from_config("test_mill", config["mills"]["test_mill"])
    folder = built_once(tmp_path_factory, "test_mill_dem",
                        lambda out: run_liggghts(prepare_run_folder(params, out), params, threads=1, show_progress=False))
    return params, folder, read_summary(folder)
