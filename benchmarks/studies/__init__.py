"""Studies: runs of the model whose outputs are results (errors, PSDs, ratios), not timings.

Each is a module of this package with a `main(argv)`; `python -m benchmarks.studies NAME
[options]` runs one, `python -m benchmarks.studies` lists them, `NAME --help` gives its
options. Every study writes into benchmarks/results/ (benchmarks.common.OUT).
"""

STUDIES = {
    "batch_continuous_limit": "AG mill: batch over the RTD against continuous, size-blind grate (batch_continuous_limit.csv)",
    "coarse_grain_ag_mill": "coarse-graining stage on a DEM run folder, as the rule runs it (coarse_grain_ag_mill.csv)",
    "continuous_approach": "continuous runs' checkpoints: mean age, sieve changes, hold-up P80 against t/tau (continuous_approach.csv/png)",
    "continuous_ages": "AG mill, 600 t/h: stationary ages? with and without pebble ports, damage law (continuous_ages.csv)",
    "cushion_pooling": "AG mill, crush + mix and + seg: the cushion's Sauter mean pooled over steps, graph, streamline (cushion_pooling.*)",
    "crushing_study": "crushing laws × mechanisms × seeds on the AG mill, resumable (crushing_study*.csv/png, crushing_cost.csv)",
    "dem_ratio": "heterarchical run against a DEM of the same mill for 13 revolutions (dem_ratio.csv)",
    "lab_swap_passes": "lab drums: indices against swap passes per advection step (lab_swap_passes.csv/png)",
    "mill_convergence": "AG mill: every mechanism set against swap passes, M, steps/rev; errors and Pareto (mill_convergence*.csv/png)",
    "mill_fixed_cost": "AG mill, 0.05 rev: a mill process's wall time beyond its loop, another tree against this one (mill_fixed_cost.csv)",
    "mill_speed_passes": "AG mill, default passes: step against lattice kernel, continuous against batch (mill_speed_passes.csv)",
    "mill_pareto": "AG mill: run time against d50/PSD error over M, steps/rev, streamlines (mill_pareto.csv/png)",
    "mill_scaling": "fitted exponents of the run time against M and points, from mill_pareto.csv (mill_scaling.csv/png)",
    "mill_study": "AG mill: mechanisms (Fig. 15), M (Fig. 16), sub-steps, rounding of N_k (mill_study.csv, mill_*.png)",
    "ore_energy_size": "AG mill, batch, t10 law with the DEM's power: P80 against energy, Bond, Morrell (ore_energy_size.csv/png)",
    "ore_hardness": "AG mill, batch, t10 law: every ore preset (hard to soft) x seeds; P80, d50, % passing (ore_hardness.csv/png)",
    "strike_power": "AG mill, t10 law: the power its strikes would carry against the DEM's net power (strike_power.csv)",
    "paper_scheme_speed": "validation lattices: paper-scheme cost per step, a revision against this tree (paper_scheme_before_after.csv)",
    "pipeline_stages": "wall and CPU time of every job of a finished run, from its benchmark files (pipeline_stages.csv)",
    "validation_dt": "validation lattice: L1 error against Δt (p_max), pair and paper (validation_dt.csv/png)",
    "validation_mean_field": "validation lattices: mean-field exact solution against the cell-level one (validation_mean_field.csv)",
    "validation_pareto": "validation lattices: run time against L1 error over M (validation_errors.csv, validation_pareto.png)",
}
