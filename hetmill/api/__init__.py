"""hetmill from Python (docs/python.md): load a kinematics, run a mill or a lab drum, look at
the results in memory (pandas, xarray) or write the files the `hetmill` command writes.

    import hetmill
    kin = hetmill.load_kinematics("results/kinematics/ag_mill-.../kinematics.npz")
    config = hetmill.MillConfig.from_yaml("config/config.yaml", run="ag_batch")
    run = hetmill.run_mill(kin, config)
    run.psd(); run.d50_field(); run.engineering(); run.write("my_run")

`hetmill mill` and `hetmill lab-drum` (hetmill.cli) call these same functions. One module
each for the kinematics, the mill and the lab drum, so a stage's code version
(hetmill.common.provenance) holds its own scene only; the names are exported from
`hetmill` itself.
"""

