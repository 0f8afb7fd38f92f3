"""Command line: `python -m hetmill validate|validation-summary|mill ...`."""
from __future__ import annotations

import argparse
import sys


def _validate(args) -> int:
    from hetmill.validation import ValidationConfig, run_validation, write_outputs

    config = ValidationConfig(mechanism=args.mechanism, lattice=args.lattice, scheme=args.scheme, M=args.M,
                              seed=args.seed, grad_pk=args.grad_pk, c0=args.c0, D=args.D,
                              cells_per_side=args.cells_per_side, permute_partners=args.permute_partners,
                              p_max=args.p_max, lloyd_iterations=args.lloyd_iterations)
    result = run_validation(config, progress=not args.quiet)
    write_outputs(config, result, args.out)
    print(f"dt_s={result.dt_s:.4g} steps={result.n_steps} max_substeps={result.max_substeps} "
          f"wall_s={result.wall_time_s:.2f} cell_steps_per_s={result.cell_steps_per_s:.3g} "
          f"large_mass_drift={result.large_mass_drift:.3g}")
    print(f"l1_error_mm={result.l1_error_mm:.6f}")
    return 0


def _validation_summary(args) -> int:
    import pandas as pd

    from hetmill.plots import error_against_M_plot

    table = pd.concat([pd.read_csv(path) for path in args.errors], ignore_index=True)
    table = table.sort_values(["mechanism", "lattice", "scheme", "M", "seed"])
    table.to_csv(args.table, index=False)
    error_against_M_plot(args.table, args.plot)
    print(table.to_string(index=False))
    return 0


def _mill(args) -> int:
    import time
    from pathlib import Path

    from hetmill.kinematics.pipeline import KinematicsResult
    from hetmill.mill_output import write_outputs
    from hetmill.provenance import write_run_json
    from hetmill.solver import load_run_config, run_params_from_json, run_mill

    if (args.config is None) == (args.params_json is None):
        raise ValueError("give either a config file or --params-json (not both)")
    if args.params_json is not None:
        config, kinematics_path = run_params_from_json(args.params_json)
    else:
        config, kinematics_path = load_run_config(args.config, args.run_name)
    kinematics_path = args.kinematics or kinematics_path
    if kinematics_path is None:
        raise ValueError(f"{args.config or '--params-json'}: no kinematics file (give `kinematics:` or --kinematics)")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    kin = KinematicsResult.load(kinematics_path)
    began = time.perf_counter()
    result = run_mill(kin, config, checkpoint=out / "checkpoint.npz", progress=not args.quiet)
    info = write_outputs(result, out, time.perf_counter() - began, animation=not args.no_animation)
    write_run_json(out, {"mill": config.__dict__ | {"output_revolutions": list(config.output_revolutions)},
                         "kinematics": str(kinematics_path)})
    print(f"revolutions={info['revolutions']:.3g} steps={info['n_steps']} wall_s={info['wall_s_loop']:.1f} "
          f"substeps_max={info['substeps_max']} cell_substeps_per_s={info['cell_substeps_per_s']:.3g} "
          f"outer_d50_mm={info['outer_quarter_d50_mm']:.2f} inner_d50_mm={info['inner_quarter_d50_mm']:.2f}")
    print(f"d50_mm={info['d50_mm']:.3f} product_d50_mm={info['product_d50_mm']:.3f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m hetmill", description=__doc__)
    verbs = parser.add_subparsers(dest="verb", required=True)
    v = verbs.add_parser("validate", help="bidisperse segregation/mixing on a validation lattice (SPEC §3)")
    v.add_argument("mechanism", choices=["segregation", "mixing"])
    v.add_argument("--lattice", choices=["structured", "unstructured"], default="structured")
    v.add_argument("--scheme", choices=["paper", "pair"], default="pair")
    v.add_argument("--M", type=int, default=100, help="heterarchical cells per point")
    v.add_argument("--seed", type=int, default=1)
    v.add_argument("--grad-pk", type=float, default=1.0, help="kinetic-pressure gradient, N/m³ (+z)")
    v.add_argument("--c0", type=float, default=1.0, help="segregation rate parameter c_o, 1/s")
    v.add_argument("--D", type=float, default=0.01, help="diffusivity, m²/s")
    v.add_argument("--cells-per-side", type=int, default=100,
                   help="structured: cells per side; unstructured: sqrt of the number of points")
    v.add_argument("--permute-partners", action="store_true",
                   help="pair scheme: pair cells across an edge by a random permutation, not the same z")
    v.add_argument("--p-max", type=float, default=0.25,
                   help="largest swap probability per step: sets Δt (smaller is more accurate and slower)")
    v.add_argument("--lloyd-iterations", type=int, default=50,
                   help="unstructured: Lloyd relaxations of the random points (0: raw random Voronoi cells)")
    v.add_argument("--out", required=True, help="output folder")
    v.add_argument("--quiet", action="store_true", help="no progress line")
    v.set_defaults(run=_validate)
    summary = verbs.add_parser("validation-summary", help="collect validation error rows into one table and plot")
    summary.add_argument("errors", nargs="+", help="error.csv files of validation runs")
    summary.add_argument("--table", required=True)
    summary.add_argument("--plot", required=True)
    summary.set_defaults(run=_validation_summary)
    mill = verbs.add_parser("mill", help="crushing + segregation + mixing along the streamlines of a mill (SPEC §4)")
    mill.add_argument("config", nargs="?",
                      help="YAML: mill_solver defaults and runs (the pipeline config), or one flat run")
    mill.add_argument("--params-json", help="the run's resolved parameters as one JSON object, instead of a "
                                            "config file (what workflow/rules/mill.smk passes)")
    mill.add_argument("--run", dest="run_name", help="name under `runs:` (needed when the file has several)")
    mill.add_argument("--kinematics", help="kinematics.npz (overrides the file's `kinematics:`)")
    mill.add_argument("--out", required=True, help="output folder (a checkpoint there is resumed)")
    mill.add_argument("--no-animation", action="store_true", help="skip the d50 GIF")
    mill.add_argument("--quiet", action="store_true", help="no progress line")
    mill.set_defaults(run=_mill)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except ValueError as error:
        print(f"hetmill {args.verb}: error: {error}", file=sys.stderr)
        return 2
