# DEM stage: one LIGGGHTS run folder per mill, results/dem/<mill>-<params_hash of that mill's
# DEM parameters>, so a change anywhere downstream re-uses it. Parameters are validated
# (liggghts_inputs.parameters) when the DAG is built, before any job runs.
# No `cache:` directive: Snakemake's between-workflow cache takes one output file or a
# multiext() without folders, and a run is the summary plus dump/particles.dump.
import json

from liggghts_inputs.parameters import MillParameters
from liggghts_inputs.prepare import run_folder_name

DEM = config.get("dem", {})
MILLS = {name: MillParameters.from_config(name, section)
         for name, section in config.get("mills", {}).items()}
DEM_RUNS = {run_folder_name(params): name for name, params in MILLS.items()}
for _mill in DEM.get("targets", []):
    if _mill not in MILLS:
        raise ValueError(f"config dem.targets: no mill '{_mill}' under 'mills:' (have {sorted(MILLS)})")


# LIGGGHTS under MPI: `dem.threads` > 1 runs `mpirun -np <threads>` (liggghts_inputs.runner).
# On SLURM (profiles/slurm) such a run is an MPI job of the executor plugin: <threads> tasks
# of one CPU on one node (sbatch --ntasks=<threads> --nodes=1 --cpus-per-task=1). A serial
# run is an ordinary one-CPU job: the plugin refuses `mpi` with a single task. The runner
# starts LIGGGHTS without the job's SLURM variables, so mpirun uses the node it is on.
DEM_THREADS = DEM.get("threads", 1)
DEM_MPI_RESOURCES = (dict(mpi="mpirun", tasks=DEM_THREADS, nodes=1, cpus_per_task=1)
                     if DEM_THREADS > 1 else {})


def dem_folder(mill):
    """Run folder of a configured mill (what downstream stages take as input)."""
    return f"{RESULTS}/dem/{run_folder_name(MILLS[mill])}"


wildcard_constraints:
    dem_run="|".join(DEM_RUNS) or "no-mills",


rule dem_prepare:
    output:
        input_file=f"{RESULTS}/dem/{{dem_run}}/in.mill",
        shell_stl=f"{RESULTS}/dem/{{dem_run}}/shell.stl",
        run_json=f"{RESULTS}/dem/{{dem_run}}/run.json",
    params:
        mill=lambda w: DEM_RUNS[w.dem_run],
        mill_json=lambda w: json.dumps(config["mills"][DEM_RUNS[w.dem_run]]),
        folder=f"{RESULTS}/dem/{{dem_run}}",
    log:
        f"{RESULTS}/logs/dem/{{dem_run}}.prepare.log",
    benchmark:
        f"{RESULTS}/benchmarks/dem/{{dem_run}}.prepare.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "{PYTHON} -m liggghts_inputs prepare --mill {params.mill} --params-json {params.mill_json:q} "
        "{params.folder} > {log} 2>&1"


rule dem_run:
    input:
        rules.dem_prepare.output,
    output:
        summary=f"{RESULTS}/dem/{{dem_run}}/dem_summary.json",
        dump=f"{RESULTS}/dem/{{dem_run}}/dump/particles.dump",
    params:
        folder=f"{RESULTS}/dem/{{dem_run}}",
    log:
        f"{RESULTS}/logs/dem/{{dem_run}}.run.log",
    benchmark:
        f"{RESULTS}/benchmarks/dem/{{dem_run}}.run.tsv"
    threads: DEM_THREADS
    resources:
        mem_mb=2000,
        runtime=30,
        **DEM_MPI_RESOURCES,
    shell:
        "{PYTHON} -m liggghts_inputs run {params.folder} --threads {threads} > {log} 2>&1"


rule dem_snapshot:
    input:
        summary=rules.dem_run.output.summary,
        dump=rules.dem_run.output.dump,
    output:
        f"{RESULTS}/dem/{{dem_run}}/snapshot.png",
    params:
        folder=f"{RESULTS}/dem/{{dem_run}}",
    log:
        f"{RESULTS}/logs/dem/{{dem_run}}.snapshot.log",
    benchmark:
        f"{RESULTS}/benchmarks/dem/{{dem_run}}.snapshot.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "{PYTHON} -m liggghts_inputs snapshot {params.folder} {output} > {log} 2>&1"


FINAL_TARGETS += [f"{dem_folder(mill)}/{name}" for mill in DEM.get("targets", [])
                  for name in ("dem_summary.json", "snapshot.png")]
