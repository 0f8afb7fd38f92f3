"""The scene layer's parameters: one mill run (mill.py) or one lab drum (lab_drum.py)
resolved from the pipeline config (YAML or JSON) or from a stage's params file, with
the workflow's own keys taken out. The library (hetmill.model.solver, hetmill.scenes.lab_drum.run)
sees only the config dataclasses built here. One module per scene, so each scene's
code version covers its own parameters only."""
