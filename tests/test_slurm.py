"""The SLURM profile on a real single-node SLURM cluster (Debian's slurm-wlm + munge) on loopback.

The fixture starts munged, slurmctld and slurmd (state, logs and the munge key in a
temporary folder; slurm.conf at /etc/slurm/slurm.conf, the one place srun inside a job
finds it) and stops them again. The CI mill run of config/ci.yaml, on a cut-down test mill,
goes through `snakemake --profile profiles/slurm` once for both tests: LIGGGHTS as an MPI job
of two tasks (mpirun -np 2), the fields, the kinematics and the solver each on the CPUs its
rule declares. One test checks the outputs and that SLURM ran every job, the other that a
local re-run of the solver gives the same d50.
Needs root and `make slurm` (apt-get install slurm-wlm munge); fails, not skips, without them.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from liggghts_inputs.parameters import MillParameters
from liggghts_inputs.prepare import LOG_NAME, run_folder_name
from tests.conftest import short_test_mill

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).with_name("snakemake")
SLURM_CONF = Path("/etc/slurm/slurm.conf")
MARKER = "# written by hetmill tests/test_slurm.py"
PARTITION = "hetmill_test"
NODE = "hetmill-node"
PROGRAMS = ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo", "scontrol", "scancel")

pytestmark = [pytest.mark.slurm, pytest.mark.slow, pytest.mark.liggghts]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def node_hardware() -> dict:
    """CPUs and RealMemory (MB) as slurmd detects them: a node configured above them is drained."""
    line = subprocess.run(["slurmd", "-C"], capture_output=True, text=True, check=True).stdout.splitlines()[0]
    fields = dict(item.split("=", 1) for item in line.split())
    return {"cpus": int(fields["CPUs"]), "memory_mb": int(fields["RealMemory"])}


def slurm_conf(folder: Path, hardware: dict, munge_socket: Path) -> str:
    host = socket.gethostname().split(".")[0]
    return f"""{MARKER} (pid {os.getpid()}); removed when the test ends
ClusterName=hetmilltest
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={munge_socket}
StateSaveLocation={folder}/state
SlurmdSpoolDir={folder}/spool
SlurmctldPidFile={folder}/slurmctld.pid
SlurmdPidFile={folder}/slurmd.pid
SlurmctldLogFile={folder}/slurmctld.log
SlurmdLogFile={folder}/slurmd.log
# no cgroups in this container: track job processes through /proc, no CPU binding
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
# finished jobs stay visible to squeue (there is no slurmdbd, so no sacct) for 10 minutes
MinJobAge=600
NodeName={NODE} NodeHostname={host} NodeAddr=127.0.0.1 CPUs={hardware['cpus']} RealMemory={hardware['memory_mb']} State=UNKNOWN
PartitionName={PARTITION} Nodes={NODE} Default=NO MaxTime=INFINITE State=UP
"""


def claim_slurm_conf():
    """Refuse to overwrite a slurm.conf that is not ours, or ours of a test still running."""
    if not SLURM_CONF.exists():
        return
    text = SLURM_CONF.read_text()
    if MARKER not in text:
        pytest.fail(f"{SLURM_CONF} exists and was not written by this test: not overwriting a real "
                    "SLURM configuration (run the test on a machine without one)")
    owner = re.search(r"\(pid (\d+)\)", text)
    if owner and Path(f"/proc/{owner.group(1)}").exists() and int(owner.group(1)) != os.getpid():
        pytest.fail(f"{SLURM_CONF}: another test cluster is running (pid {owner.group(1)})")


def poll(condition, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.25)
    return False


def wait_for(condition, timeout_s: float, what: str, logs: list[Path]):
    if poll(condition, timeout_s):
        return
    tails = "\n".join(f"--- {log}\n" + "\n".join(log.read_text(errors="replace").splitlines()[-15:])
                      for log in logs if log.exists())
    pytest.fail(f"SLURM test cluster: {what} not within {timeout_s:.0f} s\n{tails}")


def node_state() -> str:
    done = subprocess.run(["sinfo", "-h", "-N", "-p", PARTITION, "-o", "%T"], capture_output=True, text=True)
    return done.stdout.strip() if done.returncode == 0 else ""


def stop(process: subprocess.Popen):
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@pytest.fixture(scope="module")
def slurm_cluster(tmp_path_factory):
    """A one-node cluster: partition PARTITION of node NODE with this machine's CPUs and memory."""
    missing = [program for program in PROGRAMS if shutil.which(program) is None]
    if missing:
        pytest.fail(f"SLURM not installed (missing {', '.join(missing)}): run `make slurm` "
                    "(apt-get install slurm-wlm munge)")
    if os.geteuid() != 0:
        pytest.fail("the SLURM test cluster runs slurmd and slurmctld as root (SlurmUser=root)")
    claim_slurm_conf()
    folder = tmp_path_factory.mktemp("slurm_cluster")
    for sub in ("state", "spool"):
        (folder / sub).mkdir()
    munge = folder / "munge"
    munge.mkdir(mode=0o711)  # munged wants its socket folder not writable by others
    subprocess.run(["mungekey", "--create", "--keyfile", str(munge / "munge.key")], check=True)
    munge_socket = munge / "munge.socket"
    hardware = node_hardware()
    SLURM_CONF.parent.mkdir(parents=True, exist_ok=True)
    SLURM_CONF.write_text(slurm_conf(folder, hardware, munge_socket))
    logs = [folder / "munged.log", folder / "slurmctld.log", folder / "slurmd.log", folder / "daemons.out"]
    daemons = []
    out = open(folder / "daemons.out", "w")
    try:
        daemons.append(subprocess.Popen(
            ["munged", "--foreground", "--force", f"--socket={munge_socket}",
             f"--key-file={munge / 'munge.key'}", f"--pid-file={munge / 'munged.pid'}",
             f"--seed-file={munge / 'munged.seed'}", f"--log-file={folder / 'munged.log'}"],
            stdout=out, stderr=subprocess.STDOUT))
        wait_for(munge_socket.exists, 10, "munged socket", logs)
        daemons.append(subprocess.Popen(["slurmctld", "-D"], stdout=out, stderr=subprocess.STDOUT))
        daemons.append(subprocess.Popen(["slurmd", "-D", "-N", NODE], stdout=out, stderr=subprocess.STDOUT))
        wait_for(lambda: node_state() == "idle", 30, f"node {NODE} idle", logs)
        yield {"partition": PARTITION, "folder": folder, **hardware}
    finally:
        if len(daemons) == 3 and all(process.poll() is None for process in daemons):
            # jobs left by a failed test: cancel them so that no slurmstepd outlives slurmd
            subprocess.run(["scancel", "--partition", PARTITION], capture_output=True)
            poll(lambda: subprocess.run(["squeue", "-h", "-t", "PD,R,CG"], capture_output=True,
                                        text=True).stdout.strip() == "", 30)
        for process in reversed(daemons):
            stop(process)
        out.close()
        if SLURM_CONF.exists() and MARKER in SLURM_CONF.read_text():
            SLURM_CONF.unlink()


def squeue_jobs() -> dict[str, dict]:
    """Every job the controller still knows (MinJobAge keeps finished ones): id -> fields."""
    done = subprocess.run(["squeue", "-h", "-t", "all", "-o", "%i|%k|%T|%C|%P"],
                          capture_output=True, text=True, check=True)
    jobs = {}
    for line in done.stdout.splitlines():
        job_id, comment, state, cpus, partition = line.split("|")
        jobs[job_id] = {"comment": comment, "state": state, "cpus": int(cpus), "partition": partition}
    return jobs


CI_CONFIG = REPO / "config" / "ci.yaml"


@pytest.fixture(scope="module")
def slurm_chain(slurm_cluster, tmp_path_factory):
    """The CI mill run of config/ci.yaml and all it needs (DEM, fields, kinematics, solver), on
    SLURM through the profile, once for the module's tests, on a cut-down test mill whose DEM is
    an MPI job of two tasks. config/ci.yaml is merged into config/config.yaml here, not
    --replace-workflow-config: Snakemake 9.13 does not pass that flag on to the jobs, which would
    then see another config."""
    assert slurm_cluster["cpus"] >= 2, "the MPI job asks for two tasks"
    tmp_path = tmp_path_factory.mktemp("slurm_chain")
    config = yaml.safe_load(CI_CONFIG.read_text())
    mill = short_test_mill(config["mills"]["test_mill"])
    run = next(iter(config["runs"]))
    results = tmp_path / "results"
    config.update(results_dir=str(results), mills={"slurm_mill": mill},
                  runs={run: dict(config["runs"][run], source="slurm_mill")},
                  dem={"threads": 2, "targets": ["slurm_mill"]})
    configfile = tmp_path / "ci.yaml"
    configfile.write_text(yaml.safe_dump(config))
    dry = subprocess.run([str(SNAKEMAKE), "-n", "--configfile", str(configfile)], cwd=REPO,
                         capture_output=True, text=True, timeout=300)
    assert dry.returncode == 0, dry.stdout + dry.stderr
    (summary_file,) = {Path(path) for path in re.findall(rf"(\S*/mill/{run}-[0-9a-f]{{8}}/summary\.json)", dry.stdout)}
    target = ["--configfile", str(configfile), "--", str(summary_file)]
    slurm_logs = tmp_path / "slurm_logs"
    env = dict(os.environ, HETMILL_SLURM_PARTITION=slurm_cluster["partition"])
    on_slurm = subprocess.run([str(SNAKEMAKE), "--profile", str(REPO / "profiles" / "slurm"),
                               # this cluster has no slurmdbd, so no sacct; a short first status query
                               "--slurm-status-command", "squeue", "--slurm-init-seconds-before-status-checks", "2",
                               "--slurm-logdir", str(slurm_logs), "--slurm-keep-successful-logs", *target],
                              cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    output = on_slurm.stdout + on_slurm.stderr
    assert on_slurm.returncode == 0, output[-4000:]
    return {"output": output, "target": target, "summary_file": summary_file, "slurm_logs": slurm_logs,
            "dem_folder": results / "dem" / run_folder_name(MillParameters.from_config("slurm_mill", mill)),
            "slurm_summary": json.loads(summary_file.read_text())}


def test_every_job_of_the_chain_runs_on_slurm_and_the_dem_as_two_mpi_tasks(slurm_cluster, slurm_chain):
    summary = json.loads((slurm_chain["dem_folder"] / "dem_summary.json").read_text())
    assert summary["threads"] == 2 and summary["settled_before_sampling"]
    # LIGGGHTS itself ran as two MPI processes
    assert re.search(r"(2 by 1|1 by 2) by 1 MPI processor grid", (slurm_chain["dem_folder"] / LOG_NAME).read_text())

    # Every job went through SLURM: the ids snakemake reports are jobs the controller ran, on
    # the partition the profile took from HETMILL_SLURM_PARTITION (this cluster has no default one).
    output = slurm_chain["output"]
    submitted = {rule: (job_id, Path(log)) for job_id, log, rule in
                 re.findall(r"submitted with SLURM jobid (\d+) \(log: (\S*/rule_(\w+)/\S*\.log)\)", output)}
    # the threads each rule declares (the DEM's as MPI tasks, the rest as CPUs of one task)
    cpus = {"dem_run": 2, "coarse_grain": 2, "kinematics_fields": 1, "mill_run": 1}
    assert set(submitted) == set(cpus), output[-4000:]
    jobs = squeue_jobs()
    for rule, (job_id, log) in submitted.items():
        job = jobs[job_id]
        assert job["state"] == "COMPLETED" and rule in job["comment"]
        assert job["partition"] == slurm_cluster["partition"]
        assert job["cpus"] == cpus[rule], rule
        # the job's own log, written by snakemake inside the allocation
        assert log.is_relative_to(slurm_chain["slurm_logs"]) and f"localrule {rule}:" in log.read_text()
    details = subprocess.run(["scontrol", "show", "job", submitted["dem_run"][0]], capture_output=True,
                             text=True, check=True).stdout
    assert "NumTasks=2" in details and "NumNodes=1" in details


def test_the_slurm_mill_run_again_locally_gives_the_same_d50(slurm_chain):
    """The same solver run locally, on the same DEM, fields and kinematics, with the same seed."""
    local = subprocess.run([str(SNAKEMAKE), "--cores", "2", "--forcerun", "mill_run", *slurm_chain["target"]],
                           cwd=REPO, capture_output=True, text=True, timeout=900)
    output = local.stdout + local.stderr
    assert local.returncode == 0, output[-4000:]
    assert re.findall(r"^(?:local)?rule (\w+):", output, flags=re.M) == ["mill_run"]  # nothing upstream re-ran
    local_summary = json.loads(slurm_chain["summary_file"].read_text())
    assert local_summary["d50_mm"] == slurm_chain["slurm_summary"]["d50_mm"] > 0
    assert local_summary["product_d50_mm"] == slurm_chain["slurm_summary"]["product_d50_mm"]
