# Default scenes. Every key is checked against workflow/schemas/config.schema.yaml.
results_dir: results

# Validation lattices (docs/model.md §3): groups of cases, each the product of its lists.
# `default` is built by `snakemake`; `paper` adds its cases for `snakemake paper`.
# Mixing needs ~45 000 steps (D = 0.01 m2/s on 1 mm cells): only the structured pair
# case at M = 10 (70 s CPU) is a default; the others (M = 1 and >= 100, the paper scheme,
# the Voronoi lattice: 50 s CPU to an hour each, benchmarks/results/validation_errors.csv and
# benchmarks/results/pipeline_stages.csv) are paper cases.
validation:
  default:
    - {mechanisms: [segregation, mixing], lattices: [structured, unstructured], schemes: [pair, paper], M: [1, 10, 100], seeds: [1]}
  paper:
    - {mechanisms: [segregation, mixing], lattices: [structured, unstructured], schemes: [pair, paper], M: [1, 10, 100, 1000], seeds: [1]}

# DEM scenes (LIGGGHTS). Keys are SI unless they name a unit. Each mill's run folder is
# results/dem/<mill>-<params_hash of its parameters>, so solver changes re-use it.
dem:
  threads: 1            # MPI processes per run (1 = serial, no mpirun; see docs/dem.md)
  targets: [ag_mill]    # mills whose dem_summary.json and snapshot PNG are final targets
mills:
  ag_mill:              # docs/model.md §6 / paper Table 3: 6 m, 30 % fill, 13.5 rpm
    diameter_m: 6.0
    slab_thickness_m: 0.3
    length_m: 0.83        # the length whose charge (12.7 t/m of this DEM) is the paper's 10.5 t (docs/engineering.md)
    fill_fraction: 0.30
    speed_rpm: 13.5
    rho_m_kg_m3: 2500.0
    rock_diameter_min_m: 0.10
    rock_diameter_max_m: 0.20
    size_classes: 5
    bulk_solid_fraction: 0.60
    lifter_count: 24
    lifter_height_m: 0.15
    lifter_width_m: 0.20
    lifter_face_angle_deg: 15.0
    youngs_modulus_pa: 2.0e+8
    poisson_ratio: 0.25
    restitution: 0.3
    sliding_friction: 0.6
    rolling_friction: 0.1
    rayleigh_fraction: 0.2
    runup_revolutions: 3
    sampling_revolutions: 2
    frames_per_revolution: 50
    settle_ke_tolerance: 0.15
    settle_com_tolerance: 0.03
    seed: 1
  test_mill:            # small and fast: the LIGGGHTS test
    diameter_m: 0.4
    slab_thickness_m: 0.06
    length_m: 0.4
    fill_fraction: 0.30
    speed_fraction_of_critical: 0.6
    rho_m_kg_m3: 2500.0
    rock_diameter_min_m: 0.02
    rock_diameter_max_m: 0.03
    size_classes: 3
    bulk_solid_fraction: 0.60
    lifter_count: 8
    lifter_height_m: 0.015
    lifter_width_m: 0.03
    lifter_face_angle_deg: 15.0
    youngs_modulus_pa: 5.0e+7
    poisson_ratio: 0.25
    restitution: 0.3
    sliding_friction: 0.6
    rolling_friction: 0.1
    rayleigh_fraction: 0.2
    runup_revolutions: 1.5
    sampling_revolutions: 0.5
    frames_per_revolution: 50
    settle_ke_tolerance: 0.25
    settle_com_tolerance: 0.05
    seed: 1
# Coarse-graining of DEM dumps into fields (docs/coarse_grain.md). Output folders are
# results/fields/<mill>-<dem hash>-<hash of this section>.
coarse_grain:
  kernel_width_diameters: 1.0   # Gaussian kernel width W in mean DEM diameters (cut off at 3 W)
  grid_spacing_m: null          # m; null = W / 2
  mask_solid_fraction: 0.01     # charge mask: solid fraction above this (low: keeps the cataracting flight)
  diffusivity_l: 10.0           # l of Eq. 9 for the D map (paper section 4 calibration)
  diffusivity_size_m: null      # m, mean size s of Eq. 9 for the D map; null = mean DEM diameter

kinematics:
  n_streamlines: 20
  steps_per_revolution: 200

# Lab drums of the paper (Tables 1-2) on the analytic rolling-drum field (no DEM).
lab_drums:
  mixing_drum:
    diameter: 0.138
    speed_rpm: 4.5
    fill_fraction: 0.5
    repose_angle_deg: 20.6
    grain_size_mm: 1.8
    particle_density: 1100
    solid_fraction: 0.6
    layer_thickness_ratio: 0.2
    grid_cells: 200
    n_streamlines: 15
    steps_per_revolution: 800
  segregation_drum:
    diameter: 0.32
    speed_rpm: 5
    fill_fraction: 0.4
    repose_angle_deg: 30
    grain_size_mm: 1.5
    particle_density: 2500
    solid_fraction: 0.6
    layer_thickness_ratio: 0.2
    grid_cells: 200
    n_streamlines: 15
    steps_per_revolution: 800

# Mill stage (hetmill.model.solver, docs/mill.md): defaults of every run; Table 3 of the paper.
mill_solver:
  M: 100                      # heterarchical cells per material point
  seed: 1
  crushing: true
  segregation: true
  mixing: true
  scheme: pair                # swap scheme of docs/model.md §3 (pair | paper)
  exact_substeps: true        # pair: closed-form limit of the segregation/mixing sub-steps
  p_max: 0.5
  swap_passes: 16             # passes per step: d50 within 2 % of the converged value (docs/mill.md, convergence)
  revolutions: 13             # used unless the operating point below is given
  # throughput_t_per_h: 600   # operating point (all three): 10.5 t / (600 t/h / 13.5 rpm) = 14.2 rev
  # speed_rpm: 13.5
  # charge_mass_t: 10.5
  output_revolutions: [0, 0.25, 1, 4, 13]
  frames_per_revolution: 4
  feed_size_min_mm: 10
  feed_size_max_mm: 250
  c0_per_s: 0.05
  mixing_l: 10
  grate_size_mm: 50
  n_tracers: 12
  operation: batch            # batch: one charge, screened at the end | continuous (docs/engineering.md)
  grate_open_radius_fraction: 0.667   # continuous: the grate's holes reach from the shell to 2/3 of the radius
  steady_tolerance: 0.02      # continuous: steady when no sieve's passing fraction moved more than this in one residence time
  steady_age_tolerance: 0.02  # continuous: and the hold-up's mean age moved by at most this many residence times in the last one
  pebble_port_mm: null        # continuous: pebble ports of this size in the grate (mm; null: none, docs/engineering.md)
  pebble_port_open_fraction: 0.1   # continuous: share of the grate's open area in pebble ports
  product_window_residence_times: 2   # continuous: product accumulated over this many mean residence times
  max_revolutions: 300        # continuous: the run ends here if it is never steady (its window is then the end)
  crushing_law:               # docs/crushing.md; SI; rho_m defaults to the kinematics' rock density
    model: coordination       # quenched | damage | coordination | annealed (chosen by benchmarks/studies/crushing_study)
    # a law's own constants, only with that law: protection_ratio (coordination, annealed; 2),
    # damage_exponent (damage; 5)
    free_path_ratio: 0.05
    fragment_shape: 4
    fragment_scale: 1
    strength_reference: 50.0e+3
    reference_size: 0.010
    strength_modulus: 2
    velocity_modulus: 6
    impact_speed_coefficient: 1.5
    impact_speed_exponent: 0.4
    min_breakable_size: 0.001

# Mill runs: `source` is a mill under `mills:` (its DEM -> fields -> kinematics); any
# mill_solver key overrides the default. target: final (rule all) or paper (`snakemake paper`).
runs:
  ag_all_three: {source: ag_mill, target: final}
  ag_crush: {source: ag_mill, target: final, segregation: false, mixing: false}
  ag_crush_mix: {source: ag_mill, target: final, segregation: false}
  ag_crush_seg: {source: ag_mill, target: final, mixing: false}
  ag_all_three_M10: {source: ag_mill, target: final, M: 10}
  ag_all_three_M1000: {source: ag_mill, target: paper, M: 1000}
  # Continuous operation at the paper's operating point (600 t/h, 13.5 rpm, 10.5 t) over three
  # seeds, and at half and twice the throughput: the `ag_throughput` comparison (docs/engineering.md).
  # Pebble ports at the feed's top size: without them the rocks no load in this mill can break
  # stay for ever and the hold-up never becomes steady (docs/engineering.md, "Stationary ages").
  # M = 10 and 8 swap passes, for the run time of hundreds of revolutions: against the converged
  # passes, d50 +1.7 % and product P80 -1.3 % (all three; docs/mill.md, convergence), and M = 10
  # itself is finer than M = 100 (crushing alone -6.5 % in d50). A run until steady is 70-430
  # revolutions.
  ag_continuous_600: {source: ag_mill, target: paper, group: ag_throughput, operation: continuous, M: 10, swap_passes: 8, seeds: [1, 2, 3],
                      throughput_t_per_h: 600, speed_rpm: 13.5, charge_mass_t: 10.5, max_revolutions: 600,
                      pebble_port_mm: 250, pebble_port_open_fraction: 0.3}
  ag_continuous_300: {source: ag_mill, target: paper, group: ag_throughput, operation: continuous, M: 10, swap_passes: 8,
                      throughput_t_per_h: 300, speed_rpm: 13.5, charge_mass_t: 10.5, max_revolutions: 600,
                      pebble_port_mm: 250, pebble_port_open_fraction: 0.3}
  ag_continuous_1200: {source: ag_mill, target: paper, group: ag_throughput, operation: continuous, M: 10, swap_passes: 8,
                       throughput_t_per_h: 1200, speed_rpm: 13.5, charge_mass_t: 10.5, max_revolutions: 600,
                       pebble_port_mm: 250, pebble_port_open_fraction: 0.3}
  # The limit where batch and continuous agree (docs/engineering.md): a size-blind discharge
  # (grate far above the feed, p = 1 for every size) against a batch run sampled every revolution.
  ag_continuous_600_open: {source: ag_mill, target: paper, operation: continuous, M: 10, swap_passes: 8, grate_size_mm: 1.0e+6,
                           throughput_t_per_h: 600, speed_rpm: 13.5, charge_mass_t: 10.5}
  ag_batch_M10_long: {source: ag_mill, target: paper, M: 10, revolutions: 80, grate_size_mm: 1.0e+6,
                      output_revolutions: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20,
                                           22, 24, 26, 28, 30, 33, 36, 40, 44, 48, 52, 56, 60, 65, 70, 75, 80]}

  # The plant scene (`snakemake plant`, docs/engineering.md): the default AG mill in continuous
  # operation with breakage from ore tests (crushing law t10, an ore preset), a Rosin-Rammler feed
  # with fines down to 1 mm, a 25 mm grate with 100 mm pebble ports, at three throughputs a factor 4
  # apart. The DEM's net power (205.9 kW/m x length 0.83 m = 171 kW) over the throughput sets the
  # specific energy: 8.55, 17.1 and 34.2 t/h are 20, 10 and 5 kWh/t; the t10 law's strikes share that
  # power (16.2 W/kg of charge, read from the DEM summary). The residence time 10.5 t / Q
  # is 250-1000 revolutions, so a run is long (max_revolutions 6000). M = 10 and 8 swap passes, as
  # the continuous runs above (their errors there). One group per ore preset (a new preset: three
  # more runs and their group): P80 against specific energy beside Bond's and Morrell's lines.
  plant_smc_example_8p55: {source: ag_mill, target: plant, group: plant_smc_example, seeds: [1, 2, 3], throughput_t_per_h: 8.55,
                           operation: continuous, M: 10, swap_passes: 8, speed_rpm: 13.5, charge_mass_t: 10.5,
                           max_revolutions: 6000, grate_size_mm: 25, pebble_port_mm: 100, pebble_port_open_fraction: 0.3,
                           feed_distribution: rosin_rammler, feed_size_min_mm: 1, feed_size_max_mm: 250, feed_x63_mm: 100,
                           feed_spread: 1.0, crushing_law: {model: t10, ore: smc_example, min_breakable_size: 1.0e-4}}
  plant_smc_example_17p1: {source: ag_mill, target: plant, group: plant_smc_example, seeds: [1, 2, 3], throughput_t_per_h: 17.1,
                           operation: continuous, M: 10, swap_passes: 8, speed_rpm: 13.5, charge_mass_t: 10.5,
                           max_revolutions: 6000, grate_size_mm: 25, pebble_port_mm: 100, pebble_port_open_fraction: 0.3,
                           feed_distribution: rosin_rammler, feed_size_min_mm: 1, feed_size_max_mm: 250, feed_x63_mm: 100,
                           feed_spread: 1.0, crushing_law: {model: t10, ore: smc_example, min_breakable_size: 1.0e-4}}
  plant_smc_example_34p2: {source: ag_mill, target: plant, group: plant_smc_example, seeds: [1, 2, 3], throughput_t_per_h: 34.2,
                           operation: continuous, M: 10, swap_passes: 8, speed_rpm: 13.5, charge_mass_t: 10.5,
                           max_revolutions: 6000, grate_size_mm: 25, pebble_port_mm: 100, pebble_port_open_fraction: 0.3,
                           feed_distribution: rosin_rammler, feed_size_min_mm: 1, feed_size_max_mm: 250, feed_x63_mm: 100,
                           feed_spread: 1.0, crushing_law: {model: t10, ore: smc_example, min_breakable_size: 1.0e-4}}
  plant_hazen_53434_3_8p55: {source: ag_mill, target: plant, group: plant_hazen_53434_3, seeds: [1, 2, 3], throughput_t_per_h: 8.55,
                           operation: continuous, M: 10, swap_passes: 8, speed_rpm: 13.5, charge_mass_t: 10.5,
                           max_revolutions: 6000, grate_size_mm: 25, pebble_port_mm: 100, pebble_port_open_fraction: 0.3,
                           feed_distribution: rosin_rammler, feed_size_min_mm: 1, feed_size_max_mm: 250, feed_x63_mm: 100,
                           feed_spread: 1.0, crushing_law: {model: t10, ore: hazen_53434_3, min_breakable_size: 1.0e-4}}
  plant_hazen_53434_3_17p1: {source: ag_mill, target: plant, group: plant_hazen_53434_3, seeds: [1, 2, 3], throughput_t_per_h: 17.1,
                           operation: continuous, M: 10, swap_passes: 8, speed_rpm: 13.5, charge_mass_t: 10.5,
                           max_revolutions: 6000, grate_size_mm: 25, pebble_port_mm: 100, pebble_port_open_fraction: 0.3,
                           feed_distribution: rosin_rammler, feed_size_min_mm: 1, feed_size_max_mm: 250, feed_x63_mm: 100,
                           feed_spread: 1.0, crushing_law: {model: t10, ore: hazen_53434_3, min_breakable_size: 1.0e-4}}
  plant_hazen_53434_3_34p2: {source: ag_mill, target: plant, group: plant_hazen_53434_3, seeds: [1, 2, 3], throughput_t_per_h: 34.2,
                           operation: continuous, M: 10, swap_passes: 8, speed_rpm: 13.5, charge_mass_t: 10.5,
                           max_revolutions: 6000, grate_size_mm: 25, pebble_port_mm: 100, pebble_port_open_fraction: 0.3,
                           feed_distribution: rosin_rammler, feed_size_min_mm: 1, feed_size_max_mm: 250, feed_x63_mm: 100,
                           feed_spread: 1.0, crushing_law: {model: t10, ore: hazen_53434_3, min_breakable_size: 1.0e-4}}
  plant_hazen_53434_2_8p55: {source: ag_mill, target: plant, group: plant_hazen_53434_2, seeds: [1, 2, 3], throughput_t_per_h: 8.55,
                           operation: continuous, M: 10, swap_passes: 8, speed_rpm: 13.5, charge_mass_t: 10.5,
                           max_revolutions: 6000, grate_size_mm: 25, pebble_port_mm: 100, pebble_port_open_fraction: 0.3,
                           feed_distribution: rosin_rammler, feed_size_min_mm: 1, feed_size_max_mm: 250, feed_x63_mm: 100,
                           feed_spread: 1.0, crushing_law: {model: t10, ore: hazen_53434_2, min_breakable_size: 1.0e-4}}
  plant_hazen_53434_2_17p1: {source: ag_mill, target: plant, group: plant_hazen_53434_2, seeds: [1, 2, 3], throughput_t_per_h: 17.1,
                           operation: continuous, M: 10, swap_passes: 8, speed_rpm: 13.5, charge_mass_t: 10.5,
                           max_revolutions: 6000, grate_size_mm: 25, pebble_port_mm: 100, pebble_port_open_fraction: 0.3,
                           feed_distribution: rosin_rammler, feed_size_min_mm: 1, feed_size_max_mm: 250, feed_x63_mm: 100,
                           feed_spread: 1.0, crushing_law: {model: t10, ore: hazen_53434_2, min_breakable_size: 1.0e-4}}
  plant_hazen_53434_2_34p2: {source: ag_mill, target: plant, group: plant_hazen_53434_2, seeds: [1, 2, 3], throughput_t_per_h: 34.2,
                           operation: continuous, M: 10, swap_passes: 8, speed_rpm: 13.5, charge_mass_t: 10.5,
                           max_revolutions: 6000, grate_size_mm: 25, pebble_port_mm: 100, pebble_port_open_fraction: 0.3,
                           feed_distribution: rosin_rammler, feed_size_min_mm: 1, feed_size_max_mm: 250, feed_x63_mm: 100,
                           feed_spread: 1.0, crushing_law: {model: t10, ore: hazen_53434_2, min_breakable_size: 1.0e-4}}

# Lab drums without crushing (paper section 4, Appendix A; hetmill.scenes.lab_drum.run, docs/lab_drums.md):
# the solver on the analytic kinematics of lab_drums.<drum>. Final target: every M of `M` for
# every seed; paper target: paper_M (first seed), the sweeps (every seed, M = sweep_M) and the
# calibrations.
lab_scenes:
  seeds: [1, 2, 3, 4, 5]
  sample_bins: 12             # index samples: squares of side diameter / 12
  index_per_revolution: 40
  mixing:                     # Table 1; Fig. 9 e-i, Fig. A1
    drum: mixing_drum
    mixing_l: 10
    M: [1, 10]
    paper_M: [1000]
    revolutions: 1
    output_revolutions: [0.25, 0.5, 0.75, 1]
    swap_passes: 16           # fixed, so l is compared at one time step (docs/lab_drums.md: convergence)
    sweep: [0.1, 1, 10]
    calibration: {target: 0.8, bracket: [0.1, 100], M: 1}   # Lacey index after one revolution
  segregation:                # Table 2; Fig. 9 j-n, Fig. A2
    drum: segregation_drum
    c0_per_s: 0.05
    sizes_mm: [1, 2]
    M: [10]
    seeds: [1, 2, 3]
    paper_M: [100]            # M = 1000 x 4 revolutions x 16 passes is ~20 CPU-minutes here (docs/lab_drums.md)
    revolutions: 4
    output_revolutions: [1, 2, 3, 4]
    swap_passes: auto         # 99 % of the edges' swap bounds at p_max, at most 16 passes
    max_swap_passes: 16
    sweep: [1, 0.1, 0.05]
    calibration: {target: 4, fraction: 0.9, bracket: [0.3, 10], M: 10, revolutions: 12}
