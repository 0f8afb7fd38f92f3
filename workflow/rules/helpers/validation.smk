# Definitions used by the rules of ../validation.smk (config sections, paths, hashes,
# command-line options), apart from the rules as `snakemake --lint` asks.
VALIDATION = config["validation"]
VALIDATION_DIR = f"{RESULTS}/validation"


def validation_runs(groups):
    """error.csv of every case of the groups, each case once, in a stable order."""
    runs = []
    for group in groups:
        runs += expand(f"{VALIDATION_DIR}/{{mechanism}}-{{lattice}}-{{scheme}}-M{{M}}-seed{{seed}}/error.csv",
                       mechanism=group["mechanisms"], lattice=group["lattices"], scheme=group["schemes"],
                       M=group["M"], seed=group["seeds"])
    return list(dict.fromkeys(runs))


def validation_groups(name):
    """Case groups of the summary `name`: default, or default + paper."""
    return VALIDATION["default"] + (VALIDATION.get("paper", []) if name == "paper" else [])
