# Lab drums without crushing (paper section 4, Appendix A; hetmill.scenes.lab_drum.run,
# docs/lab_drums.md): the mixing and segregation scenes on the analytic kinematics of
# `lab_drums:` (workflow/rules/kinematics.smk), no DEM. One folder per run,
# <results>/lab_drums/<scene>_M<M>_<l|c0><value>_seed<seed>-<hash of its resolved
# config (from the merged config, every --configfile and --config included), kinematics
# folder and code>, which the rule writes to params.json there for the CLI; summaries
# over seeds, the sweeps and the calibrations are built from those folders.
import re
from dataclasses import asdict

from hetmill.scenes.lab_drum.params import scene_config

LAB = config.get("lab_scenes", {})
LAB_DIR = f"{RESULTS}/lab_drums"
LAB_PARAMETER = {"mixing": ("l", "mixing_l"), "segregation": ("c0", "c0_per_s")}
LAB_RUN_OUTPUTS = ["index.csv", "states.npz", "states.vtp", "states.png", "summary.json", "run.json", PARAMS_NAME]
# what `snakemake --report` shows of each run (workflow/report/lab_<file>.rst)
LAB_REPORTED = {"index.csv", "states.png", "summary.json"}


def lab_output(name):
    path = f"{LAB_DIR}/{{run}}-{{lhash}}/{name}"
    if name not in LAB_REPORTED:
        return path
    return report(path, caption=f"../report/lab_{name.replace('.', '_')}.rst", category="Lab drum runs",
                  subcategory="{run}", labels={"run": "{run}", "file": name})


def lab_report(path, caption, category, subcategory, file):
    """A collected lab-drum output (summary, sweep, calibration) as it appears in the report."""
    return report(path, caption=f"../report/{caption}", category=category, subcategory=subcategory,
                  labels={"name": subcategory, "file": file})


def _lab_section(scene):
    section = LAB[scene]
    if section["drum"] not in LAB_DRUMS:
        raise ValueError(f"config lab_scenes.{scene}.drum: no drum '{section['drum']}' under 'lab_drums:' "
                         f"(have {sorted(LAB_DRUMS)})")
    return section


def _lab_seeds(scene):
    return _lab_section(scene).get("seeds", LAB.get("seeds", [1]))


LAB_RUNS = {}  # run name -> (scene, overrides of scene_config)


def lab_run(scene, M, seed, value=None):
    """Name of one run (registered for the rule); value: l or c_o, default the scene's."""
    tag, key = LAB_PARAMETER[scene]
    value = float(_lab_section(scene)[key] if value is None else value)
    name = f"{scene}_M{M}_{tag}{value:g}_seed{seed}"
    LAB_RUNS[name] = (scene, {"M": int(M), "seed": int(seed), key: value})
    return name


def lab_kinematics(scene):
    return kinematics_folder_for_drum(_lab_section(scene)["drum"])


def lab_resolved(name):
    """What a run's folder hash is made of, and its params.json holds."""
    scene, overrides = LAB_RUNS[name]
    try:
        resolved = asdict(scene_config(config, scene, **overrides))
    except ValueError as error:
        raise ValueError(f"config lab_scenes.{scene}: {error}") from None
    return {"lab_drum": resolved, "kinematics": Path(lab_kinematics(scene)).name, "code": STAGE_CODE["lab_drum"]}


def lab_folder(name):
    return f"{LAB_DIR}/{name}-{params_hash(lab_resolved(name))}"


def lab_group(scene, M, value=None, seeds=None):
    """Run folders of one (scene, M, value) over the seeds, and the group's name."""
    names = [lab_run(scene, M, seed, value) for seed in (seeds or _lab_seeds(scene))]
    return names[0].rsplit("_seed", 1)[0], [lab_folder(n) for n in names]


LAB_GROUPS = {}  # group name -> run folders (mean over seeds)
LAB_SWEEPS = {}  # scene -> run folders of the sweep
if LAB:
    for _scene in ("mixing", "segregation"):
        if _scene not in LAB:
            continue
        _section = _lab_section(_scene)
        for _M in _section.get("M", [1]):
            _name, _folders = lab_group(_scene, _M)
            LAB_GROUPS[_name] = _folders
            FINAL_TARGETS.extend([f"{LAB_DIR}/summary/{_name}.csv", *[f"{f}/states.png" for f in _folders]])
        for _M in _section.get("paper_M", []):
            _name, _folders = lab_group(_scene, _M, seeds=_lab_seeds(_scene)[:1])
            PAPER_TARGETS.extend(f"{f}/states.png" for f in _folders)
        if _section.get("sweep"):
            _sweep_M = _section.get("sweep_M", _section.get("M", [1])[0])
            LAB_SWEEPS[_scene] = [f for v in _section["sweep"] for f in lab_group(_scene, _sweep_M, v)[1]]
            PAPER_TARGETS.append(f"{LAB_DIR}/sweep/{_scene}.csv")
        if _section.get("calibration"):
            PAPER_TARGETS.append(f"{LAB_DIR}/calibration/{_scene}.json")


def _lab_params_file(wildcards):
    expected = Path(lab_folder(wildcards.run)).name.rsplit("-", 1)[1]
    if wildcards.lhash != expected:
        raise ValueError(f"lab drum folder hash {wildcards.lhash} does not match the config ({expected})")
    return canonical_json(lab_resolved(wildcards.run))


def _calibration_resolved(scene):
    return {"lab_drum": asdict(scene_config(config, scene)), "calibration": LAB[scene].get("calibration") or {},
            "kinematics": Path(lab_kinematics(scene)).name, "code": STAGE_CODE["lab_drum"]}


rule lab_drum_run:
    input:
        kinematics=lambda wildcards: lab_kinematics(LAB_RUNS[wildcards.run][0]),
    output:
        [lab_output(name) for name in LAB_RUN_OUTPUTS],
    wildcard_constraints:
        run="|".join(map(re.escape, LAB_RUNS)) or "no_lab_run",
        lhash=r"[0-9a-f]{8}",
    params:
        params_file=lambda wildcards, output: Path(output[0]).parent / PARAMS_NAME,
        resolved=_lab_params_file,
        out=lambda wildcards, output: Path(output[0]).parent,
    log:
        f"{RESULTS}/logs/lab_drums/{{run}}-{{lhash}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/lab_drums/{{run}}-{{lhash}}.tsv"
    threads: lambda wildcards: 1 if LAB_RUNS[wildcards.run][1]["M"] <= 10 else 2
    resources:
        mem_mb=lambda wildcards: 1000 + 8 * LAB_RUNS[wildcards.run][1]["M"],
        runtime=lambda wildcards: 20 + LAB_RUNS[wildcards.run][1]["M"] // 5,
    shell:
        WRITE_PARAMS + "NUMBA_NUM_THREADS={threads} python -m hetmill lab-drum --params {params.params_file} "
        "--kinematics {input.kinematics}/kinematics.npz --out {params.out} --quiet > {log} 2>&1"


rule lab_drum_summary:
    input:
        lambda wildcards: [f"{f}/index.csv" for f in LAB_GROUPS[wildcards.group]],
    output:
        table=lab_report(f"{LAB_DIR}/summary/{{group}}.csv", "lab_summary.rst", "Lab drum summaries", "{group}", "table"),
        plot=lab_report(f"{LAB_DIR}/summary/{{group}}.png", "lab_summary.rst", "Lab drum summaries", "{group}", "figure"),
    wildcard_constraints:
        group="|".join(map(re.escape, LAB_GROUPS)) or "no_lab_group",
    params:
        runs=lambda wildcards: " ".join(LAB_GROUPS[wildcards.group]),
    log:
        f"{RESULTS}/logs/lab_drums/summary_{{group}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/lab_drums/summary_{{group}}.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "python -m hetmill lab-summary {params.runs} --table {output.table} --plot {output.plot} "
        "--label '{wildcards.group}' > {log} 2>&1"


rule lab_drum_sweep:
    input:
        runs=lambda wildcards: [f"{f}/summary.json" for f in LAB_SWEEPS[wildcards.scene]],
        kinematics=lambda wildcards: lab_kinematics(wildcards.scene),
    output:
        table=lab_report(f"{LAB_DIR}/sweep/{{scene}}.csv", "lab_sweep.rst", "Lab drum sweeps", "{scene}", "table"),
        index_plot=lab_report(f"{LAB_DIR}/sweep/{{scene}}_index.png", "lab_sweep.rst", "Lab drum sweeps", "{scene}",
                              "index"),
        states_plot=lab_report(f"{LAB_DIR}/sweep/{{scene}}_states.png", "lab_sweep.rst", "Lab drum sweeps", "{scene}",
                               "states"),
    wildcard_constraints:
        scene="mixing|segregation",
    params:
        runs=lambda wildcards: " ".join(LAB_SWEEPS[wildcards.scene]),
        title=lambda wildcards: ("Fig. A1: mixing after 1 revolution against l" if wildcards.scene == "mixing"
                                 else "Fig. A2: segregation against c_o"),
    log:
        f"{RESULTS}/logs/lab_drums/sweep_{{scene}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/lab_drums/sweep_{{scene}}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "python -m hetmill lab-sweep {params.runs} --kinematics {input.kinematics}/kinematics.npz --table {output.table} "
        "--index-plot {output.index_plot} --states-plot {output.states_plot} --title '{params.title}' > {log} 2>&1"


rule lab_drum_calibration:
    input:
        kinematics=lambda wildcards: lab_kinematics(wildcards.scene),
    output:
        report=lab_report(f"{LAB_DIR}/calibration/{{scene}}.json", "lab_calibration.rst", "Lab drum calibrations",
                          "{scene}", "report"),
        params_file=f"{LAB_DIR}/calibration/{{scene}}.{PARAMS_NAME}",
    wildcard_constraints:
        scene="mixing|segregation",
    params:
        params_file=lambda wildcards, output: output.params_file,
        resolved=lambda wildcards: canonical_json(_calibration_resolved(wildcards.scene)),  # a change re-runs it
    log:
        f"{RESULTS}/logs/lab_drums/calibration_{{scene}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/lab_drums/calibration_{{scene}}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=120,
    shell:
        WRITE_PARAMS + "NUMBA_NUM_THREADS={threads} python -m hetmill calibrate {wildcards.scene} --params {params.params_file} "
        "--kinematics {input.kinematics}/kinematics.npz --out {output.report} --quiet > {log} 2>&1"
