# Default scenes. Every key is checked against workflow/schemas/config.schema.yaml.
results_dir: results

validation:
  mechanisms: [segregation, mixing]
  lattices: [structured, unstructured]
  schemes: [pair, paper]
  M: [1, 10, 100]
  paper_M: [1000]
  seeds: [1]

# DEM scenes (LIGGGHTS). Keys are SI unless they name a unit. Each mill's run folder is
# results/dem/<mill>-<params_hash of its parameters>, so solver changes re-use it.
dem:
  threads: 1            # MPI processes per run (1 = serial, no mpirun; see docs/dem.md)
  targets: [ag_mill]    # mills whose dem_summary.json and snapshot PNG are final targets
mills:
  ag_mill:              # SPEC section 6 / paper Table 3: 6 m, 30 % fill, 13.5 rpm
    diameter_m: 6.0
    slab_thickness_m: 0.3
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
