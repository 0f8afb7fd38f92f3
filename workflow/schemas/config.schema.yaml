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
