"""A stage killed mid-run (SIGKILL to its process group, by PID) and run again with the
same command gives byte-identical final outputs to an uninterrupted run: the DEM (real
LIGGGHTS on the test mill), the coarse-graining, the kinematics and the mill (which
resumes from its checkpoint). docs/robustness.md describes the recovery."""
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
from hetmill.kinematics.drum import rigid_rotation_fields
from tests.conftest import synthetic_mill_kinematics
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


def kill_when(process: subprocess.Popen, ready, timeout_s: float = 600) -> None:
    """SIGKILL the process group of `process` as soon as ready() holds (while it still runs)."""
    deadline = time.monotonic() + timeout_s
    while not ready():
        assert process.poll() is None, f"finished before it could be killed: {process.stderr.read()[-2000:]}"
        assert time.monotonic() < deadline
        time.sleep(0.02)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    assert process.returncode == -signal.SIGKILL


def holds_lock(folder: Path, process: subprocess.Popen):
    """The process has its output folder: it is past start-up and at work."""
    lock = folder / ".lock"
    return lambda: lock.exists() and f"PID {process.pid}:" in lock.read_text()


def same_bytes(a: Path, b: Path, names):
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_mill_killed_after_a_checkpoint_resumes_to_the_same_result(tmp_path):
    kin = synthetic_mill_kinematics().save(tmp_path / "kinematics.npz", "synthetic")
    params = {"M": 64, "revolutions": 12.0, "output_revolutions": [0, 6, 12], "n_tracers": 6, "frames_per_revolution": 1}
    (tmp_path / "params.json").write_text(json.dumps({"mill": params}))
    command = [sys.executable, "-m", "hetmill", "mill", "--params", str(tmp_path / "params.json"), "--kinematics", str(kin),
               "--quiet", "--no-animation", "--out"]
    run(command + [str(tmp_path / "whole")])
    killed = tmp_path / "killed"
    process = start(command + [str(killed)])
    kill_when(process, lambda: (killed / "checkpoint.npz").exists())
    assert not (killed / "summary.json").exists()
    run(command + [str(killed)])  # the same command: resumes from the checkpoint
    same_bytes(tmp_path / "whole", killed, ["psd.csv", "tracers.csv", "d50_field.vtp"])


def test_kinematics_killed_mid_run_reruns_to_the_same_file(tmp_path):
    fields = save_fields(rigid_rotation_fields(radius=0.5, omega=1.0, cells=120), tmp_path / "fields.npz", "rigid")
    command = [sys.executable, "-m", "hetmill.kinematics", str(fields), "--n-streamlines", "12",
               "--steps-per-revolution", "150", "--out"]
    run(command + [str(tmp_path / "whole")])
    killed = tmp_path / "killed"
    process = start(command + [str(killed)])
    kill_when(process, holds_lock(killed, process))
    run(command + [str(killed)])
    same_bytes(tmp_path / "whole", killed, ["kinematics.npz", "report.json"])


def test_coarse_graining_killed_mid_run_reruns_to_the_same_file(tmp_path):
    dem = tmp_path / "dem"
    fake_dem_run(dem)
    command = [sys.executable, "-m", "coarse_grain", str(dem / "dump" / "particles.dump"), "--summary",
               str(dem / "dem_summary.json"), "--out"]
    run(command + [str(tmp_path / "whole")])
    killed = tmp_path / "killed"
    process = start(command + [str(killed)])
    kill_when(process, holds_lock(killed, process))
    run(command + [str(killed)])
    same_bytes(tmp_path / "whole", killed, ["fields.npz"])


@pytest.mark.liggghts
@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts not installed (make liggghts)")
def test_dem_killed_mid_run_reruns_to_the_same_dump_and_summary(tmp_path):
    mill = yaml.safe_load((REPO / "config" / "ci.yaml").read_text())["mills"]["test_mill"]
    (tmp_path / "params.json").write_text(json.dumps({"mill": {**mill, "name": "test_mill"}}))

    def dem(folder: Path) -> list:
        return [sys.executable, "-m", "liggghts_inputs", "prepare", "--params", str(tmp_path / "params.json"),
                str(folder)], [sys.executable, "-m", "liggghts_inputs", "run", str(folder)]

    for step in dem(tmp_path / "whole"):
        run(step)
    killed = tmp_path / "killed"
    prepare, liggghts = dem(killed)
    run(prepare)
    process = start(liggghts)
    dump = killed / "dump" / "particles.dump"
    kill_when(process, lambda: dump.exists() and dump.stat().st_size > 0)  # LIGGGHTS is writing the dump
    assert not (killed / "dem_summary.json").exists()
    run(liggghts)
    same_bytes(tmp_path / "whole", killed, ["dump/particles.dump"])
    timing = ("wall_time_s", "liggghts_loop_time_s", "particle_steps_per_s", "format_record")
    whole, again = (json.loads((folder / "dem_summary.json").read_text()) for folder in (tmp_path / "whole", killed))
    assert {k: v for k, v in whole.items() if k not in timing} == {k: v for k, v in again.items() if k not in timing}
