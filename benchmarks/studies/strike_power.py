"""The power the crushing law's strikes would carry, against the DEM's net power (docs/crushing.md).

    python -m benchmarks.studies strike_power [--kinematics NPZ] [--dem-summary JSON] [--revolutions 1]

The AG mill, batch, all three mechanisms, M = 10 at 4 swap passes, the plant scene's feed and
`crushing_law: {model: t10, ore: smc_example, strike_energy: kinematic}` (Table 3's rates, which
`strike_energy: dem_power` scales down to the DEM's power), seed 1, after --revolutions
revolutions. From that state, per cell of s ≥ s_min (finer cells take no strikes): the strike
rate v'/(n s), the strike's specific energy ½ χ (ξ a_v v'^b_v)² of the `t10` law (χ the cushion
from the point's Sauter mean), and the mean media factor (D/s)^e_m over the point's cells D > s.
The sum over the cells of cell mass × rate × energy is the power the strikes would deliver if
every strike carried its energy; the DEM's net power is what the charge receives. Printed, and
one row per case in benchmarks/results/strike_power.csv.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks.common import KINEMATICS_HELP, OUT, ag_file, ag_kinematics, load_kinematics

TABLE = OUT / "strike_power.csv"
FEED = {"feed_distribution": "rosin_rammler", "feed_size_min_mm": 1.0, "feed_size_max_mm": 250.0,
        "feed_x63_mm": 100.0, "feed_spread": 1.0}


def media_factor(sizes, exponent: float) -> np.ndarray:
    """Per cell: the mean over the cells of its point of (D/s)^e for D > s, 1 otherwise."""
    ratio = sizes[:, None, :] / sizes[:, :, None]  # [point, struck cell, striker]
    return np.where(ratio > 1.0, ratio ** exponent, 1.0).mean(axis=2)


def strike_powers(sizes, impact_factor, speed, p, charge_kg: float) -> dict:
    """W carried by the strikes of every cell (see the module docstring), with and without the
    cushion and the media factor."""
    from hetmill.model.mechanisms.crushing.kernel import cushion

    v = np.maximum(speed, 0.0)[:, None]
    energy = 0.5 * (p.impact_speed_coefficient * v ** p.impact_speed_exponent * impact_factor) ** 2  # J/kg
    # strikes per s; cells below s_min take none (the kernel skips them)
    rate = np.where(sizes >= p.min_breakable_size, v / (p.free_path_ratio * sizes), 0.0)
    sauter = sizes.shape[1] / (1.0 / sizes).sum(axis=1)
    chi = np.vectorize(cushion)(sizes, sauter[:, None], p.protection_ratio)
    cell_kg = charge_kg / sizes.size
    media = media_factor(sizes, p.media_exponent)
    return {"strikes_per_cell_s": float(rate.mean()),
            "power_bare_kw": float((cell_kg * rate * energy).sum()) / 1e3,
            "power_cushioned_kw": float((cell_kg * rate * energy * chi).sum()) / 1e3,
            "power_t10_kw": float((cell_kg * rate * energy * chi * media).sum()) / 1e3}


def main(argv=None):
    import pandas as pd

    from hetmill.model.config import MillConfig
    from hetmill.model.mechanisms.crushing.kernel import IMPACT_FACTOR
    from hetmill.model.solver import MillSolver

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kinematics", help=KINEMATICS_HELP)
    parser.add_argument("--dem-summary", help="dem_summary.json of the AG mill's DEM (default: results/dem/ag_mill-*/)")
    parser.add_argument("--revolutions", type=float, default=1.0)
    args = parser.parse_args(argv)
    kin = load_kinematics(ag_kinematics(args.kinematics))
    dem = json.loads(Path(ag_file("dem", "dem_summary.json", args.dem_summary)).read_text())
    charge_kg = dem["charge_mass_t_per_m"] * dem["power"]["length_m"] * 1e3
    net_kw = dem["power"]["net_power_kw_per_m"] * dem["power"]["length_m"]
    config = MillConfig(M=10, swap_passes=4, revolutions=args.revolutions + 0.1, output_revolutions=(0, 0.05), seed=1,
                        n_tracers=0, **FEED, crushing_law={"model": "t10", "ore": "smc_example",
                                                           "min_breakable_size": 1.0e-4, "strike_energy": "kinematic"})
    solver = MillSolver(kin, config)
    state = solver.initial_state()
    history = solver.new_history(state)
    for _ in range(int(round(args.revolutions * solver.steps_per_revolution))):
        solver.step(state, history)
    crushing = next(m for m in solver.mechanisms if hasattr(m, "abraded"))
    speed = kin.point_fields["fluctuating_velocity"][state.point_of_slot()]
    row = {"revolutions": args.revolutions, "M": config.M, "charge_t": charge_kg / 1e3, "dem_net_power_kw": net_kw,
           "median_size_mm": float(np.median(state.sizes)) * 1e3,
           **strike_powers(state.sizes, state.carried[crushing.rows][IMPACT_FACTOR], speed, crushing.p, charge_kg)}
    for key in ("power_bare_kw", "power_cushioned_kw", "power_t10_kw"):
        row[key.replace("_kw", "_over_dem")] = row[key] / net_kw
    pd.DataFrame([row]).to_csv(TABLE, index=False, float_format="%.6g")
    print(json.dumps(row, indent=1))
    return 0
