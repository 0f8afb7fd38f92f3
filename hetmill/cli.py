"""`hetmill STAGE ...`: every stage of the pipeline from the shell (`python -m hetmill` is the same).

    hetmill dem prepare|run|snapshot|folder ...   LIGGGHTS run folder of a mill (liggghts_inputs)
    hetmill fields DUMP ...                       coarse-grained fields of a DEM run (coarse_grain)
    hetmill kinematics [drum] ...                 streamlines, material points, Voronoi graph
    hetmill mill | lab-drum | calibrate | validate | ...   the model's scenes (below)
    hetmill mill-ensemble | mill-compare | gallery ...      tables across runs, report pages
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _validate(args) -> int:
    from hetmill.common.provenance import read_params
    from hetmill.scenes.validation.run import ValidationConfig, run_validation, write_outputs

    if args.params is not None:   # the validation rule's case (mechanism, lattice, scheme, M, seed)
        config = ValidationConfig(**read_params(args.params, "validation"))
    elif args.mechanism is None:
        raise ValueError("give the mechanism (segregation or mixing) or --params")
    else:
        options = dict(mechanism=args.mechanism, lattice=args.lattice, scheme=args.scheme, M=args.M, seed=args.seed,
                       grad_pk=args.grad_pk, c0=args.c0, D=args.D, cells_per_side=args.cells_per_side,
                       permute_partners=args.permute_partners, p_max=args.p_max, lloyd_iterations=args.lloyd_iterations)
        # an option not given is the dataclass's default (defined there only)
        config = ValidationConfig(**{k: v for k, v in options.items() if v is not None})
    result = run_validation(config, progress=not args.quiet)
    write_outputs(config, result, args.out)
    print(f"dt_s={result.dt_s:.4g} steps={result.n_steps} max_substeps={result.max_substeps} "
          f"wall_s={result.wall_time_s:.2f} cell_steps_per_s={result.cell_steps_per_s:.3g} "
          f"large_mass_drift={result.large_mass_drift:.3g}")
    print(f"l1_error_mm={result.l1_error_mm:.6f}")
    return 0


def _validation_summary(args) -> int:
    import pandas as pd

    from hetmill.common.stage_file import atomic_path
    from hetmill.scenes.validation.plots import error_against_M_plot

    table = pd.concat([pd.read_csv(path) for path in args.errors], ignore_index=True)
    table = table.sort_values(["mechanism", "lattice", "scheme", "M", "seed"])
    with atomic_path(args.table) as tmp:
        table.to_csv(tmp, index=False)
    error_against_M_plot(args.table, args.plot)
    print(table.to_string(index=False))
    return 0


def _mill(args) -> int:
    from hetmill.api.mill import MillConfig, output_children, run_mill
    from hetmill.scenes.mill.params import read_run_params, run_kinematics_file

    if (args.config is None) == (args.params is None):
        raise ValueError("give either a config file or --params (not both)")
    if args.params is not None:
        config, kinematics_path = read_run_params(args.params), None
    else:
        config = MillConfig.from_yaml(args.config, args.run_name)
        kinematics_path = run_kinematics_file(args.config, args.run_name)
    kinematics_path = args.kinematics or kinematics_path
    if kinematics_path is None:
        raise ValueError(f"{args.config or args.params}: no kinematics file (give `kinematics:` or --kinematics)")
    out = Path(args.out)
    power_kw = mill_power_kw(args.dem_summary) if args.dem_summary else None
    if args.dem_summary:
        from liggghts_inputs.runner import charge_power_per_mass_w_kg

        config = config.with_dem_power(charge_power_per_mass_w_kg(args.dem_summary))
    # the processes that write the files import matplotlib, pandas and xarray while the loop runs
    with output_children() as children:
        run = run_mill(kinematics_path, config, checkpoint=out / "checkpoint.npz", progress=not args.quiet)
        info = run.write(out, run=args.run_name or out.name, power_kw=power_kw, animation=args.animation,
                         children=children)
    print(f"revolutions={info['revolutions']:.3g} steps={info['n_steps']} wall_s={info['wall_s_loop']:.1f} "
          f"substeps_max={info['substeps_max']} cell_substeps_per_s={info['cell_substeps_per_s']:.3g} "
          f"outer_d50_mm={info['outer_quarter_d50_mm']:.2f} inner_d50_mm={info['inner_quarter_d50_mm']:.2f}")
    e = info["engineering"]
    print(f"f80_mm={e['f80_mm']:.4g} p80_mm={e['p80_mm']:.4g} specific_energy_kwh_t={e['specific_energy_kwh_t']}")
    print(f"d50_mm={info['d50_mm']:.3f} product_d50_mm={info['product_d50_mm']:.3f}")
    return 0


def mill_power_kw(path) -> float | None:
    """The mill's net power (kW) from a DEM run's dem_summary.json (needs the mill's length_m)."""
    from liggghts_inputs.runner import mill_net_power_kw

    power_kw = mill_net_power_kw(path)
    if power_kw is None:
        print(f"note: {path} has the power per metre only (no length_m under the mill): no specific energy")
    return power_kw


def _mill_ensemble(args) -> int:
    from hetmill.scenes.mill.compare import ensemble_summary

    table = ensemble_summary(args.runs, args.table, args.plot, args.title)
    print(table[["statistic", "run", "p80_mm", "specific_energy_kwh_t"]].to_string(index=False))
    return 0


def _mill_compare(args) -> int:
    from hetmill.scenes.mill.compare import group_summary

    ore = None if args.mia is None else {"name": args.ore or "ore", "smc_mia": args.mia, "bond_wi": args.wi}
    table = group_summary(args.tables, args.table, args.plot, args.x, args.title, ore)
    print(table[[args.x, "p80_mm", "specific_energy_kwh_t", "members"]].to_string(index=False))
    return 0


def _gallery(args) -> int:
    from hetmill.scenes.report_gallery import write_gallery

    print(write_gallery(args.folder, args.out, args.title, args.description))
    return 0


def _lab_drum(args) -> int:
    from dataclasses import replace

    from hetmill.api.lab_drum import run_lab_drum
    from hetmill.scenes.lab_drum.params import load_scene_config, read_lab_drum_params

    overrides = {k: v for k, v in dict(M=args.M, seed=args.seed, mixing_l=args.mixing_l, c0_per_s=args.c0,
                                       revolutions=args.revolutions, swap_passes=args.swap_passes).items()
                 if v is not None}
    if (args.config is None) == (args.params is None):
        raise ValueError("give either a config file (with --scene) or --params (not both)")
    if args.params is not None:
        config = replace(read_lab_drum_params(args.params), **overrides)
    else:
        if args.scene is None:
            raise ValueError(f"{args.config}: choose the scene with --scene")
        config, _ = load_scene_config(args.config, args.scene, **overrides)
    info = run_lab_drum(args.kinematics, config, progress=not args.quiet).write(args.out)
    name = "lacey_index" if config.scene == "mixing" else "segregation_index"
    print(f"steps={info['steps']} swap_passes={info['swap_passes']} wall_s={info['wall_s']:.1f} "
          f"{name}_final={info[name + '_final']:.4f}")
    if config.scene == "segregation":
        print(f"revolutions_to_90_percent={info['revolutions_to_90_percent']:.3f} "
              f"core_small_fraction={info['core_small_fraction_final']:.3f} "
              f"outer_small_fraction={info['outer_small_fraction_final']:.3f}")
    return 0


def _lab_summary(args) -> int:
    from hetmill.scenes.lab_drum.output import seed_summary

    table = seed_summary(args.runs, args.table, args.plot, args.label)
    print(table.iloc[[0, len(table) // 2, -1]].to_string(index=False))
    return 0


def _lab_sweep(args) -> int:
    import json

    from hetmill.api.kinematics import load_kinematics
    from hetmill.scenes.lab_drum.output import sweep_summary

    groups = {}
    for folder in args.runs:
        config = json.loads((Path(folder) / "summary.json").read_text())["config"]
        value = config["mixing_l"] if config["scene"] == "mixing" else config["c0_per_s"]
        groups.setdefault(value, []).append(folder)
    table = sweep_summary(groups, load_kinematics(args.kinematics), args.table, args.index_plot,
                          args.states_plot, args.title)
    print(table.to_string(index=False))
    return 0


def _calibrate(args) -> int:
    from dataclasses import replace

    from hetmill.api.kinematics import load_kinematics
    from hetmill.common.provenance import read_params
    from hetmill.common.stage_file import write_json_atomic
    from hetmill.scenes.lab_drum.params import load_scene_config, read_lab_drum_params
    from hetmill.scenes.lab_drum.run import calibrate

    if (args.config is None) == (args.params is None):
        raise ValueError("give either a config file or --params (not both)")
    if args.params is not None:   # the calibration rule's resolved base run and settings
        settings = read_params(args.params, "calibration")
        base = read_lab_drum_params(args.params)
    else:
        _, section = load_scene_config(args.config, args.scene)
        settings = section.get("calibration") or {}
        base, _ = load_scene_config(args.config, args.scene)
    base = replace(base, **{k: v for k, v in (("M", args.M or settings.get("M")), ("seed", args.seed),
                                              ("revolutions", args.revolutions or settings.get("revolutions")))
                            if v is not None})
    settings = {**settings,
                **{k: v for k, v in (("target", args.target), ("bracket", args.bracket)) if v is not None}}
    if "target" not in settings or "bracket" not in settings:
        raise ValueError(f"lab_scenes.{args.scene}.calibration needs a target and a bracket (or --target, --bracket)")
    kin = load_kinematics(args.kinematics)
    # a setting not given is calibrate()'s default (defined there only)
    given = {key: kind(settings[key]) for key, kind in (("fraction", float), ("rel_tol", float), ("max_evaluations", int))
             if key in settings}
    report = calibrate(kin, base, float(settings["target"]), tuple(float(b) for b in settings["bracket"]), **given,
                       progress=not args.quiet)
    report["kinematics"] = str(args.kinematics)
    write_json_atomic(args.out, report)
    for run in report["runs"]:
        print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in run.items()))
    if report["found"]:
        print(f"calibrated {report['parameter']}={report['value']:.4g}")
    else:
        print(f"no root in the bracket: {report['message']}")
    return 0


def _collecting_verb(verbs, name: str, help: str, inputs: tuple[str, str], run, label: str | None = "--title"):
    """A verb that collects the outputs of several runs into one table (--table, CSV) and
    one plot (--plot); inputs: (name, help) of its positional list; label: the option
    that titles the plot (None: none)."""
    verb = verbs.add_parser(name, help=help)
    verb.add_argument(inputs[0], nargs="+", help=inputs[1])
    verb.add_argument("--table", required=True)
    verb.add_argument("--plot", required=True)
    if label is not None:
        verb.add_argument(label, default="")
    verb.set_defaults(run=run)
    return verb


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hetmill", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    verbs = parser.add_subparsers(dest="verb", required=True)
    for stage, what in (("dem", "LIGGGHTS run folder of a mill: prepare, run, snapshot (hetmill dem -h)"),
                        ("fields", "coarse-grain a DEM dump into fields.npz (hetmill fields -h)"),
                        ("kinematics", "streamlines and Voronoi graph of a fields.npz or a drum (hetmill kinematics -h)")):
        verbs.add_parser(stage, help=what, add_help=False)
    v = verbs.add_parser("validate", help="bidisperse segregation/mixing on a validation lattice (docs/model.md §3)")
    v.add_argument("mechanism", nargs="?", choices=["segregation", "mixing"])
    v.add_argument("--params", help="params.json of the case's folder, written by its Snakemake rule "
                                    "(instead of the options below)")
    v.add_argument("--lattice", choices=["structured", "unstructured"])
    v.add_argument("--scheme", choices=["paper", "pair"])
    v.add_argument("--M", type=int, help="heterarchical cells per point")
    v.add_argument("--seed", type=int)
    v.add_argument("--grad-pk", type=float, help="kinetic-pressure gradient, N/m³ (+z)")
    v.add_argument("--c0", type=float, help="segregation rate parameter c_o, 1/s")
    v.add_argument("--D", type=float, help="diffusivity, m²/s")
    v.add_argument("--cells-per-side", type=int,
                   help="structured: cells per side; unstructured: sqrt of the number of points")
    v.add_argument("--permute-partners", action="store_true",
                   help="pair scheme: pair cells across an edge by a random permutation, not the same z")
    v.add_argument("--p-max", type=float,
                   help="largest swap probability per step: sets Δt (smaller is more accurate and slower)")
    v.add_argument("--lloyd-iterations", type=int,
                   help="unstructured: Lloyd relaxations of the random points (0: raw random Voronoi cells)")
    v.add_argument("--out", required=True, help="output folder")
    v.add_argument("--quiet", action="store_true", help="no progress line")
    v.set_defaults(run=_validate)
    _collecting_verb(verbs, "validation-summary", "collect validation error rows into one table and plot",
                     ("errors", "error.csv files of validation runs"), _validation_summary, label=None)
    mill = verbs.add_parser("mill", help="crushing + segregation + mixing along the streamlines of a mill (docs/model.md §4)")
    mill.add_argument("config", nargs="?",
                      help="YAML: mill_solver defaults and runs (the pipeline config), or one flat run")
    mill.add_argument("--params", help="params.json of the run's folder, written by its Snakemake rule: the "
                                       "resolved parameters, instead of a config file")
    mill.add_argument("--run", dest="run_name", help="name under `runs:` (needed when the file has several)")
    mill.add_argument("--kinematics", help="kinematics.npz (overrides the file's `kinematics:`)")
    mill.add_argument("--out", required=True, help="output folder (a checkpoint there is resumed)")
    animation = mill.add_mutually_exclusive_group()
    animation.add_argument("--animation", dest="animation", action="store_true", default=None,
                           help="write the d50 GIF (the default of batch runs)")
    animation.add_argument("--no-animation", dest="animation", action="store_false",
                           help="skip the d50 GIF (the default of continuous runs, hundreds of revolutions long)")
    mill.add_argument("--dem-summary", help="dem_summary.json of the run's DEM: its net power gives the specific "
                                            "energy and work index")
    mill.add_argument("--quiet", action="store_true", help="no progress line")
    mill.set_defaults(run=_mill)
    _collecting_verb(verbs, "mill-ensemble", "mean and spread of P80 and specific energy over seeds",
                     ("runs", "mill run folders (engineering.csv, sieves.csv), one per seed"), _mill_ensemble)
    compare = _collecting_verb(verbs, "mill-compare", "P80 and specific energy of several runs against one variable",
                               ("tables", "engineering.csv of runs or ensemble.csv of ensembles"), _mill_compare)
    compare.add_argument("--x", default="throughput_t_per_h", help="column to sort and plot against")
    compare.add_argument("--ore", help="the runs' ore (a name for the plot)")
    compare.add_argument("--mia", type=float, help="the ore's SMC M_ia (kWh/t): Morrell's line beside P80 against E")
    compare.add_argument("--wi", type=float, help="the ore's Bond work index (kWh/t): Bond's line beside it")
    gallery = verbs.add_parser("gallery", help="one HTML page of a folder's PNG figures and JSON records (the report)")
    gallery.add_argument("folder")
    gallery.add_argument("--out", required=True)
    gallery.add_argument("--title", required=True)
    gallery.add_argument("--description", default="")
    gallery.set_defaults(run=_gallery)
    lab = verbs.add_parser("lab-drum", help="a lab drum without crushing: mixing or segregation (paper §4)")
    lab.add_argument("config", nargs="?", help="pipeline YAML with a lab_scenes: section")
    lab.add_argument("--params", help="params.json of the run's folder, written by its Snakemake rule: the "
                                      "resolved lab-drum parameters, instead of a config file")
    lab.add_argument("--scene", choices=["mixing", "segregation"])
    lab.add_argument("--kinematics", required=True, help="kinematics.npz of the drum")
    lab.add_argument("--out", required=True, help="output folder")
    lab.add_argument("--M", type=int, help="heterarchical cells per point (default: the first of the config's M)")
    lab.add_argument("--seed", type=int)
    lab.add_argument("--mixing-l", type=float, help="l of Eq. 9 (mixing)")
    lab.add_argument("--c0", type=float, help="segregation rate c_o, 1/s")
    lab.add_argument("--revolutions", type=float)
    lab.add_argument("--swap-passes", type=int, help="swap passes per advection step")
    lab.add_argument("--quiet", action="store_true")
    lab.set_defaults(run=_lab_drum)
    _collecting_verb(verbs, "lab-summary", "mean and spread of a lab-drum index over seeds",
                     ("runs", "lab-drum output folders (same scene and parameters)"), _lab_summary, label="--label")
    sweep = verbs.add_parser("lab-sweep", help="index and final states against l or c_o (paper Fig. A1, A2)")
    sweep.add_argument("runs", nargs="+", help="lab-drum output folders, grouped by their l or c_o")
    sweep.add_argument("--kinematics", required=True)
    sweep.add_argument("--table", required=True)
    sweep.add_argument("--index-plot", required=True)
    sweep.add_argument("--states-plot", required=True)
    sweep.add_argument("--title", default="")
    sweep.set_defaults(run=_lab_sweep)
    cal = verbs.add_parser("calibrate", help="bisect c_o (segregation) or l (mixing) to a target (paper §4)")
    cal.add_argument("scene", choices=["segregation", "mixing"])
    cal.add_argument("config", nargs="?", help="pipeline YAML with lab_scenes.<scene>.calibration")
    cal.add_argument("--params", help="params.json of the calibration, written by its Snakemake rule "
                                      "(the base run and the settings), instead of a config file")
    cal.add_argument("--kinematics", required=True)
    cal.add_argument("--out", required=True, help="calibration report (JSON)")
    cal.add_argument("--target", type=float,
                     help="segregation: revolutions to reach 90 %% of the final index; mixing: Lacey index after the run")
    cal.add_argument("--bracket", type=float, nargs=2, help="lo hi of c_o (1/s) or l")
    cal.add_argument("--M", type=int)
    cal.add_argument("--seed", type=int)
    cal.add_argument("--revolutions", type=float, help="length of every run")
    cal.add_argument("--quiet", action="store_true")
    cal.set_defaults(run=_calibrate)
    return parser


def _stage_commands() -> dict:
    """Stages with a command line of their own, run as `hetmill <name> ARGS`."""
    from coarse_grain.cli import main as fields
    from hetmill.kinematics.__main__ import main as kinematics
    from liggghts_inputs.__main__ import main as dem

    return {"dem": dem, "fields": fields, "kinematics": kinematics}


STAGES = ("dem", "fields", "kinematics")


# verbs whose --out is a folder of their stage (hetmill.common.output_folder): refused if it
# holds another stage's output, and locked against a second run while they run
FOLDER_VERBS = {"validate": "validation", "mill": "mill", "lab-drum": "lab_drum"}


def main(argv=None) -> int:
    from hetmill.common.exits import run_command

    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in STAGES:
        return _stage_commands()[argv[0]](argv[1:])
    args = build_parser().parse_args(argv)
    return run_command(f"hetmill {args.verb}", lambda: _run_verb(args))


def _run_verb(args) -> int:
    from hetmill.common.output_folder import own_folder

    if args.verb in FOLDER_VERBS:
        with own_folder(args.out, FOLDER_VERBS[args.verb]):
            return args.run(args)
    return args.run(args)
