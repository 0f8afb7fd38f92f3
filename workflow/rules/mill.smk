# Mill stage: crushing + segregation + mixing along the streamlines of a mill's DEM
# kinematics (hetmill.solver, docs/mill.md). One folder per run,
# <results>/mill/<run>-<params_hash(resolved run config, kinematics folder)>, so the
# DEM, fields and kinematics are re-used when only a solver parameter changes.
# The rule passes the run's resolved parameters (the values the folder hash is made
# of, `--config` overrides included) to the CLI as JSON, so the solver runs exactly
# what the DAG was keyed on.
import json

from hetmill.solver import MillConfig, resolve_run

MILL_RUNS = config.get("runs", {})
MILL_OUTPUTS = ["summary.json", "psd.csv", "psd_cdf.png", "d50_field.vtp", "d50_field.png", "tracers.csv",
                "tracers.png", "history.csv", "d50.gif", "run.json"]
# what `snakemake --report` shows of each run: figures, the PSD table and the run's parameters
MILL_REPORTED = {"psd_cdf.png", "d50_field.png", "tracers.png", "d50.gif", "psd.csv", "summary.json", "run.json"}


def mill_output(name):
    path = f"{RESULTS}/mill/{{run}}-{{mhash}}/{name}"
    if name not in MILL_REPORTED:
        return path
    return report(path, caption=f"../report/mill_{name.replace('.', '_')}.rst", category="Mill runs",
                  subcategory="{run}-{mhash}", labels={"run": "{run}", "file": name})


def mill_run_config(run):
    values, _ = resolve_run(config, run)
    try:
        MillConfig.from_dict(values)
    except (TypeError, ValueError) as error:
        raise ValueError(f"config runs.{run}: {error}") from None
    return values


def mill_kinematics_folder(run):
    """Kinematics of the run's source mill: its DEM run -> fields -> kinematics."""
    source = MILL_RUNS[run]["source"]
    if source not in MILLS:
        raise ValueError(f"config runs.{run}.source: no mill '{source}' under 'mills:' (have {sorted(MILLS)})")
    return kinematics_folder_for_dem(run_folder_name(MILLS[source]))


def mill_folder(run):
    params = {"mill": mill_run_config(run), "kinematics": Path(mill_kinematics_folder(run)).name}
    return f"{RESULTS}/mill/{run}-{params_hash(params)}"


def mill_run_json(wildcards):
    """The run's resolved parameters, for the CLI; a folder whose hash is not the
    config's would hold another run's results, so it is refused."""
    expected = Path(mill_folder(wildcards.run)).name
    if f"{wildcards.run}-{wildcards.mhash}" != expected:
        raise ValueError(f"mill folder {wildcards.run}-{wildcards.mhash} does not match the config ({expected})")
    return json.dumps(mill_run_config(wildcards.run), sort_keys=True)


for _run in MILL_RUNS:
    mill_run_config(_run)  # fail at DAG build, naming the run


rule mill_run:
    input:
        kinematics=lambda wildcards: mill_kinematics_folder(wildcards.run),
    output:
        [mill_output(name) for name in MILL_OUTPUTS],
    wildcard_constraints:
        run="|".join(MILL_RUNS) or "no_mill_run",
        mhash=r"[0-9a-f]{8}",
    params:
        run_json=mill_run_json,
        out=lambda wildcards, output: Path(output[0]).parent,
    log:
        f"{RESULTS}/logs/mill/{{run}}-{{mhash}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/mill/{{run}}-{{mhash}}.tsv"
    threads: 2
    resources:
        mem_mb=6000,
        runtime=60,
    shell:
        "NUMBA_NUM_THREADS={threads} {PYTHON} -m hetmill mill --params-json {params.run_json:q} "
        "--kinematics {input.kinematics}/kinematics.npz --out {params.out} --quiet > {log} 2>&1"


# The mill runs need the DEM fields (workflow/rules/fields.smk, `fields_folder`): only
# when that rule file is part of the DAG are they targets.
if "fields_folder" in globals():
    for _run, _spec in MILL_RUNS.items():
        (PAPER_TARGETS if _spec.get("target") == "paper" else FINAL_TARGETS).append(f"{mill_folder(_run)}/summary.json")
