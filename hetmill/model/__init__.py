"""The model library: the heterarchical state (state, rng), its mechanisms
(mechanisms/), the mill's time loop (solver), the grate (screening), continuous
operation and the engineering numbers of a size distribution. Dataclasses and arrays
in, arrays out: no YAML, no workflow keys, no file layout (docs/model.md)."""
