$schema: "https://json-schema.org/draft/2020-12/schema"
description: hetmill pipeline configuration (all values SI unless the key names a unit)
type: object
additionalProperties: false
properties:
  results_dir:
    type: string
    description: folder all outputs go under
  validation:
    description: validation lattices of SPEC section 3 (no DEM, no streamlines)
    type: object
    additionalProperties: false
    properties:
      mechanisms:
        type: array
        items: {enum: [segregation, mixing]}
      lattices:
        type: array
        items: {enum: [structured, unstructured]}
      schemes:
        type: array
        items: {enum: [paper, pair]}
      M:
        type: array
        items: {type: integer, minimum: 1}
      seeds:
        type: array
        items: {type: integer, minimum: 0}
    required: [mechanisms, lattices, schemes, M, seeds]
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
        speed_rpm: {type: number, description: "rev/min, positive counter-clockwise seen from +z (nonzero)"}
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
