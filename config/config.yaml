# Default scenes. Every key is checked against workflow/schemas/config.schema.yaml.
results_dir: results

validation:
  mechanisms: [segregation, mixing]
  lattices: [structured, unstructured]
  schemes: [pair, paper]
  M: [1, 10, 100]
  paper_M: [1000]
  seeds: [1]
