"""Fixtures and options of the timing suites (pytest-benchmark).

    python -m pytest benchmarks/timing --benchmark-only [--kinematics KIN.npz] [--rounds 3]
                     [--revolutions 13] [--benchmark-save NAME] [--benchmark-compare [NUM]]

Not part of the project's test run: pyproject's testpaths is `tests`. Saved runs go to
benchmarks/results/timing/ unless --benchmark-storage says otherwise, so a saved run is
committed beside the tables. Every benchmark records the 1-minute load average before and
after it (the machine is shared) and its own figures (cells, steps, cell-steps/s) in
extra_info, which --benchmark-json and the saved files keep.
"""
from __future__ import annotations

import os

import numba
import pytest

from benchmarks.common import KINEMATICS_HELP, OUT, ag_file, load_average

DEFAULT_STORAGE = "file://./.benchmarks"


def pytest_addoption(parser):
    group = parser.getgroup("hetmill timing")
    group.addoption("--kinematics", help=KINEMATICS_HELP)
    group.addoption("--fields", help="fields.npz of the AG mill (default: results/fields/ag_mill-*/fields.npz)")
    group.addoption("--rounds", type=int, default=3, help="measured rounds of each slow benchmark (median counts)")
    group.addoption("--revolutions", type=float, default=None,
                    help="revolutions of the whole-run benchmarks (default: each benchmark's own, 13 or 1)")


def pytest_configure(config):
    # runs before pytest-benchmark's own configure (trylast), so its session sees this storage
    if config.getoption("benchmark_storage", DEFAULT_STORAGE) == DEFAULT_STORAGE:
        config.option.benchmark_storage = f"file://{OUT / 'timing'}"


@pytest.fixture(scope="session")
def kinematics_path(request) -> str:
    """The AG-mill kinematics.npz the pipeline builds, or --kinematics; the mill suites skip without it."""
    given = request.config.getoption("kinematics")
    try:
        return str(ag_file("kinematics", "kinematics.npz", given))
    except SystemExit as missing:
        pytest.skip(str(missing))


@pytest.fixture(scope="session")
def kinematics(kinematics_path):
    from hetmill.kinematics import KinematicsResult

    return KinematicsResult.load(kinematics_path)


@pytest.fixture(scope="session")
def fields_path(request) -> str:
    given = request.config.getoption("fields")
    try:
        return str(ag_file("fields", "fields.npz", given))
    except SystemExit as missing:
        pytest.skip(str(missing))


@pytest.fixture
def rounds(request) -> int:
    return request.config.getoption("rounds")


@pytest.fixture
def revolutions(request):
    """--revolutions, or the default given: revolutions(13.0)."""
    given = request.config.getoption("revolutions")
    return lambda default: given if given is not None else default


@pytest.fixture
def threads():
    """threads(n): run this benchmark's Numba kernels on n threads (skipped above the machine's),
    the thread count restored afterwards."""
    before = numba.get_num_threads()

    def use(n: int) -> int:
        if n > numba.config.NUMBA_NUM_THREADS:
            pytest.skip(f"{n} threads: Numba has {numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(n)
        return n

    yield use
    numba.set_num_threads(before)


@pytest.fixture(autouse=True)
def _load_average(request):
    """The load average beside each benchmark's figures."""
    before = load_average()
    yield
    benchmark = request.node.funcargs.get("benchmark")
    if benchmark is not None:
        benchmark.extra_info.update(load_average_before=before, load_average_after=load_average(),
                                    cpu_count=os.cpu_count())
