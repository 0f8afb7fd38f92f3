"""Run LIGGGHTS in a prepared folder, follow its thermo output, catch failures, summarise.

On an error LIGGGHTS calls MPI_Abort and piped or buffered output can lose the message,
so the runner reads the `-log` file and a line-buffered copy of the screen output
(`screen.liggghts`) for ERROR lines.
Every failure raises LiggghtsError naming the log path.
"""
from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hetmill.common import stage_file
from hetmill.common.dump import iter_frames
from hetmill.common.progress import progress_bar

from .parameters import MillParameters
from .power import dem_power, power_comparison
from .prepare import DUMP_RELATIVE, INPUT_NAME, LOG_NAME

SCREEN_NAME = "screen.liggghts"
SUMMARY_NAME = "dem_summary.json"
SUMMARY_KIND = "DEM summary"  # its format record's kind (hetmill.common.stage_file)
# Order of `thermo_style custom` in in.mill.template (LIGGGHTS truncates the header names).
THERMO_COLUMNS = ("step", "atoms", "ke", "rotational_ke", "com_x", "com_y", "torque_z", "cpu")
# Blocks of this fraction of a revolution: long enough to average the ripple of a few lifter
# passages (3 in the AG mill), short enough to place the end of the start-up transient.
SETTLE_BLOCK_REVOLUTIONS = 0.125


class LiggghtsError(RuntimeError):
    pass


@dataclass
class Thermo:
    """Thermo rows of all `run` commands of a log, in order."""
    rows: np.ndarray          # (n, len(THERMO_COLUMNS))
    loop_time_s: float        # sum of the 'Loop time' of completed runs

    def column(self, name: str) -> np.ndarray:
        return self.rows[:, THERMO_COLUMNS.index(name)]


def parse_log(log_path: Path) -> tuple[Thermo, list[str]]:
    """Thermo table and the ERROR lines of a LIGGGHTS log (possibly of a run still going)."""
    rows, errors, loop_time = [], [], 0.0
    in_table = False
    text = log_path.read_text(errors="replace") if log_path.exists() else ""
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("ERROR"):
            errors.append(stripped)
        if stripped.startswith("Step") and "Atoms" in stripped:
            in_table = True
            continue
        if stripped.startswith("Loop time of"):
            in_table = False
            loop_time += float(stripped.split()[3])
            continue
        if in_table:
            fields = stripped.split()
            if len(fields) == len(THERMO_COLUMNS):
                try:
                    rows.append([float(f) for f in fields])
                except ValueError:
                    pass  # an INFO/WARNING line inside the table
    table = np.array(rows, dtype=float).reshape(-1, len(THERMO_COLUMNS))
    # A run repeats the last step of the previous one, recomputed at its set-up; keep that
    # one (compute com takes the group mass at set-up, so the earlier row can be stale).
    repeated_next = np.append(table[1:, 0] == table[:-1, 0], False)[:len(table)]
    table = table[~repeated_next]
    return Thermo(table, loop_time), errors


def liggghts_command(threads: int, binary: str = "liggghts") -> list[str]:
    serial = [binary, "-in", INPUT_NAME, "-log", LOG_NAME]
    if shutil.which("stdbuf"):
        # An error on one process ends in MPI_Abort without flushing the log; a line-buffered
        # screen keeps the ERROR line in screen.liggghts.
        serial = ["stdbuf", "-oL", "-eL"] + serial
    if threads <= 1:
        return serial
    return ["mpirun", "-np", str(threads)] + serial


# how long an interrupted stage waits for LIGGGHTS to stop on SIGTERM before it kills it
TERMINATE_WAIT_S = 60.0


def _environment() -> dict:
    # LIGGGHTS runs on the CPUs of this node only (mpirun -np N, or one process). Inside a
    # SLURM job (profiles/slurm) the job's variables would make Open MPI either take a lone
    # process for one started by srun without PMI (MPI_Init fails) or look for an allocation
    # that the executor plugin's job step has half removed (mpirun fails): drop them all.
    env = {name: value for name, value in os.environ.items() if not name.startswith("SLURM_")}
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        # Open MPI refuses to start as root without both variables.
        env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    return env


def run_liggghts(folder: str | Path, params: MillParameters, threads: int = 1,
                 binary: str = "liggghts", show_progress: bool = True) -> dict:
    """Run in.mill in `folder`, check it, write dem_summary.json and return the summary."""
    folder = Path(folder).resolve()
    log_path = folder / LOG_NAME
    command = liggghts_command(threads, binary)
    for program in {command[0], binary}:
        if shutil.which(program) is None:
            raise LiggghtsError(f"'{program}' not found on PATH: install LIGGGHTS (make liggghts); "
                                f"nothing was run, the log would be {log_path}")
    if not (folder / INPUT_NAME).exists():
        raise LiggghtsError(f"{folder / INPUT_NAME} missing: prepare the run folder first")
    for stale in (log_path, folder / DUMP_RELATIVE):
        stale.unlink(missing_ok=True)
    total_steps = params.runup_steps + params.sampling_steps
    start = time.perf_counter()
    with open(folder / SCREEN_NAME, "w") as screen:
        process = subprocess.Popen(command, cwd=folder, stdout=screen, stderr=subprocess.STDOUT,
                                   env=_environment())
        label = f"DEM {params.name} ({threads} proc) steps"
        with progress_bar(total_steps, label, enabled=show_progress, min_interval_s=1.0) as bar:
            try:
                while process.poll() is None:
                    time.sleep(1.0)
                    if show_progress:
                        # The screen copy is line-buffered; the log file is written in blocks.
                        thermo, _ = parse_log(folder / SCREEN_NAME)
                        if len(thermo.rows):
                            bar.update(thermo.rows[-1, 0] - bar.n)
            except BaseException:
                # interrupted (Ctrl-C, SIGTERM): LIGGGHTS stops too, and its half-written dump and the
                # restart file it writes when terminated go (the logs stay, to show how far it came);
                # a rerun starts the run afresh
                process.terminate()
                try:
                    process.wait(timeout=TERMINATE_WAIT_S)
                except subprocess.TimeoutExpired:
                    # LIGGGHTS' own SIGTERM handler (it writes that restart file) can hang on a lock
                    # when the signal lands in the wrong place (seen at the first step): the stage
                    # must still end
                    process.kill()
                    process.wait()
                for partial in [folder / DUMP_RELATIVE, *folder.glob("restart_forced_liggghts_*.data")]:
                    partial.unlink(missing_ok=True)
                raise
            thermo, errors = parse_log(log_path)
            errors += [line.strip() for line in (folder / SCREEN_NAME).read_text(errors="replace").splitlines()
                       if line.startswith("ERROR")]
            if len(thermo.rows):
                bar.update(thermo.rows[-1, 0] - bar.n)
    wall_time = time.perf_counter() - start
    check_run(folder, params, process.returncode, thermo, errors)
    settle = settle_analysis(thermo, params)
    summary = build_summary(folder, params, thermo, settle, wall_time, threads)
    write_summary(folder, params, summary)
    if not settle["settled"]:
        raise LiggghtsError(
            f"mill '{params.name}': not steady before sampling (settled at revolution "
            f"{settle['settle_revolution']:.2f}, sampling from revolution {params.runup_revolutions}, "
            f"window steady: {settle['sampling_window_steady']}): increase runup_revolutions "
            f"(summary {folder / SUMMARY_NAME}, log {log_path})")
    return summary


def write_summary(folder: Path, params: MillParameters, summary: dict) -> Path:
    """dem_summary.json, atomic, with its format record: inputs hash = the mill's parameters."""
    return stage_file.write_json(folder / SUMMARY_NAME, summary, SUMMARY_KIND,
                                 stage_file.inputs_hash(dataclasses.asdict(params)))


def read_summary(folder: str | Path) -> dict:
    """The checked dem_summary.json of a run folder (ValueError naming the file)."""
    return stage_file.read_json(Path(folder) / SUMMARY_NAME, SUMMARY_KIND)[0]


def _summary_power(summary_path: str | Path) -> tuple[dict, dict]:
    """(summary, its power record) of a checked dem_summary.json; ValueError naming the file
    when it has no power."""
    path = Path(summary_path)
    summary = stage_file.read_json(path, SUMMARY_KIND)[0]
    if summary.get("power") is None:
        raise ValueError(f"{path} has no power (a DEM run without the shell torque: rerun the DEM)")
    return summary, summary["power"]


def mill_net_power_kw(summary_path: str | Path) -> float | None:
    """The whole mill's net power (kW) of a checked dem_summary.json; None when the summary has
    the power per metre only (the mill has no length_m). ValueError naming the file when it
    has no power at all."""
    power = _summary_power(summary_path)[1]
    return None if power.get("net_power_kw_mill") is None else float(power["net_power_kw_mill"])


def charge_power_per_mass_w_kg(summary_path: str | Path) -> float:
    """The charge's net power per mass (W/kg = kW/t) of a checked dem_summary.json: the net power
    per metre of mill over the charge per metre, so it holds for any mill length. ValueError naming
    the file when it has no power."""
    summary, power = _summary_power(summary_path)
    return float(power["net_power_kw_per_m"]) / float(summary["charge_mass_t_per_m"])


def check_run(folder: Path, params: MillParameters, returncode: int, thermo: Thermo,
              errors: list[str]):
    """Raise LiggghtsError for a failed exit, lost atoms, a short run or a short dump."""
    log_path = folder / LOG_NAME
    if returncode != 0 or errors:
        reason = errors[-1] if errors else f"no ERROR line in the log; see {folder / SCREEN_NAME}"
        raise LiggghtsError(f"LIGGGHTS failed (exit code {returncode}): {reason} (log {log_path})")
    expected_steps = params.runup_steps + params.sampling_steps
    if not len(thermo.rows) or thermo.rows[-1, 0] != expected_steps:
        last = int(thermo.rows[-1, 0]) if len(thermo.rows) else 0
        raise LiggghtsError(f"LIGGGHTS stopped at step {last} of {expected_steps} (log {log_path})")
    atoms = thermo.column("atoms")[thermo.column("step") > 0]
    if atoms.min() != params.particle_count or atoms.max() != params.particle_count:
        raise LiggghtsError(f"atom count went from {params.particle_count} to {int(atoms.min())}: "
                            f"rocks were lost or not all inserted (log {log_path})")
    dump_path = folder / DUMP_RELATIVE
    expected_frames = params.sampling_steps // params.steps_between_frames + 1
    try:
        frames = [(f.timestep, f.n_atoms) for f in iter_frames(dump_path, columns=["id"])] if dump_path.exists() else []
        timesteps, counts = [t for t, _ in frames], [n for _, n in frames]
    except ValueError as error:
        raise LiggghtsError(f"dump is broken: {error} (log {log_path})") from error
    if len(timesteps) != expected_frames or (timesteps and timesteps[-1] != expected_steps):
        raise LiggghtsError(f"{dump_path} has {len(timesteps)} frames, expected {expected_frames} "
                            f"up to step {expected_steps}: the dump stopped early (log {log_path})")
    if set(counts) != {params.particle_count}:
        raise LiggghtsError(f"{dump_path}: frames hold {sorted(set(counts))} atoms, expected "
                            f"{params.particle_count} (log {log_path})")


def settle_analysis(thermo: Thermo, params: MillParameters) -> dict:
    """Revolution from which kinetic energy and centre of mass stay within the bands of the sampling window.

    The thermo series is cut into blocks of SETTLE_BLOCK_REVOLUTIONS counted back from the start
    of sampling. The reference is the sampling window: a block is in band if its mean kinetic
    energy is within settle_ke_tolerance x the window's mean kinetic energy of that mean, and
    its centre of mass within settle_com_tolerance x R of the window's. The charge has settled
    at the start of the first block after which every block is in band; the run is steady if
    that is no later than the start of sampling and the two halves of the window also agree
    within the same bands.
    """
    steps = thermo.column("step")
    keep = steps > 0  # step 0 is before insertion
    revolutions = steps[keep] / params.steps_per_revolution
    sampling_start_revolution = params.runup_steps / params.steps_per_revolution
    # Blocks counted from the start of sampling: block >= 0 is the sampling window.
    block = np.floor((revolutions - sampling_start_revolution) / SETTLE_BLOCK_REVOLUTIONS - 1e-9).astype(int)
    in_window = block >= 0
    window_middle = 0.5 * (revolutions[in_window].min() + revolutions[in_window].max())
    series = {"ke": (thermo.column("ke")[keep], params.settle_ke_tolerance, True),
              "com_x": (thermo.column("com_x")[keep], params.settle_com_tolerance * params.radius_m, False),
              "com_y": (thermo.column("com_y")[keep], params.settle_com_tolerance * params.radius_m, False)}
    block_ids = np.unique(block)
    in_band = np.ones(len(block_ids), dtype=bool)
    window_steady = True
    bands = {}
    for name, (values, tolerance, relative) in series.items():
        means = np.array([values[block == b].mean() for b in block_ids])
        reference = means[block_ids >= 0].mean()
        half_width = tolerance * abs(reference) if relative else tolerance
        in_band &= np.abs(means - reference) <= half_width
        window = values[in_window]
        drift = abs(window[revolutions[in_window] > window_middle].mean()
                    - window[revolutions[in_window] <= window_middle].mean())
        window_steady &= bool(drift <= half_width)
        bands[name] = {"sampling_mean": float(reference), "band_half_width": float(half_width),
                       "window_half_difference": float(drift)}
    out_of_band = np.nonzero(~in_band)[0]
    first_settled = out_of_band[-1] + 1 if len(out_of_band) else 0
    if first_settled < len(block_ids):
        settle_block = block_ids[first_settled]
        settle_revolution = float(max(0.0, sampling_start_revolution + settle_block * SETTLE_BLOCK_REVOLUTIONS))
    else:
        settle_block, settle_revolution = 1, float("inf")
    return {"settle_revolution": settle_revolution,
            "settled": bool(settle_block <= 0 and window_steady),
            "sampling_window_steady": window_steady,
            "block_revolutions": SETTLE_BLOCK_REVOLUTIONS,
            "bands": bands}


def build_summary(folder: Path, params: MillParameters, thermo: Thermo, settle: dict,
                  wall_time_s: float, threads: int) -> dict:
    first = next(iter_frames(folder / DUMP_RELATIVE))
    total_steps = params.runup_steps + params.sampling_steps
    dt = params.timestep_s
    charge_mass_kg = float(first.columns["mass"].sum())
    power = dem_power(thermo, params)
    power["comparison"] = power_comparison(params, power, charge_mass_kg, settle["bands"]["com_x"]["sampling_mean"])
    return {
        "mill": params.name,
        "diameter_m": params.diameter_m,
        "radius_m": params.radius_m,
        "slab_thickness_m": params.slab_thickness_m,
        "speed_rpm": params.speed_rpm,
        "critical_speed_rpm": params.critical_speed_rpm,
        "omega_rad_s": params.omega_rad_s,
        "rho_m_kg_m3": params.rho_m_kg_m3,
        "fill_fraction": params.fill_fraction,
        "lifters": {"count": params.lifter_count, "height_m": params.lifter_height_m,
                    "width_m": params.lifter_width_m, "face_angle_deg": params.lifter_face_angle_deg},
        "particle_count": params.particle_count,
        "total_particle_mass_kg": charge_mass_kg,
        "charge_mass_t_per_m": charge_mass_kg / params.slab_thickness_m * 1e-3,
        "power": power,
        "torque_note": "torque_z of the thermo table and torque.txt: rocks on shell + lifters about the "
                       "mill axis, N m, mean over each frame interval; net power = -torque_z x omega",
        "mean_particle_diameter_m": float(2 * first.columns["radius"].mean()),
        "timestep_s": dt,
        "rayleigh_time_s": params.rayleigh_time_s,
        "steps_per_revolution": params.steps_per_revolution,
        "total_steps": total_steps,
        "threads": threads,
        "wall_time_s": wall_time_s,
        "liggghts_loop_time_s": thermo.loop_time_s,
        "particle_steps_per_s": params.particle_count * total_steps / thermo.loop_time_s,
        "runup_revolutions": params.runup_steps / params.steps_per_revolution,
        "settle_revolution": settle["settle_revolution"],
        "settled_before_sampling": settle["settled"],
        "settle_check": settle,
        "sampling_start_s": params.runup_steps * dt,
        "sampling_end_s": total_steps * dt,
        "sampling_revolutions": params.sampling_steps / params.steps_per_revolution,
        "frame_interval_s": params.steps_between_frames * dt,
        "dump_path": str(DUMP_RELATIVE),
        "dump_columns": list(first.columns),
        "stress_columns_note": "c_stress[1..6] = xx yy zz xy xz yz of compute stress/atom virial "
                               "(rock-rock contacts only), Pa m^3, compression negative",
        "shell_stl": "shell.stl",
        "shell_angle_note": "the shell is rotated by omega_rad_s * t from shell.stl (t = 0 at step 0)",
        "log": LOG_NAME,
        "input": INPUT_NAME,
    }
