"""A stage stopped mid-run by SIGINT (Ctrl-C), SIGTERM or SIGKILL to its process group (by
PID) and run again with the same command gives byte-identical final outputs to an
uninterrupted run: the DEM (real LIGGGHTS on the test mill), the coarse-graining, the
kinematics and the mill (which resumes from its checkpoint). SIGINT and SIGTERM end the
stage with one line and exit code 130 or 143, no traceback and no temporary left behind.
docs/robustness.md describes the recovery."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from hetmill.common.fields import save_fields
from hetmill.common.stage_file import TEMPORARY
from hetmill.kinematics.drum import rigid_rotation_fields
from tests.conftest import short_test_mill, synthetic_mill_kinematics
from tests.test_bad_input import no_traceback
from tests.test_fields_rule import fake_dem_run

REPO = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, NUMBA_THREADING_LAYER="workqueue")

pytestmark = pytest.mark.slow


def start(command: list) -> subprocess.Popen:
    return subprocess.Popen(command, cwd=REPO, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)  # its own group: LIGGGHTS dies with it


def run(command: list) -> None:
    done = subprocess.run(command, cwd=REPO, env=ENV, capture_output=True, text=True, timeout=1800)
    assert done.returncode == 0, done.stderr[-3000:]


SIGNALS = [signal.SIGINT, signal.SIGTERM, signal.SIGKILL]
# how each signal ends a stage: (exit code, its one line); SIGKILL cannot be caught
ENDINGS = {signal.SIGINT: (130, "interrupted"), signal.SIGTERM: (143, "terminated"), signal.SIGKILL: (-9, None)}


def kill_when(process: subprocess.Popen, ready, signum=signal.SIGKILL, folder: Path | None = None,
              timeout_s: float = 600) -> None:
    """Send `signum` to the process group of `process` as soon as ready() holds (while it still
    runs); a caught signal must end it with its one line and code, leaving no temporary in `folder`."""
    deadline = time.monotonic() + timeout_s
    while not ready():
        assert process.poll() is None, f"finished before it could be killed: {process.stderr.read()[-2000:]}"
        assert time.monotonic() < deadline
        time.sleep(0.02)
    os.killpg(process.pid, signum)
    err = process.communicate(timeout=300)[1]
    code, line = ENDINGS[signum]
    assert process.returncode == code, err[-3000:]
    if line is not None:
        no_traceback(err)
        assert err.strip().endswith(f": {line}"), err[-3000:]
        if folder is not None:
            assert not [p for p in folder.rglob("*") if TEMPORARY.match(p.name)]


def holds_lock(folder: Path, process: subprocess.Popen):
    """The process has its output folder: it is past start-up and at work."""
    lock = folder / ".lock"
    return lambda: lock.exists() and f"PID {process.pid}:" in lock.read_text()


def same_bytes(a: Path, b: Path, names):
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


# Each stage's command (but its --out) and the folder of one uninterrupted run of it, made
# once for the three signals.


@pytest.fixture(scope="module")
def mill_whole(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mill")
    kin = synthetic_mill_kinematics().save(tmp / "kinematics.npz", "synthetic")
    # small, but its loop outlasts the first checkpoint (at the first whole revolution) by far more
    # than the 20 ms the kill waits between looks
    params = {"M": 16, "revolutions": 6.0, "output_revolutions": [0, 3, 6], "n_tracers": 6, "frames_per_revolution": 1}
    (tmp / "params.json").write_text(json.dumps({"mill": params}))
    command = [sys.executable, "-m", "hetmill", "mill", "--params", str(tmp / "params.json"), "--kinematics", str(kin),
               "--quiet", "--no-animation", "--out"]
    run(command + [str(tmp / "whole")])
    return command, tmp / "whole"


@pytest.fixture(scope="module")
def kinematics_whole(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("kinematics")
    fields = save_fields(rigid_rotation_fields(radius=0.5, omega=1.0, cells=120), tmp / "fields.npz", "rigid")
    command = [sys.executable, "-m", "hetmill.kinematics", str(fields), "--n-streamlines", "12",
               "--steps-per-revolution", "150", "--out"]
    run(command + [str(tmp / "whole")])
    return command, tmp / "whole"


@pytest.fixture(scope="module")
def fields_whole(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fields")
    dem = tmp / "dem"
    fake_dem_run(dem)
    command = [sys.executable, "-m", "coarse_grain", str(dem / "dump" / "particles.dump"), "--summary",
               str(dem / "dem_summary.json"), "--out"]
    run(command + [str(tmp / "whole")])
    return command, tmp / "whole"


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_mill_killed_after_a_checkpoint_resumes_to_the_same_result(tmp_path, mill_whole, signum):
    command, whole = mill_whole
    killed = tmp_path / "killed"
    process = start(command + [str(killed)])
    kill_when(process, lambda: (killed / "checkpoint.npz").exists(), signum, killed)
    assert not (killed / "summary.json").exists()
    run(command + [str(killed)])  # the same command: resumes from the checkpoint
    same_bytes(whole, killed, ["psd.csv", "tracers.csv", "d50_field.vtp"])


# its fixture is taken by name at run time, which the grouping of tests/conftest.py cannot see:
# the group is named here, so that each uninterrupted run is made once
@pytest.mark.xdist_group("test_kill_rerun")
@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
@pytest.mark.parametrize("stage, compared", [("kinematics_whole", ["kinematics.npz", "report.json"]),
                                             ("fields_whole", ["fields.npz"])], ids=["kinematics", "coarse-graining"])
def test_a_stage_killed_mid_run_reruns_to_the_same_file(tmp_path, request, stage, compared, signum):
    command, whole = request.getfixturevalue(stage)
    killed = tmp_path / "killed"
    process = start(command + [str(killed)])
    kill_when(process, holds_lock(killed, process), signum, killed)
    run(command + [str(killed)])
    same_bytes(whole, killed, compared)


@pytest.mark.liggghts
@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts not installed (make liggghts)")
def test_dem_stopped_by_each_signal_reruns_to_the_same_dump_and_summary(tmp_path):
    """One DEM folder stopped three times, at three moments: SIGINT as soon as the run holds
    its folder, SIGTERM once LIGGGHTS reports its first steps, SIGKILL while it writes the
    dump; the fourth start finishes it (one killed run's cost more than an uninterrupted one)."""
    mill = short_test_mill(yaml.safe_load((REPO / "config" / "ci.yaml").read_text())["mills"]["test_mill"])
    (tmp_path / "params.json").write_text(json.dumps({"mill": {**mill, "name": "test_mill"}}))

    def dem(folder: Path) -> list:
        return [sys.executable, "-m", "liggghts_inputs", "prepare", "--params", str(tmp_path / "params.json"),
                str(folder)], [sys.executable, "-m", "liggghts_inputs", "run", str(folder)]

    for step in dem(tmp_path / "whole"):
        run(step)
    killed = tmp_path / "killed"
    prepare, liggghts = dem(killed)
    run(prepare)
    dump = killed / "dump" / "particles.dump"
    screen = killed / "screen.liggghts"
    moments = {signal.SIGINT: lambda process: holds_lock(killed, process)(),
               signal.SIGTERM: lambda process: screen.exists() and "Step" in screen.read_text(errors="replace"),
               signal.SIGKILL: lambda process: dump.exists() and dump.stat().st_size > 0}  # LIGGGHTS writes the dump
    for signum, moment in moments.items():
        process = start(liggghts)
        kill_when(process, lambda: moment(process), signum, killed)
        assert not (killed / "dem_summary.json").exists()
        if signum != signal.SIGKILL:  # caught: LIGGGHTS was stopped with it, and its half dump removed
            assert not dump.exists()
    run(liggghts)
    same_bytes(tmp_path / "whole", killed, ["dump/particles.dump"])
    timing = ("wall_time_s", "liggghts_loop_time_s", "particle_steps_per_s", "format_record")
    whole, again = (json.loads((folder / "dem_summary.json").read_text()) for folder in (tmp_path / "whole", killed))
    assert {k: v for k, v in whole.items() if k not in timing} == {k: v for k, v in again.items() if k not in timing}
