"""Energy–size curves of the ore presets: batch grinding of the AG mill's charge against the DEM
energy it has received, beside Bond's and Morrell's lines (docs/crushing.md).

    python -m benchmarks.studies ore_energy_size [--kinematics NPZ] [--dem-summary JSON]
                                                 [--ores NAME ...] [--seeds 1] [--energies 0.3125 ... 5]
                                                 [--table CSV] [--plot-only]

The AG-mill DEM kinematics, batch, all three mechanisms, M = 10 at 8 swap passes (the plant
runs' setting), the plant scene's Rosin–Rammler feed (1–250 mm, x63 = 100 mm, spread 1),
`crushing_law: {model: t10, ore: <preset>, min_breakable_size: 1e-4}` with the strikes sharing
the DEM's net power per charge mass p (`strike_energy: dem_power`, p from the DEM summary). A
batch charge that has turned for t seconds has received E = p t (kWh/t of charge): one run to
the largest E gives the hold-up's PSD at every E of --energies (snapshots at t = E/p). A
plug-flow mill of residence E/p would make the same product, so the curve says how the grind
answers to energy without the hours a continuous run needs to reach steady state. Per E: the
hold-up's P80, d50 and % passing 1 mm and 0.25 mm, Bond's operating work index from the feed's
F80 to that P80, and Morrell's SMC energy for the same F80 -> P80 with the preset's M_ia (K = 1)
and the model's energy over it. One CSV row per (ore, seed, E) in
benchmarks/results/ore_energy_size.csv; a run whose rows are there is skipped. One run at a
time on one Numba thread; the plot (.png beside the table) is P80 against E, log–log, with
Morrell's line for each preset and Bond's at each preset's median W_io.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from benchmarks.common import OUT, ag_file, ag_kinematics
from benchmarks.studies.crushing_study import append, done_keys
from benchmarks.studies.ore_hardness import FEED, MIN_BREAKABLE_SIZE_M, SIEVES_MM, ore_study_parser

TABLE = OUT / "ore_energy_size.csv"
ENERGIES_KWH_T = (0.3125, 0.625, 1.25, 2.5, 5.0)
M, SWAP_PASSES = 10, 8  # the plant runs' setting (config/config.yaml)
KEY = ["ore", "seed"]


def one_run(kinematics_path, ore: str, seed: int, energies, power_per_mass: float, speed_rpm: float) -> list[dict]:
    """Rows of one batch run of `ore`: the hold-up at every energy (kWh/t) of `energies`."""
    import numba

    numba.set_num_threads(1)

    from hetmill.kinematics import KinematicsResult
    from hetmill.model.config import MillConfig
    from hetmill.model.engineering import morrell_energy_kwh_t, operating_work_index, p_size_mm, percent_passing
    from hetmill.model.mechanisms.crushing.ore import KWH_PER_T, ORES
    from hetmill.model.solver import run_mill

    kin = KinematicsResult.load(kinematics_path)
    revolutions = [e * KWH_PER_T / power_per_mass * speed_rpm / 60.0 for e in energies]
    config = MillConfig(M=M, seed=seed, swap_passes=SWAP_PASSES, revolutions=revolutions[-1],
                        output_revolutions=(0.0, *revolutions), n_tracers=0, frames_per_revolution=1, **FEED,
                        crushing_law={"model": "t10", "ore": ore, "min_breakable_size": MIN_BREAKABLE_SIZE_M,
                                      "power_per_mass": power_per_mass})
    cpu = time.process_time()
    result = run_mill(kin, config, progress=False)
    cpu = time.process_time() - cpu
    h = result.history
    preset = ORES[ore]
    f80 = p_size_mm(h.output_sizes[0].ravel(), 0.8)
    rows = []
    for energy, revolution, sizes in zip(energies, revolutions, h.output_sizes[1:]):
        cells = sizes.ravel()
        p80 = p_size_mm(cells, 0.8)
        row = {"ore": ore, "seed": seed, "Axb": round(preset.drop_weight_A * preset.drop_weight_b, 2),
               "energy_kwh_t": energy, "revolutions": revolution,
               "f80_mm": f80, "p80_mm": p80, "d50_mm": p_size_mm(cells, 0.5)}
        for sieve, passing in zip(SIEVES_MM, percent_passing(cells, SIEVES_MM)):
            row[f"passing_{sieve:g}mm_pct"] = float(passing)
        row["operating_work_index_kwh_t"] = operating_work_index(energy, f80 * 1e3, p80 * 1e3)
        morrell = float(morrell_energy_kwh_t(preset.smc_mia, f80 * 1e3, p80 * 1e3)) if preset.smc_mia else float("nan")
        row.update({"morrell_energy_kwh_t": morrell, "energy_over_morrell": energy / morrell if morrell > 0 else float("nan"),
                    "M": M, "swap_passes": SWAP_PASSES, "power_per_mass_w_kg": power_per_mass, "run_cpu_s": cpu,
                    "load_1min": os.getloadavg()[0]})
        rows.append(row)
    return rows


def morrell_p80_mm(mia: float, f80_mm: float, energy_kwh_t: float) -> float:
    """The P80 (mm) Morrell's SMC equation gives for E kWh/t from F80 (K = 1); NaN when E is more
    than it asks for a P80 of 1 µm."""
    from scipy.optimize import brentq

    from hetmill.model.engineering import morrell_energy_kwh_t

    def excess(p80_mm):
        return float(morrell_energy_kwh_t(mia, f80_mm * 1e3, p80_mm * 1e3)) - energy_kwh_t

    if energy_kwh_t <= 0:
        return f80_mm
    return brentq(excess, 1e-3, f80_mm, xtol=1e-9) if excess(1e-3) > 0 else float("nan")


def plot(table: Path, path: Path) -> None:
    import pandas as pd

    from hetmill.common.plotting import plt
    from hetmill.model.engineering import bond_p80_um
    from hetmill.model.mechanisms.crushing.ore import ORES

    frame = pd.read_csv(table)
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    line_energy = np.geomspace(frame.energy_kwh_t.min() / 1.5, frame.energy_kwh_t.max() * 1.5, 60)
    lowest_morrell_mm = 0.75  # Morrell applies his equation down to 750 µm
    for k, (ore, runs) in enumerate(frame.groupby("ore", sort=False)):
        colour = f"C{k}"
        ax.loglog(runs.energy_kwh_t, runs.p80_mm, "o", color=colour, ms=4, alpha=0.6)
        mean = runs.groupby("energy_kwh_t").p80_mm.mean()
        ax.loglog(mean.index, mean.values, "-", color=colour, label=f"{ore} (A×b {runs.Axb.iloc[0]:g}), model")
        f80 = runs.f80_mm.mean()
        if ORES[ore].smc_mia:
            morrell = np.array([morrell_p80_mm(ORES[ore].smc_mia, f80, e) for e in line_energy])
            ax.loglog(line_energy, np.where(morrell >= lowest_morrell_mm, morrell, np.nan), "--", color=colour, lw=1,
                      label=f"{ore}, Morrell (M_ia {ORES[ore].smc_mia:g})")
        work_index = runs.operating_work_index_kwh_t.median()
        ax.loglog(line_energy, bond_p80_um(line_energy, work_index, f80 * 1e3) / 1e3, ":", color=colour, lw=1,
                  label=f"{ore}, Bond at its median W_io {work_index:.3g}")
    ax.set_xlabel("specific energy E received by the charge (kWh/t)")
    ax.set_ylabel("hold-up P80 (mm)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"AG mill, batch, t10 law with the DEM's power, M = {M}, {SWAP_PASSES} passes", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None):
    import pandas as pd

    from liggghts_inputs.runner import charge_power_per_mass_w_kg

    parser = ore_study_parser(__doc__)
    parser.add_argument("--seeds", nargs="*", type=int, default=[1])
    parser.add_argument("--energies", nargs="*", type=float, default=list(ENERGIES_KWH_T), help="kWh/t, increasing")
    parser.add_argument("--table", type=Path, default=TABLE)
    parser.add_argument("--plot-only", action="store_true")
    args = parser.parse_args(argv)
    if sorted(args.energies) != args.energies or min(args.energies) <= 0:
        raise SystemExit(f"ore_energy_size: --energies must be positive and increasing (got {args.energies})")
    if not args.plot_only:
        import json

        summary = ag_file("dem", "dem_summary.json", args.dem_summary)
        power_per_mass = charge_power_per_mass_w_kg(summary)
        speed_rpm = float(json.loads(Path(summary).read_text())["speed_rpm"])
        kinematics = ag_kinematics(args.kinematics)
        done, _ = done_keys(args.table, KEY)
        todo = [(ore, seed) for seed in args.seeds for ore in args.ores if (ore, str(seed)) not in done]
        for i, (ore, seed) in enumerate(todo, 1):
            rows = one_run(kinematics, ore, seed, args.energies, power_per_mass, speed_rpm)
            for row in rows:
                append(args.table, row)
            print(f"[{i}/{len(todo)}] {ore} seed {seed}: P80 " +
                  ", ".join(f"{r['p80_mm']:.1f} mm at {r['energy_kwh_t']:g}" for r in rows) +
                  f" kWh/t; CPU {rows[0]['run_cpu_s']:.0f} s", flush=True)
    if not args.table.exists():
        raise SystemExit(f"ore_energy_size: no table {args.table}")
    plot(args.table, args.table.with_suffix(".png"))
    frame = pd.read_csv(args.table)
    columns = ["p80_mm", "passing_1mm_pct", "passing_0.25mm_pct", "operating_work_index_kwh_t", "morrell_energy_kwh_t",
               "energy_over_morrell"]
    print(frame.groupby(["ore", "energy_kwh_t"], sort=False)[columns].agg(["mean", "min", "max"]).to_string())
    return 0
