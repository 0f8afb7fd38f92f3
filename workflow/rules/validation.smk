# Validation lattices of docs/model.md §3 (no DEM, no streamlines): bidisperse
# segregation and mixing on the structured and unstructured lattices.
# config validation.default / validation.paper are lists of case groups; each
# group is the product of its lists (mechanisms x lattices x schemes x M x seeds).
# A case's folder is named by its parameters; its params.json adds the code version, so a
# change to the validation or mechanism code re-runs the cases (Snakemake's params trigger).


include: "helpers/validation.smk"  # definitions


rule validation_run:
    output:
        error=f"{VALIDATION_DIR}/{{mechanism}}-{{lattice}}-{{scheme}}-M{{M}}-seed{{seed}}/error.csv",
        profile=f"{VALIDATION_DIR}/{{mechanism}}-{{lattice}}-{{scheme}}-M{{M}}-seed{{seed}}/profile.csv",
        params_file=f"{VALIDATION_DIR}/{{mechanism}}-{{lattice}}-{{scheme}}-M{{M}}-seed{{seed}}/{PARAMS_NAME}",
        plot=report(f"{VALIDATION_DIR}/{{mechanism}}-{{lattice}}-{{scheme}}-M{{M}}-seed{{seed}}/spatiotemporal.png",
                    caption="../report/validation_case.rst", category="Validation", subcategory="cases",
                    labels={"mechanism": "{mechanism}", "lattice": "{lattice}", "scheme": "{scheme}",
                            "M": "{M}", "seed": "{seed}"}),
    wildcard_constraints:
        mechanism="segregation|mixing",
        lattice="structured|unstructured",
        scheme="pair|paper",
        M=r"\d+",
        seed=r"\d+",
    params:
        out=lambda wc, output: Path(output.error).parent,
        params_file=lambda wc, output: output.params_file,
        resolved=lambda wc: canonical_json({"validation": {"mechanism": wc.mechanism, "lattice": wc.lattice,
                                                           "scheme": wc.scheme, "M": int(wc.M), "seed": int(wc.seed)},
                                            "code": STAGE_CODE["validation"]}),
    # one thread up to M = 100: two such cases side by side use 2 cores better than one on both
    threads: lambda wc: 1 if int(wc.M) <= 100 else 2
    resources:
        mem_mb=lambda wc: 1000 + 3 * int(wc.M),
        runtime=lambda wc: 10 + int(wc.M) // 10,
    log:
        f"{RESULTS}/logs/validation/{{mechanism}}-{{lattice}}-{{scheme}}-M{{M}}-seed{{seed}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/validation/{{mechanism}}-{{lattice}}-{{scheme}}-M{{M}}-seed{{seed}}.tsv"
    shell:
        WRITE_PARAMS + "NUMBA_NUM_THREADS={threads} python -m hetmill validate --params {params.params_file} "
        "--out {params.out} > {log} 2>&1"


rule validation_summary:
    input:
        lambda wc: validation_runs(validation_groups(wc.name)),
    output:
        table=report(f"{VALIDATION_DIR}/{{name}}_errors.csv", caption="../report/validation_summary.rst",
                     category="Validation", subcategory="summary", labels={"cases": "{name}", "file": "table"}),
        plot=report(f"{VALIDATION_DIR}/{{name}}_error_vs_M.png", caption="../report/validation_summary.rst",
                    category="Validation", subcategory="summary", labels={"cases": "{name}", "file": "figure"}),
    wildcard_constraints:
        name="default|paper",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    log:
        f"{RESULTS}/logs/validation/{{name}}_summary.log",
    benchmark:
        f"{RESULTS}/benchmarks/validation/{{name}}_summary.tsv"
    shell:
        "python -m hetmill validation-summary {input} --table {output.table} --plot {output.plot} > {log} 2>&1"


# Not part of the default run (they answer whether the swap schemes are right, not what a
# mill does): `snakemake validation` builds the default cases, `snakemake paper` all of them.
VALIDATION_TARGETS.append(f"{VALIDATION_DIR}/default_errors.csv")


PAPER_TARGETS += [f"{VALIDATION_DIR}/default_errors.csv", f"{VALIDATION_DIR}/paper_errors.csv"]
