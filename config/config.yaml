# Default scenes. Every key is checked against workflow/schemas/config.schema.yaml.
results_dir: results

validation:
  mechanisms: [segregation, mixing]
  lattices: [structured, unstructured]
  schemes: [pair, paper]
  M: [1, 10, 100, 1000]
  seeds: [1]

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
