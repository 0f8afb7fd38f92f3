"""The scenes, one package each: the mill (mill/), the lab drums (lab_drum/) and the
validation lattices (validation/). Each holds its parameters (resolved from the pipeline
config or a stage's params file, the workflow's own keys taken out), its run on the model
library (hetmill.model) and its outputs, so each scene's code version covers its own code
only; plots.py holds the cell maps the mill and the lab drums share, warmup.py the Numba
warm-up of the time loop."""
