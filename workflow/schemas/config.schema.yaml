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
        description: cells per point of the default runs
        type: array
        items: {type: integer, minimum: 1}
      paper_M:
        description: further M of the `paper` target (the slow M = 1000 runs)
        type: array
        items: {type: integer, minimum: 1}
      seeds:
        type: array
        items: {type: integer, minimum: 0}
    required: [mechanisms, lattices, schemes, M, seeds]
