# Kinematics: stream function, closed streamlines, equal-mass material points and
# their Voronoi graph (hetmill.kinematics, docs/kinematics.md).
# Output folders are <results>/kinematics/<source>-<hash>, hash = params_hash of the
# field source and the kinematics parameters only, so a solver change re-uses them.
from hetmill.provenance import params_hash

KINEMATICS = config["kinematics"]
LAB_DRUMS = config.get("lab_drums", {})
# Each kinematics folder holds kinematics.npz, report.json, streamlines.vtp, tessellation.vtp,
# streamlines.png, tessellation.png, mass_histogram.png and run.json (a drum's also fields.npz).


def kinematics_params(overrides=None):
    o = overrides or {}
    return {k: o.get(k, KINEMATICS[k]) for k in ("n_streamlines", "steps_per_revolution")}


def drum_params(drum):
    return {k: v for k, v in LAB_DRUMS[drum].items() if k not in ("n_streamlines", "steps_per_revolution")}


def drum_hash(drum):
    return params_hash({"drum": drum_params(drum), **kinematics_params(LAB_DRUMS[drum])})


def fields_hash(name):
    return params_hash({"fields": name, **kinematics_params()})


def kinematics_folder_for_drum(drum):
    """Folder of a lab drum's kinematics, for downstream (solver) rules."""
    return f"{RESULTS}/kinematics/{drum}-{drum_hash(drum)}"


def kinematics_folder_for_fields(name):
    """Folder of the kinematics of results/fields/<name>/fields.npz (a DEM field)."""
    return f"{RESULTS}/kinematics/{name}-{fields_hash(name)}"


def kinematics_folder_for_dem(dem_run):
    """Kinematics folder of DEM run "<mill>-<demhash>" (uses fields_folder of workflow/rules/fields.smk)."""
    return kinematics_folder_for_fields(Path(fields_folder(dem_run)).name)


def _checked(expected, wildcards):
    if wildcards.khash != expected:
        raise ValueError(f"kinematics folder hash {wildcards.khash} does not match the config ({expected})")


def _drum_cli(wildcards):
    _checked(drum_hash(wildcards.drum), wildcards)
    d = LAB_DRUMS[wildcards.drum]
    k = kinematics_params(d)
    return (f"--diameter {d['diameter']} --speed-rpm {d['speed_rpm']} --fill-fraction {d['fill_fraction']} "
            f"--repose-angle-deg {d['repose_angle_deg']} --grain-size-mm {d['grain_size_mm']} "
            f"--particle-density {d['particle_density']} --solid-fraction {d['solid_fraction']} "
            f"--layer-thickness-ratio {d['layer_thickness_ratio']} --grid-cells {d['grid_cells']} "
            f"--n-streamlines {k['n_streamlines']} --steps-per-revolution {k['steps_per_revolution']} "
            f"--title {wildcards.drum}")


rule kinematics_drum:
    output:
        # one folder, as kinematics_fields (plus the analytic fields.npz)
        report(directory(f"{RESULTS}/kinematics/{{drum}}-{{khash}}"), patterns=["{file}.png", "{file}.json"],
               caption="../report/kinematics.rst", category="Kinematics", subcategory="{drum}-{khash}"),
    wildcard_constraints:
        drum="|".join(LAB_DRUMS) or "no_lab_drum",
        khash=r"[0-9a-f]{8}",
    params:
        options=_drum_cli,
    log:
        f"{RESULTS}/logs/kinematics/{{drum}}-{{khash}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/kinematics/{{drum}}-{{khash}}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "{PYTHON} -m hetmill.kinematics drum {params.options} --out {output} > {log} 2>&1"


def _fields_cli(wildcards):
    _checked(fields_hash(wildcards.name), wildcards)
    k = kinematics_params()
    return f"--n-streamlines {k['n_streamlines']} --steps-per-revolution {k['steps_per_revolution']}"


rule kinematics_fields:
    input:
        fields=f"{RESULTS}/fields/{{name}}",
    output:
        # one folder: the between-workflow cache takes one output
        report(directory(f"{RESULTS}/kinematics/{{name}}-{{khash}}"), patterns=["{file}.png", "{file}.json"],
               caption="../report/kinematics.rst", category="Kinematics", subcategory="{name}-{khash}"),
    wildcard_constraints:
        name=r"[A-Za-z0-9_]+-[0-9a-f]{8}-[0-9a-f]{8}",
        khash=r"[0-9a-f]{8}",
    params:
        options=_fields_cli,
    cache: CACHE_MODE
    log:
        f"{RESULTS}/logs/kinematics/{{name}}-{{khash}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/kinematics/{{name}}-{{khash}}.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=20,
    shell:
        "{PYTHON} -m hetmill.kinematics {input.fields}/fields.npz {params.options} --out {output} > {log} 2>&1"


drop_benchmark_if_cached("kinematics_fields")


# The lab drums need no DEM: their kinematics are final targets. DEM fields are
# requested by the downstream rules through kinematics_folder_for_fields().
FINAL_TARGETS += [kinematics_folder_for_drum(d) for d in LAB_DRUMS]
FINAL_TARGETS += [kinematics_folder_for_dem(run_folder_name(MILLS[mill])) for mill in DEM.get("targets", [])]
