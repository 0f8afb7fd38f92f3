"""Continuous AG mill (M = 10, 600 t/h): are the ages stationary? (docs/engineering.md)

For each case (MillConfig overrides as JSON) one continuous run to its stated steady state
(or max_revolutions) and one row: steady or not, the window's mean age at discharge over
charge / Q, the hold-up's mean age / τ at every 50 revolutions, and at the end the share of
the hold-up still from the initial charge, above the grate, and unbreakable (its quenched
strength at or above the load of an impact with χ = 1 at the mill's largest v', so it can
break at no point of the mill: the quenched laws only), in all and above the grate.

    python -m benchmarks.studies continuous_ages [--kinematics K] [--out CSV] [CASE_JSON ...]

Without cases: the default law without and with pebble ports (100, 150, 250 mm), the damage
law, and a size-blind grate (10⁶ mm). Writes benchmarks/results/continuous_ages.csv.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pandas as pd

from benchmarks.common import KINEMATICS_HELP, OUT, ag_kinematics, load_kinematics
from hetmill.model.config import MillConfig
from hetmill.model.mechanisms.crushing.kernel import DAMAGE, IMPACT_FACTOR, STRENGTH
from hetmill.model.solver import AGE_ROW, run_mill

BASE = dict(M=10, operation="continuous", throughput_t_per_h=600.0, speed_rpm=13.5, charge_mass_t=10.5,
            output_revolutions=(0,))
CASES = [{}, {"pebble_port_mm": 100}, {"pebble_port_mm": 100, "pebble_port_open_fraction": 0.3},
         {"pebble_port_mm": 150, "pebble_port_open_fraction": 0.3}, {"pebble_port_mm": 250, "pebble_port_open_fraction": 0.3},
         {"pebble_port_mm": 250, "pebble_port_open_fraction": 0.3, "seed": 2}, {"crushing_law": {"model": "damage"}},
         {"grate_size_mm": 1.0e6}]


def crushing_law(result):
    """The run's crushing law, built as the solver builds it."""
    from hetmill.model.mechanisms.crushing import CrushingParameters, KineticCrushing
    return KineticCrushing(CrushingParameters.from_dict({"rho_m": result.kinematics.rho_m,
                                                         **result.config.crushing_law}), result.config.seed)


def unbreakable(result, law) -> np.ndarray:
    """Cells whose strength is at or above ρ (ξ a_v v'_max^b_v)² (χ = 1): none of the mill's points breaks them."""
    p, state = law.p, result.state
    v_max = result.kinematics.point_fields["fluctuating_velocity"].max()
    load = p.rho_m * (p.impact_speed_coefficient * v_max ** p.impact_speed_exponent) ** 2
    strength = state.carried[STRENGTH]
    if law.shape.damage:
        strength = strength * (1.0 - state.carried[DAMAGE])
    return load * state.carried[IMPACT_FACTOR] ** 2 <= strength


def row(case: dict, kin) -> dict:
    began, cpu = time.perf_counter(), time.process_time()
    result = run_mill(kin, MillConfig(**{**BASE, **case}), progress=False)
    op, state = result.operation, result.state
    rec = op.record(result.n_steps, state.sizes.size)
    cells = state.carried[op.tracer_row] < 0
    revolutions = op.check_steps / result.steps_per_revolution
    out = {"case": json.dumps(case), "steady": rec["steady"], "steady_revolution": rec["steady_revolution"],
           "window_start_revolution": rec["window_start_revolution"],
           "mean_age_at_discharge_over_tau": rec["residence_time_mean_over_expected"],
           "holdup_age_change_at_end_tau": rec["holdup_age_change_at_end"],
           "holdup_psd_change_at_end": rec["holdup_change_at_end"]}
    for r in range(50, 301, 50):
        k = np.flatnonzero(np.round(revolutions) == r)
        out[f"holdup_age_over_tau_rev{r}"] = float(op.holdup_age_steps[k[0]] / op.residence_steps) if k.size else None
    out["end_revolution"] = result.n_steps / result.steps_per_revolution
    out["initial_charge_left"] = float((state.carried[AGE_ROW][cells] == 0).mean())
    out["holdup_above_grate"] = float((state.sizes[cells] >= result.config.grate_size_mm * 1e-3).mean())
    law = crushing_law(result)
    if law.shape.quenched_xi:
        stuck = unbreakable(result, law) & (state.sizes >= result.config.grate_size_mm * 1e-3)
        out["holdup_unbreakable"] = float(unbreakable(result, law)[cells].mean())
        out["holdup_unbreakable_above_grate"] = float(stuck[cells].mean())
        stuck_mm = state.sizes[stuck & cells] * 1e3
        out["unbreakable_above_grate_p50_mm"], out["unbreakable_above_grate_p95_mm"] = (
            (float(np.percentile(stuck_mm, 50)), float(np.percentile(stuck_mm, 95))) if stuck_mm.size else (None, None))
    out["pebble_share_of_discharge"] = rec["pebble_total_t"] / rec["feed_t"]
    product = op.product()
    out["product_p80_mm"] = float(np.percentile(product, 80) * 1e3) if product.size else None
    out["cpu_s"], out["wall_s"] = time.process_time() - cpu, time.perf_counter() - began
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("cases", nargs="*", help="MillConfig overrides as JSON, one run each")
    parser.add_argument("--kinematics", help=KINEMATICS_HELP)
    parser.add_argument("--out", default=str(OUT / "continuous_ages.csv"))
    args = parser.parse_args(argv)
    kin = load_kinematics(ag_kinematics(args.kinematics))
    rows = []
    for case in [json.loads(c) for c in args.cases] or CASES:
        rows.append(row(case, kin))
        print(json.dumps(rows[-1]), flush=True)
    pd.DataFrame(rows).to_csv(args.out, index=False, float_format="%.4g")


if __name__ == "__main__":
    main()
