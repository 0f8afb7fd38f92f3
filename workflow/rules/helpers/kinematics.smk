# Definitions used by the rules of ../kinematics.smk (config sections, paths, hashes,
# command-line options), apart from the rules as `snakemake --lint` asks.
KINEMATICS = config["kinematics"]
LAB_DRUMS = config.get("lab_drums", {})
# Each kinematics folder holds kinematics.npz, report.json, streamlines.vtp, tessellation.vtp,
# fields.vti and kinematics.vtm (the three for ParaView),
# streamlines.png, tessellation.png, mass_histogram.png and run.json (a drum's also fields.npz).


def kinematics_params(overrides=None):
    o = overrides or {}
    return {k: o.get(k, KINEMATICS[k]) for k in ("n_streamlines", "steps_per_revolution")}


def drum_params(drum):
    return {k: v for k, v in LAB_DRUMS[drum].items() if k not in ("n_streamlines", "steps_per_revolution")}


def drum_resolved(drum):
    """What a drum's kinematics folder hash is made of, and its params.json holds."""
    return {"drum": drum_params(drum), "kinematics": kinematics_params(LAB_DRUMS[drum]),
            "code": STAGE_CODE["kinematics"]}


def fields_resolved(name):
    """The same for the kinematics of results/fields/<name> (a DEM field)."""
    return {"fields": name, "kinematics": kinematics_params(), "code": STAGE_CODE["kinematics"]}


def drum_hash(drum):
    return params_hash(drum_resolved(drum))


def fields_hash(name):
    return params_hash(fields_resolved(name))


def kinematics_folder_for_drum(drum):
    """Folder of a lab drum's kinematics, for downstream (solver) rules."""
    return f"{RESULTS}/kinematics/{drum}-{drum_hash(drum)}"


def kinematics_folder_for_fields(name):
    """Folder of the kinematics of results/fields/<name>/fields.npz (a DEM field)."""
    return f"{RESULTS}/kinematics/{name}-{fields_hash(name)}"


def kinematics_folder_for_dem(dem_run):
    """Kinematics folder of DEM run "<mill>-<demhash>" (fields_folder: helpers/fields.smk)."""
    return kinematics_folder_for_fields(Path(fields_folder(dem_run)).name)


def _checked(resolved, wildcards):
    """The params file of a folder whose hash is the config's (another hash would hold another run)."""
    expected = params_hash(resolved)
    if wildcards.khash != expected:
        raise ValueError(f"kinematics folder hash {wildcards.khash} does not match the config ({expected})")
    return canonical_json(resolved)


def drum_params_file(wildcards):
    return _checked(drum_resolved(wildcards.drum), wildcards)


def fields_params_file(wildcards):
    return _checked(fields_resolved(wildcards.name), wildcards)
