"""Ore hardness study: every ore preset of the `t10` law on the AG mill, batch (docs/crushing.md).

    python -m benchmarks.studies ore_hardness [--kinematics NPZ] [--dem-summary JSON] [--seeds 1 2 3]
                                              [--ores NAME ...] [--strike-energy dem_power kinematic]
                                              [--table CSV] [--plot-only] [--markdown]

The AG-mill DEM kinematics, batch, 13 revolutions, all three mechanisms, M = 10 at 16 swap
passes, the plant scene's Rosin–Rammler feed (1–250 mm, x63 = 100 mm, spread 1) and its
`min_breakable_size` (0.1 mm), `crushing_law: {model: t10, ore: <preset>, strike_energy: S}`
with S = dem_power (the strikes share the DEM's net power per charge mass, from the DEM summary)
and S = kinematic (Table 3's rates, whatever power they carry), seeds 1–3. Per run: P80 of the
grate product (the final charge weighted by Eq. 20, the default 50 mm grate) and of the hold-up,
d50 of both, % passing 1 mm and 0.25 mm of both, impact breaks and
abrasions over the run. A batch run has no throughput: its specific energy is the DEM's net
power per tonne of charge times the run's duration (kWh per tonne of charge ground), and its
operating work index is Bond's for that energy from the feed's F80 to the hold-up's P80 (the
ground charge), filled in from the DEM summary (--dem-summary) when the table is summarised,
beside Morrell's SMC energy for the same F80 -> P80 with the preset's M_ia.
Resumable: one CSV row per finished run (benchmarks/results/ore_hardness.csv); runs already
there are skipped. One run at a time (one Numba thread); the plot
(benchmarks/results/ore_hardness.png) is redrawn from the CSV at the end.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from benchmarks.common import KINEMATICS_HELP, OUT, ag_file, ag_kinematics
from benchmarks.studies.crushing_study import append, done_keys

TABLE = OUT / "ore_hardness.csv"
SEEDS = (1, 2, 3)
KEY = ["ore", "strike_energy", "seed", "M", "swap_passes", "revolutions"]
# the plant scene's feed and smallest breakable size (config/config.yaml, plant_* runs)
FEED = {"feed_distribution": "rosin_rammler", "feed_size_min_mm": 1.0, "feed_size_max_mm": 250.0,
        "feed_x63_mm": 100.0, "feed_spread": 1.0}
MIN_BREAKABLE_SIZE_M = 1.0e-4
SIEVES_MM = (1.0, 0.25)


def one_run(kinematics_path, key, power_per_mass_w_kg: float):
    """One batch run of the preset key['ore'] with key['strike_energy']; returns its CSV row."""
    import numba

    numba.set_num_threads(1)

    from hetmill.kinematics import KinematicsResult
    from hetmill.model.config import MillConfig
    from hetmill.model.engineering import percent_passing
    from hetmill.model.mechanisms.crushing.ore import ORES
    from hetmill.model.screening import d50
    from hetmill.model.solver import run_mill
    from hetmill.scenes.mill.output import streams, summary

    kin = KinematicsResult.load(kinematics_path)
    config = MillConfig(M=key["M"], seed=key["seed"], swap_passes=key["swap_passes"], revolutions=key["revolutions"],
                        output_revolutions=(0, key["revolutions"]), n_tracers=0, segregation=True, mixing=True, **FEED,
                        crushing_law={"model": "t10", "ore": key["ore"], "min_breakable_size": MIN_BREAKABLE_SIZE_M,
                                      "strike_energy": key["strike_energy"]}).with_dem_power(power_per_mass_w_kg)
    cpu = time.process_time()
    result = run_mill(kin, config, progress=False)
    cpu = time.process_time() - cpu
    info = summary(result)
    e = info["engineering"]
    flows = streams(result)
    ore = ORES[key["ore"]]
    row = {**key, "A": ore.drop_weight_A, "b": ore.drop_weight_b, "Axb": round(ore.drop_weight_A * ore.drop_weight_b, 2),
           "t_a": ore.abrasion_ta, "feed_p80_mm": e["f80_mm"], "product_p80_mm": e["p80_mm"],
           "holdup_p80_mm": e["streams"]["holdup"]["p80_mm"], "product_d50_mm": d50(*flows["product"]) * 1e3,
           "holdup_d50_mm": info["d50_mm"]}
    for stream in ("product", "holdup"):
        sizes, weights = flows[stream]
        for sieve, passing in zip(SIEVES_MM, percent_passing(sizes, SIEVES_MM, weights)):
            row[f"{stream}_passing_{sieve:g}mm_pct"] = float(passing)
    row.update({"breaks_total": int(result.history.breaks.sum()), "grate_size_mm": config.grate_size_mm,
                "specific_energy_kwh_t": e["specific_energy_kwh_t"],
                "operating_work_index_kwh_t": e["operating_work_index_kwh_t"],
                "cpu_s": cpu, "load_1min": os.getloadavg()[0]})
    return row


def fill_batch_energy(table, dem_summary):
    """The table's specific energy (kWh/t of charge: the DEM's net power per tonne of charge
    times the run's duration at the DEM's speed), operating work index (F80 of the feed to
    P80 of the hold-up) and Morrell's SMC energy for that reduction, rewritten in place."""
    import json

    import pandas as pd

    from hetmill.model.engineering import morrell_energy_kwh_t, operating_work_index
    from hetmill.model.mechanisms.crushing.ore import ORES

    dem = json.loads(Path(dem_summary).read_text())
    kw_per_t = dem["power"]["net_power_kw_per_m"] / dem["charge_mass_t_per_m"]
    frame = pd.read_csv(table)
    hours = frame.revolutions / dem["speed_rpm"] / 60.0
    frame["specific_energy_kwh_t"] = kw_per_t * hours
    frame["operating_work_index_kwh_t"] = [operating_work_index(e, f * 1e3, p * 1e3) for e, f, p in
                                           zip(frame.specific_energy_kwh_t, frame.feed_p80_mm, frame.holdup_p80_mm)]
    # Morrell's SMC energy for the same F80 -> P80 with the preset's M_ia (K = 1), and the model's over it
    frame["morrell_energy_kwh_t"] = [float(morrell_energy_kwh_t(ORES[o].smc_mia, f * 1e3, p * 1e3))
                                     if ORES[o].smc_mia else float("nan")
                                     for o, f, p in zip(frame.ore, frame.feed_p80_mm, frame.holdup_p80_mm)]
    frame["energy_over_morrell"] = frame.specific_energy_kwh_t / frame.morrell_energy_kwh_t
    frame.to_csv(table, index=False)


def table_summary(table):
    """Mean and seed range (min–max) of every quantity, one row per preset, hardest first."""
    import pandas as pd

    frame = pd.read_csv(table)
    columns = ["product_p80_mm", "holdup_p80_mm", "product_d50_mm", "holdup_d50_mm", "product_passing_1mm_pct",
               "product_passing_0.25mm_pct", "holdup_passing_1mm_pct", "holdup_passing_0.25mm_pct", "breaks_total",
               "specific_energy_kwh_t", "operating_work_index_kwh_t", "morrell_energy_kwh_t", "energy_over_morrell"]
    rows = []
    for (ore, strike_energy), group in frame.groupby(["ore", "strike_energy"], sort=False):
        row = {"ore": ore, "strike_energy": strike_energy, "Axb": group.Axb.iloc[0], "seeds": int(group.seed.nunique())}
        for c in columns:
            row[c] = group[c].mean()
            row[f"{c}_min"], row[f"{c}_max"] = group[c].min(), group[c].max()
        rows.append(row)
    return pd.DataFrame(rows).sort_values(["strike_energy", "Axb"]).reset_index(drop=True)


def markdown(summary) -> str:
    """docs/crushing.md's table: mean (min–max over the seeds)."""
    def cell(r, c, digits):
        return f"{r[c]:.{digits}f} ({r[c + '_min']:.{digits}f}–{r[c + '_max']:.{digits}f})"

    lines = ["| strikes | preset | A×b | seeds | product P80 mm | hold-up P80 mm | product d50 mm | hold-up d50 mm "
             "| product % < 1 mm / 0.25 mm | hold-up % < 1 mm / 0.25 mm | breaks | E kWh/t | W_io kWh/t "
             "| Morrell kWh/t | E / Morrell |", "|" + "---|" * 15]
    for _, r in summary.iterrows():
        lines.append(f"| {r.strike_energy} | `{r.ore}` | {r.Axb:.1f} | {r.seeds} | {cell(r, 'product_p80_mm', 1)} "
                     f"| {cell(r, 'holdup_p80_mm', 1)} | {cell(r, 'product_d50_mm', 2)} | {cell(r, 'holdup_d50_mm', 1)} "
                     f"| {r['product_passing_1mm_pct']:.2f} / {r['product_passing_0.25mm_pct']:.2f} "
                     f"| {r['holdup_passing_1mm_pct']:.2f} / {r['holdup_passing_0.25mm_pct']:.2f} "
                     f"| {r.breaks_total:.3g} | {r.specific_energy_kwh_t:.3f} | {cell(r, 'operating_work_index_kwh_t', 2)} "
                     f"| {r.morrell_energy_kwh_t:.3g} | {r.energy_over_morrell:.3g} |")
    return "\n".join(lines)


def plot(table, path):
    import pandas as pd

    from hetmill.common.plotting import plt

    frame = pd.read_csv(table)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for strikes, style in (("dem_power", "-"), ("kinematic", "--")):
        runs = frame[frame.strike_energy == strikes]
        for column, label, colour in (("product_p80_mm", "grate product", "C0"), ("holdup_p80_mm", "hold-up", "C1")):
            axes[0].semilogx(runs.Axb, runs[column], "o", color=colour, ms=4, alpha=0.6)
            mean = runs.groupby("Axb")[column].mean()
            axes[0].semilogx(mean.index, mean.values, style, color=colour, label=f"{label} P80, {strikes}")
        for column, label, colour in (("product_passing_1mm_pct", "product < 1 mm", "C2"),
                                      ("product_passing_0.25mm_pct", "product < 0.25 mm", "C3")):
            mean = runs.groupby("Axb")[column].mean()
            axes[1].semilogx(mean.index, mean.values, style, color=colour, marker="o", ms=4, label=f"{label}, {strikes}")
    for ax in axes:
        ax.set_xlabel("A×b (JK drop-weight test; low = hard)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("P80 after 13 revolutions (mm)")
    axes[1].set_ylabel("% passing (mean of seeds)")
    axes[1].set_yscale("symlog", linthresh=0.01)
    fig.suptitle("Ore presets on the AG mill, batch, 13 revolutions, all three mechanisms, M = 10, t10 law", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def ore_study_parser(doc: str) -> argparse.ArgumentParser:
    """The options every ore-preset study takes: --kinematics, --dem-summary, --ores (checked)."""
    from hetmill.model.mechanisms.crushing.ore import ORES

    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--kinematics", help=KINEMATICS_HELP)
    parser.add_argument("--dem-summary", help="dem_summary.json of the AG mill's DEM (default: results/dem/ag_mill-*/)")
    parser.add_argument("--ores", nargs="*", default=list(ORES), choices=list(ORES), help="presets to run (default: all)")
    return parser


def main(argv=None):
    from hetmill.model.mechanisms.crushing.parameters import STRIKE_ENERGIES
    from liggghts_inputs.runner import charge_power_per_mass_w_kg

    parser = ore_study_parser(__doc__)
    parser.add_argument("--seeds", nargs="*", type=int, default=list(SEEDS))
    parser.add_argument("--strike-energy", nargs="*", default=["dem_power", "kinematic"], choices=STRIKE_ENERGIES)
    parser.add_argument("--M", type=int, default=10)
    parser.add_argument("--swap-passes", type=int, default=16)
    parser.add_argument("--revolutions", type=float, default=13.0)
    parser.add_argument("--table", type=Path, default=TABLE)
    parser.add_argument("--plot-only", action="store_true")
    parser.add_argument("--markdown", action="store_true", help="print the summary as docs/crushing.md's table")
    args = parser.parse_args(argv)
    if not args.plot_only:
        kinematics = ag_kinematics(args.kinematics)
        power_per_mass = charge_power_per_mass_w_kg(ag_file("dem", "dem_summary.json", args.dem_summary))
        done, _ = done_keys(args.table, KEY)
        # the seeds outer, so that a partial table already has every preset once
        todo = [{"ore": ore, "strike_energy": strikes, "seed": seed, "M": args.M, "swap_passes": args.swap_passes,
                 "revolutions": args.revolutions}
                for seed in args.seeds for strikes in args.strike_energy for ore in args.ores]
        todo = [k for k in todo if tuple(str(k[c]) for c in KEY) not in done]
        for i, key in enumerate(todo, 1):
            row = one_run(kinematics, key, power_per_mass)
            append(args.table, row)
            print(f"[{i}/{len(todo)}] {key['ore']} {key['strike_energy']} seed {key['seed']}: product P80 {row['product_p80_mm']:.1f} mm, "
                  f"hold-up P80 {row['holdup_p80_mm']:.1f} mm, CPU {row['cpu_s']:.0f} s", flush=True)
    if not args.table.exists():
        raise SystemExit(f"ore_hardness: no table {args.table}")
    fill_batch_energy(args.table, ag_file("dem", "dem_summary.json", args.dem_summary))
    plot(args.table, args.table.with_suffix(".png"))
    summary = table_summary(args.table)
    print(markdown(summary) if args.markdown else summary.to_string())
    return 0
