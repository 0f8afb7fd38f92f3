# The Numba cache of the time loop's kernels (hetmill.scenes.warmup), filled once at the start
# of a run from a fresh clone, on the core the serial DEM leaves free, instead of by
# every first mill and lab-drum job at once. The cache itself lives in .numba_cache/<digest of
# the sources>/ (hetmill.common), so a changed source compiles afresh; the stamp only says it
# was filled.


rule numba_cache:
    output:
        f"{RESULTS}/numba_cache.done",
    priority: 100
    log:
        f"{RESULTS}/logs/numba/cache.log",
    benchmark:
        f"{RESULTS}/benchmarks/numba/cache.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    shell:
        "NUMBA_NUM_THREADS={threads} python -m hetmill.scenes.warmup > {log} 2>&1 && cp {log} {output}"


FINAL_TARGETS.append(f"{RESULTS}/numba_cache.done")
