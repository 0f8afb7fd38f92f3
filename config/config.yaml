# Default scenes. Every key is checked against workflow/schemas/config.schema.yaml.
results_dir: results

validation:
  mechanisms: [segregation, mixing]
  lattices: [structured, unstructured]
  schemes: [pair, paper]
  M: [1, 10, 100, 1000]
  seeds: [1]

# Coarse-graining of DEM dumps into fields (docs/coarse_grain.md). Output folders are
# results/fields/<mill>-<dem hash>-<hash of this section>.
coarse_grain:
  kernel_width_diameters: 1.0   # Gaussian kernel width W in mean DEM diameters (cut off at 3 W)
  grid_spacing_m: null          # m; null = W / 2
  mask_solid_fraction: 0.01     # charge mask: solid fraction above this (low: keeps the cataracting flight)
  diffusivity_l: 10.0           # l of Eq. 9 for the D map (paper section 4 calibration)
  diffusivity_size_m: null      # m, mean size s of Eq. 9 for the D map; null = mean DEM diameter
