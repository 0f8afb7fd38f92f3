$schema: "https://json-schema.org/draft/2020-12/schema"
description: hetmill pipeline configuration (all values SI unless the key names a unit)
type: object
additionalProperties: false
# the sections every stage's rules read (the others may be left out)
required: [validation, coarse_grain, kinematics]
properties:
  results_dir:
    type: string
    description: folder all outputs go under
  validation:
    description: validation lattices of docs/model.md §3 (no DEM, no streamlines)
    type: object
    additionalProperties: false
    properties:
      default:
        description: case groups built by `snakemake`; each group is the product of its lists
        type: array
        items: {$ref: "#/$defs/validation_group"}
      paper:
        description: case groups added by `snakemake paper` (the slow ones)
        type: array
        items: {$ref: "#/$defs/validation_group"}
    required: [default]
  dem:
    description: how the LIGGGHTS DEM runs (not part of the run-folder hash)
    type: object
    additionalProperties: false
    properties:
      threads:
        type: integer
        minimum: 1
        description: MPI processes per LIGGGHTS run (1 = serial, no mpirun)
      targets:
        type: array
        items: {type: string}
        description: mills whose dem_summary.json and snapshot.png are final targets
    required: [threads, targets]
  mills:
    description: DEM scenes; each name maps to one mill slab (SI unless the key names a unit)
    type: object
    additionalProperties:
      type: object
      additionalProperties: false
      oneOf:
        - required: [speed_rpm]
        - required: [speed_fraction_of_critical]
      required: [diameter_m, slab_thickness_m, fill_fraction, rho_m_kg_m3, rock_diameter_min_m,
                 rock_diameter_max_m, size_classes, bulk_solid_fraction, lifter_count, lifter_height_m,
                 lifter_width_m, lifter_face_angle_deg, youngs_modulus_pa, poisson_ratio, restitution,
                 sliding_friction, rolling_friction, rayleigh_fraction, runup_revolutions,
                 sampling_revolutions, frames_per_revolution, settle_ke_tolerance,
                 settle_com_tolerance, seed]
      properties:
        diameter_m: {type: number, exclusiveMinimum: 0, description: "shell inner diameter (m)"}
        slab_thickness_m: {type: number, exclusiveMinimum: 0, description: "periodic slab length along the mill axis (m); > largest rock + skin"}
        length_m: {type: number, exclusiveMinimum: 0, description: "length of the whole mill inside liners (m): net power of the mill = DEM power per metre x length_m"}
        fill_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "bulk charge volume / mill volume (1 = 100 %)"}
        speed_rpm: {type: number, exclusiveMinimum: 0, description: "shell speed (rpm), counter-clockwise seen from +z; warns above N_c = 42.3/sqrt(D)"}
        speed_fraction_of_critical: {type: number, exclusiveMinimum: 0, description: "shell speed as a fraction of N_c = 42.3/sqrt(D) rpm (instead of speed_rpm)"}
        rho_m_kg_m3: {type: number, exclusiveMinimum: 0, description: "rock density (kg/m3)"}
        rock_diameter_min_m: {type: number, exclusiveMinimum: 0, description: "smallest DEM rock (m); sets the time step"}
        rock_diameter_max_m: {type: number, exclusiveMinimum: 0, description: "largest DEM rock (m)"}
        size_classes: {type: integer, minimum: 1, description: "log-spaced rock sizes between min and max, equal mass each"}
        bulk_solid_fraction: {type: number, minimum: 0.3, maximum: 0.74, description: "solid fraction of the charge at rest (sets the rock count)"}
        lifter_count: {type: integer, minimum: 0, description: "lifters on the shell"}
        lifter_height_m: {type: number, minimum: 0, description: "lifter height from its base chord (m)"}
        lifter_width_m: {type: number, minimum: 0, description: "lifter base width on the shell (m)"}
        lifter_face_angle_deg: {type: number, minimum: 0, exclusiveMaximum: 90, description: "both lifter faces, from the radial direction (degrees)"}
        youngs_modulus_pa: {type: number, exclusiveMinimum: 5.0e+6, description: "reduced Young's modulus of rock and shell (Pa)"}
        poisson_ratio: {type: number, minimum: 0, exclusiveMaximum: 0.5}
        restitution: {type: number, exclusiveMinimum: 0, maximum: 1, description: "normal coefficient of restitution"}
        sliding_friction: {type: number, minimum: 0, description: "Coulomb friction coefficient"}
        rolling_friction: {type: number, minimum: 0, description: "rolling friction coefficient (LIGGGHTS model cdt)"}
        rayleigh_fraction: {type: number, exclusiveMinimum: 0, maximum: 0.5, description: "time step as a fraction of the Rayleigh time of the smallest rock"}
        runup_revolutions: {type: number, exclusiveMinimum: 0, description: "revolutions before sampling (the charge must settle within them)"}
        sampling_revolutions: {type: number, exclusiveMinimum: 0, description: "revolutions dumped for coarse-graining"}
        frames_per_revolution: {type: integer, minimum: 4, description: "dump frames (and thermo lines) per revolution"}
        settle_ke_tolerance: {type: number, exclusiveMinimum: 0, description: "relative kinetic-energy band of the settle check"}
        settle_com_tolerance: {type: number, exclusiveMinimum: 0, description: "centre-of-mass band of the settle check, fraction of the radius"}
        seed: {type: integer, minimum: 0, description: "selects the LIGGGHTS random seeds (primes above 10000)"}
  coarse_grain:
    description: coarse-graining of DEM dumps into continuum fields (docs/coarse_grain.md)
    type: object
    additionalProperties: false
    properties:
      kernel_width_diameters:
        type: number
        exclusiveMinimum: 0
        maximum: 10
        description: Gaussian kernel width W in mean DEM particle diameters (cut off at 3 W)
      grid_spacing_m:
        type: [number, "null"]
        exclusiveMinimum: 0
        description: grid spacing in m, at most W; null = W / 2
      mask_solid_fraction:
        type: number
        minimum: 0
        exclusiveMaximum: 1
        description: cells with solid fraction above this are the charge (dimensionless)
      diffusivity_l:
        type: number
        exclusiveMinimum: 0
        description: free constant l of Eq. 9 for the diffusivity map (dimensionless)
      diffusivity_size_m:
        type: [number, "null"]
        exclusiveMinimum: 0
        description: mean grain size s of Eq. 9 for the diffusivity map in m; null = mean DEM diameter
    required: [kernel_width_diameters, grid_spacing_m, mask_solid_fraction, diffusivity_l, diffusivity_size_m]
  kinematics:
    description: streamlines, material points and Voronoi graph (docs/kinematics.md)
    type: object
    additionalProperties: false
    properties:
      n_streamlines:
        type: integer
        minimum: 1
        maximum: 200
        description: number of stream tubes of equal mass flux (closed streamlines requested)
      steps_per_revolution:
        type: integer
        minimum: 3
        maximum: 100000
        description: solver steps per drum revolution; dt = T_rev / this sets the points' spacing
    required: [n_streamlines, steps_per_revolution]
  lab_drums:
    description: lab drums on the analytic rolling-drum field, by scene name
    type: object
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        diameter: {type: number, exclusiveMinimum: 0, description: drum diameter in m}
        speed_rpm: {type: number, description: "rev/min, counter-clockwise seen from +z; positive (the door refuses 0 and clockwise drums, which the solver does not support)"}
        fill_fraction: {type: number, minimum: 0.05, maximum: 0.95, description: charge area / drum cross-section}
        repose_angle_deg: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 60, description: free-surface angle in degrees}
        grain_size_mm: {type: number, exclusiveMinimum: 0, description: mean grain size s in mm (p_k, I, D)}
        particle_density: {type: number, exclusiveMinimum: 0, description: rho_m in kg/m^3}
        solid_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: nu (rho_b = nu rho_m)}
        layer_thickness_ratio: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.5, description: flowing-layer thickness at mid-chord / chord half-length (delta0/L)}
        grid_cells: {type: integer, minimum: 20, maximum: 2000, description: grid cells across the diameter}
        n_streamlines: {type: integer, minimum: 1, maximum: 200, description: overrides kinematics.n_streamlines}
        steps_per_revolution: {type: integer, minimum: 3, maximum: 100000, description: overrides kinematics.steps_per_revolution}
      required: [diameter, speed_rpm, fill_fraction, repose_angle_deg, grain_size_mm, particle_density,
                 solid_fraction, layer_thickness_ratio, grid_cells]
  mill_solver:
    description: defaults of every mill run (hetmill.model.config.MillConfig, docs/mill.md)
    $ref: "#/$defs/mill_solver_keys"
    unevaluatedProperties: false
  runs:
    description: mill runs by name; keys of mill_solver override its defaults
    type: object
    additionalProperties:
      description: one mill run; every key of mill_solver may be set, typed and bounded as there
      $ref: "#/$defs/mill_solver_keys"
      unevaluatedProperties: false
      required: [source]
      properties:
        source: {type: string, description: "a mill under `mills:` (DEM -> fields -> kinematics)"}
        target: {enum: [final, paper, plant], description: "final: built by `snakemake`; paper: by `snakemake paper`; plant: by `snakemake plant`"}
        seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0, maximum: 4294967295}, description: "an ensemble: one run <run>_seed<s> per seed (each once, unsigned 32-bit), and their mean and spread"}
        group: {type: string, description: "runs of one group are compared in one table and plot (P80 and specific energy against throughput)"}
  lab_scenes:
    description: lab drums without crushing (paper section 4, Appendix A; hetmill.scenes.lab_drum.run, docs/lab_drums.md)
    type: object
    additionalProperties: false
    properties:
      seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0, maximum: 4294967295}, description: seeds of the final-target runs and the sweeps, each once (the paper_M runs use the first)}
      sample_bins: {type: integer, minimum: 2, maximum: 200, description: "index samples: squares of side (drum diameter) / sample_bins"}
      index_per_revolution: {type: integer, minimum: 1, maximum: 1000, description: index samples per revolution}
      mixing:
        type: object
        additionalProperties: false
        required: [drum]
        properties: &lab_scene_common
          drum: {type: string, description: "a drum under `lab_drums:` (its analytic kinematics)"}
          M: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 1, maximum: 100}, description: heterarchical cells per point of the final-target runs (at most 100), each once}
          paper_M: {type: array, uniqueItems: true, items: {type: integer, minimum: 1, maximum: 100000}, description: further M of `snakemake paper` (first seed), each once}
          seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0, maximum: 4294967295}, description: overrides lab_scenes.seeds for this scene (each once)}
          revolutions: {type: number, exclusiveMinimum: 0, maximum: 1000, description: revolutions of every run}
          output_revolutions: {type: array, items: {type: number, minimum: 0}, description: revolutions of the states drawn (Fig. 9)}
          mixing_l: {type: number, exclusiveMinimum: 0, description: l of Eq. 9 (dimensionless)}
          c0_per_s: {type: number, exclusiveMinimum: 0, description: c_o of Eq. 6 (1/s)}
          sizes_mm: {type: array, minItems: 2, maxItems: 2, items: {type: number, exclusiveMinimum: 0}, description: "segregation: small and large grain size (mm), equal volumes"}
          swap_passes:
            description: "swap passes per advection step, each of dt/n; auto: enough for pass_quantile of the edges' swap bounds (at most max_swap_passes)"
            oneOf: [{type: integer, minimum: 1, maximum: 10000}, {const: auto}]
          pass_quantile: {type: number, exclusiveMinimum: 0, maximum: 1}
          max_swap_passes: {type: integer, minimum: 1, maximum: 10000}
          scheme: {enum: [pair, paper]}
          p_max: {type: number, exclusiveMinimum: 0, maximum: 1}
          sweep: {type: array, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}, description: "`snakemake paper`: l (mixing, Fig. A1) or c_o in 1/s (segregation, Fig. A2) values, each once, every seed"}
          sweep_M: {type: integer, minimum: 1, maximum: 100000, description: M of the sweep runs (default the first of M)}
          calibration:
            type: object
            additionalProperties: false
            required: [target, bracket]
            properties:
              target: {type: number, exclusiveMinimum: 0, description: "mixing: Lacey index after `revolutions`; segregation: revolutions to reach `fraction` of the final index"}
              bracket: {type: array, minItems: 2, maxItems: 2, items: {type: number, exclusiveMinimum: 0}, description: lo and hi of l or c_o (1/s)}
              fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
              rel_tol: {type: number, exclusiveMinimum: 0}
              max_evaluations: {type: integer, minimum: 2, maximum: 50}
              M: {type: integer, minimum: 1}
              revolutions: {type: number, exclusiveMinimum: 0, description: length of every calibration run (segregation - long enough for the final value)}
      segregation:
        type: object
        additionalProperties: false
        required: [drum]
        properties: *lab_scene_common
$defs:
  # BEGIN generated by `python -m hetmill.model.schema --write` from the MillConfig field metadata: do not edit
  mill_solver_keys:
    description: keys of one mill run (hetmill.model.config.MillConfig); mill_solver and each run of runs
    type: object
    properties:
      M: {type: integer, minimum: 1, maximum: 100000, description: heterarchical cells per material point}
      seed: {type: integer, minimum: 0, maximum: 4294967295, description: seed of the run's random streams (an unsigned 32-bit integer)}
      crushing: {type: boolean, description: "crushing on/off (docs/model.md \xA74)"}
      segregation: {type: boolean, description: segregation on/off}
      mixing: {type: boolean, description: mixing on/off}
      scheme: {enum: [pair, paper], description: "swap scheme (docs/model.md \xA73)"}
      exact_substeps: {type: boolean, description: 'pair scheme: closed-form limit of the sub-steps (one draw per pair)'}
      p_max: {type: number, exclusiveMinimum: 0, maximum: 1, description: largest swap probability per sub-step}
      swap_passes: {type: integer, minimum: 1, maximum: 10000, description: 'segregation + mixing passes per advection step, each of dt/n (a pass moves a cell one neighbour at most; 16: within 2 % of the converged d50 on the AG mill, docs/mill.md)'}
      revolutions: {type: number, exclusiveMinimum: 0, maximum: 1000, description: revolutions when no operating point is given}
      throughput_t_per_h: {type: [number, 'null'], exclusiveMinimum: 0, description: 'operating point (all three or none): throughput [t/h]'}
      speed_rpm: {type: [number, 'null'], exclusiveMinimum: 0, description: 'operating point: mill speed [rpm]'}
      charge_mass_t: {type: [number, 'null'], exclusiveMinimum: 0, description: 'operating point: charge of the whole 3-D mill, not the DEM slab [t]'}
      output_revolutions: {type: array, items: {type: number, minimum: 0}, description: 'revolutions of the PSD and d50 snapshots, within the run'}
      frames_per_revolution: {type: integer, minimum: 1, maximum: 200, description: d50 animation frames per revolution}
      feed_size_min_mm: {type: number, exclusiveMinimum: 0, description: 'smallest feed size (at most feed_size_max_mm) [mm]'}
      feed_size_max_mm: {type: number, exclusiveMinimum: 0, description: 'largest feed size [mm]'}
      feed_distribution: {enum: [log_uniform, rosin_rammler], description: 'feed sizes (initial charge and continuous feed): log-uniform, or Rosin-Rammler truncated to feed_size_min_mm..feed_size_max_mm'}
      feed_x63_mm: {type: number, exclusiveMinimum: 0, description: 'rosin_rammler feed: the size 63.2 % of the feed passes (untruncated) [mm]'}
      feed_spread: {type: number, exclusiveMinimum: 0, maximum: 10, description: 'rosin_rammler feed: the spread n'}
      c0_per_s: {type: number, exclusiveMinimum: 0, description: 'segregation rate c_o (Table 3) [1/s]'}
      mixing_l: {type: number, exclusiveMinimum: 0, description: 'l of Eq. 9 (Table 3), dimensionless'}
      grate_size_mm: {type: number, exclusiveMinimum: 0, description: 'grate aperture s_g [mm]'}
      n_tracers: {type: integer, minimum: 0, maximum: 10000, description: tracer cells followed every step}
      crushing_law:
        description: the crushing law and its constants (SI; docs/crushing.md); Table 3 values by default
        type: object
        additionalProperties: false
        properties:
          model: {enum: [quenched, damage, coordination, annealed, t10], description: named crushing law (docs/crushing.md)}
          rho_m: {type: number, exclusiveMinimum: 0, description: 'rock density; default the kinematics'' value [kg/m3]'}
          free_path_ratio: {type: number, exclusiveMinimum: 0, description: 'n: mean free path / grain size'}
          fragment_shape: {type: number, exclusiveMinimum: 0, description: k of the fragment-size Weibull}
          fragment_scale: {type: number, exclusiveMinimum: 0, description: lambda of the fragment-size Weibull}
          strength_reference: {type: number, exclusiveMinimum: 0, description: 'sigma^m, strength scale at the reference size [Pa]'}
          reference_size: {type: number, exclusiveMinimum: 0, description: 's^m, the reference size of the strength [m]'}
          strength_modulus: {type: number, exclusiveMinimum: 0, description: 'w_s, Weibull modulus of the strength'}
          velocity_modulus: {type: number, exclusiveMinimum: 0, description: 'w_v, Weibull modulus of the impact speed factor xi'}
          impact_speed_coefficient: {type: number, exclusiveMinimum: 0, description: 'a_v [m/s]'}
          impact_speed_exponent: {type: number, exclusiveMinimum: 0, maximum: 5, description: b_v}
          min_breakable_size: {type: number, exclusiveMinimum: 0, description: 's_min: smaller cells no longer break [m]'}
          damage_exponent: {type: number, exclusiveMinimum: 0, description: 'damage law: Tavares-King damage accumulation coefficient gamma'}
          protection_ratio: {type: number, minimum: 1, description: 'coordination, annealed: r_c; a cell larger than r_c x its point''s Sauter mean takes no load'}
          ore: {enum: [smc_example, hazen_53434_3, hazen_53434_2], description: 't10: ore preset whose test results fill the ore keys not given'}
          drop_weight_A: {type: [number, 'null'], exclusiveMinimum: 0, exclusiveMaximum: 100, description: 't10: JK drop-weight A, the largest t10 of an impact [%]'}
          drop_weight_b: {type: [number, 'null'], exclusiveMinimum: 0, description: 't10: JK drop-weight b, t10 = A (1 - exp(-b E_cs)) [t/kWh]'}
          abrasion_ta: {type: [number, 'null'], exclusiveMinimum: 0, maximum: 10, description: 't10: JK abrasion t_a, a tenth of the tumble product''s t10'}
          smc_mia: {type: [number, 'null'], exclusiveMinimum: 0, description: 't10: SMC M_ia, Morrell''s coarse work index (energy-size lines only) [kWh/t]'}
          bond_wi: {type: [number, 'null'], exclusiveMinimum: 0, description: 't10: Bond ball-mill work index (energy-size lines only; null: none) [kWh/t]'}
          tn_exponent: {type: number, exclusiveMinimum: 0, description: 't10: alpha_t of t_n = 1 - (1 - t10)^((9/(n-1))^alpha_t)'}
          media_exponent: {type: number, minimum: 0, maximum: 3, description: 't10: e_m, a striker D > s multiplies the strike''s energy by (D/s)^e_m'}
          abrasion_rate_factor: {type: number, minimum: 0, description: 't10: multiplies the abrasion rate scaled from the tumble test (0: off)'}
          strike_energy: {enum: [dem_power, kinematic], description: 't10: dem_power, the strikes share the DEM''s net power (their rates scaled by min(1, power_per_mass / their own mean power per mass)); kinematic, Table 3''s rates whatever power they carry'}
          power_per_mass: {type: [number, 'null'], exclusiveMinimum: 0, description: 't10, dem_power: the charge''s net power per mass; null: the DEM run''s (`hetmill mill --dem-summary`, which the pipeline gives) [W/kg]'}
      operation: {enum: [batch, continuous], description: 'batch: one charge screened at the end; continuous: the throughput through the grate every step (docs/engineering.md)'}
      grate_open_radius_fraction: {type: number, minimum: 0, exclusiveMaximum: 1, description: 'continuous: cells at points at least this fraction of the radius from the axis can reach the grate (2/3)'}
      steady_tolerance: {type: number, exclusiveMinimum: 0, maximum: 1, description: 'continuous: steady when no sieve''s passing fraction changed by more than this over one mean residence time'}
      steady_age_tolerance: {type: number, exclusiveMinimum: 0, maximum: 1, description: 'continuous: and the hold-up''s mean age changed by at most this many mean residence times over the last one'}
      pebble_port_mm: {type: [number, 'null'], exclusiveMinimum: 0, description: 'continuous: pebble ports of this size (above grate_size_mm) in the grate; their oversize leaves as a pebble stream (null: no ports) [mm]'}
      pebble_port_open_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, description: 'continuous: share of the grate''s open area in pebble ports'}
      product_window_residence_times: {type: number, exclusiveMinimum: 0, description: 'continuous: product accumulated over this many mean residence times once steady'}
      max_revolutions: {type: number, exclusiveMinimum: 0, maximum: 100000, description: 'continuous: end of a run that never gets steady'}
  # END generated
  validation_group:
    type: object
    additionalProperties: false
    properties:
      mechanisms:
        type: array
        minItems: 1
        uniqueItems: true
        items: {enum: [segregation, mixing]}
      lattices:
        type: array
        minItems: 1
        uniqueItems: true
        items: {enum: [structured, unstructured]}
      schemes:
        type: array
        minItems: 1
        uniqueItems: true
        items: {enum: [paper, pair]}
      M:
        description: cells per point, each once
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: integer, minimum: 1}
      seeds:
        description: each once, unsigned 32-bit
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: integer, minimum: 0, maximum: 4294967295}
    required: [mechanisms, lattices, schemes, M, seeds]
