# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # A mill from Python
#
# Load a mill's kinematics, run the heterarchical model at M = 10 for 2 revolutions, swap
# one parameter, and compare the d50 field and the % passing of the two runs
# ([docs/python.md](../python.md)). Open it with `jupytext --to notebook mill_from_python.py`,
# or run it as a script.
#
# **Kinematics.** `HETMILL_KINEMATICS` names a kinematics.npz, e.g. the default run's
# (`results/kinematics/<source>-<hash>/kinematics.npz`, made by `snakemake`). Without it
# the notebook builds a small synthetic mill instead (hetmill.kinematics.synthetic:
# rigid-body rotation of a 0.5 m disc with made-up DEM-like fields, the tests' mill): a
# run takes seconds, so the test suite executes this notebook top to bottom on a fresh
# clone. Its sizes say nothing about a real mill. `HETMILL_FIGURES` is the folder the
# figures go to (default: `figures`).

# %%
import os
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt

import hetmill
from hetmill.kinematics import synthetic_mill_kinematics

figures = Path(os.environ.get("HETMILL_FIGURES", "figures"))
figures.mkdir(parents=True, exist_ok=True)

# %%
kinematics_file = os.environ.get("HETMILL_KINEMATICS")
kinematics = hetmill.load_kinematics(kinematics_file) if kinematics_file else synthetic_mill_kinematics()
print(f"{kinematics.point_xy.shape[0]} material points on {kinematics.n_streamlines} streamlines")

# %% [markdown]
# ## Two runs: the default, then one parameter swapped
#
# `MillConfig` holds the model's parameters (`MillConfig.from_yaml("config/config.yaml",
# run=...)` reads a run of the pipeline config). Here the defaults (feed 10–250 mm, a 50 mm
# grate) with M = 10 cells per point for 2 revolutions; the second run turns segregation off.

# %%
config = hetmill.MillConfig(M=10, revolutions=2.0, output_revolutions=(0.0, 1.0, 2.0), n_tracers=4)
runs = {"default": hetmill.run_mill(kinematics, config, progress=False),
        "no segregation": hetmill.run_mill(kinematics, replace(config, segregation=False), progress=False)}
for name, run in runs.items():
    final = run.d50_field().isel(revolution=-1)
    print(f"{name}: whole-mill d50 {float(final.mill_d50_mm):.2f} mm after {float(final.revolution):g} rev")

# %% [markdown]
# ## The d50 field after 2 revolutions
#
# `run.d50_field()` is an xarray Dataset over (point, revolution) with each point's x, y.

# %%
fig, axes = plt.subplots(1, len(runs), figsize=(10, 4.2), squeeze=False)
for ax, (name, run) in zip(axes[0], runs.items()):
    final = run.d50_field().isel(revolution=-1)
    dots = ax.scatter(final.x, final.y, c=final.d50_mm, s=12, cmap="viridis_r")
    ax.set_aspect("equal")
    ax.set_title(f"{name}: d50 after {float(final.revolution):g} rev")
    fig.colorbar(dots, ax=ax, label="d50 (mm)")
fig.savefig(figures / "d50_field.png", dpi=120, bbox_inches="tight")

# %% [markdown]
# ## % passing of the whole mill and of the grate product
#
# `run.psd()` is psd.csv as a pandas DataFrame: mass fraction finer than `size_mm`.

# %%
fig, ax = plt.subplots(figsize=(6.5, 4.5))
for (name, run), colour in zip(runs.items(), ("C0", "C1")):
    psd = run.psd()
    ax.semilogx(psd.size_mm, 100 * psd["finer_rev_2"], color=colour, label=f"{name}: hold-up, 2 rev")
    ax.semilogx(psd.size_mm, 100 * psd.finer_product, "--", color=colour, label=f"{name}: grate product")
ax.set_xlabel("size (mm)")
ax.set_ylabel("% passing")
ax.set_xlim(0.5, 300)
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize=8)
fig.savefig(figures / "passing.png", dpi=120, bbox_inches="tight")

# %% [markdown]
# The engineering numbers (engineering.csv) of both runs; with the DEM's net power
# (`power_kw=`) they include the specific energy and the work index. `run.write(folder)`
# writes every file `hetmill mill` writes.

# %%
for name, run in runs.items():
    print(name, run.engineering(run=name)[["f80_mm", "p80_mm", "p50_mm"]].to_dict("records")[0])
