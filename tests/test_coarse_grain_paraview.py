"""ParaView itself opens fields.vti, a mill's d50_field.vtp and its d50_field.pvd time series, and a
kinematics folder's kinematics.vtm (Debian `paraview` +
`python3-paraview` give pvbatch, which `make test` installs; skipped where it is not)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from coarse_grain import CoarseGrainParams, MillSlab, coarse_grain
from hetmill.common.dump import STRESS_COLUMNS, Frame
from hetmill.common.fields import UNITS
from hetmill.common.fields_vtk import write_vti

PVBATCH = shutil.which("pvbatch")

SCRIPT = """
import json, sys
from paraview.simple import OpenDataFile, UpdatePipeline
from paraview import servermanager
source = OpenDataFile(sys.argv[1])
UpdatePipeline(proxy=source)
data = servermanager.Fetch(source)
points, field = data.GetPointData(), data.GetFieldData()
units = field.GetAbstractArray("units")
print(json.dumps({
    "dimensions": list(data.GetDimensions()),
    "arrays": {points.GetArrayName(k): list(points.GetArray(k).GetRange())
               for k in range(points.GetNumberOfArrays())},
    "units": [units.GetValue(k) for k in range(units.GetNumberOfValues())],
    "charge_mass": field.GetArray("charge_mass").GetValue(0)}))
"""


def pvbatch_report(script: str, data_path, tmp_path) -> dict:
    """Run `script` in ParaView's pvbatch on data_path; its last stdout line is a JSON report."""
    script_path = tmp_path / "read_with_paraview.py"
    script_path.write_text(script)
    done = subprocess.run([PVBATCH, "--force-offscreen-rendering", str(script_path), str(data_path)],
                          capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, QT_QPA_PLATFORM="offscreen"))
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(PVBATCH is None, reason="ParaView (pvbatch) is not installed")
def test_paraview_reads_every_field_with_units(tmp_path):
    rng = np.random.default_rng(0)
    n = 500
    x, y = rng.uniform(-0.1, 0.1, size=(2, n))
    columns = {"x": x, "y": y, "vx": -y, "vy": x, "radius": np.full(n, 0.005),
               "mass": np.full(n, 1e-3)}
    columns.update({c: np.zeros(n) for c in STRESS_COLUMNS})
    fields = coarse_grain([Frame(1, np.zeros((3, 2)), columns, "synthetic")],
                          MillSlab(0.15, 0.01, 1.0, 2500.0), CoarseGrainParams())
    path = write_vti(fields, tmp_path / "fields.vti")
    report = pvbatch_report(SCRIPT, path, tmp_path)
    assert report["dimensions"] == [len(fields.x), len(fields.y), 1]
    for name in fields.names("grid"):
        assert report["arrays"][name] == pytest.approx(
            [float(getattr(fields, name).min()), float(getattr(fields, name).max())])
        assert f"{name}: {UNITS[name]}" in report["units"]
    assert "velocity" in report["arrays"]
    assert report["charge_mass"] == pytest.approx(fields.charge_mass)


D50_SCRIPT = """
import json, sys
from paraview.simple import OpenDataFile, UpdatePipeline
from paraview import servermanager
source = OpenDataFile(sys.argv[1])
UpdatePipeline(proxy=source)
data = servermanager.Fetch(source)
cells = data.GetCellData()
print(json.dumps({"cells": data.GetNumberOfCells(),
                  "arrays": {cells.GetArrayName(k): list(cells.GetArray(k).GetRange())
                             for k in range(cells.GetNumberOfArrays())}}))
"""


@pytest.mark.skipif(PVBATCH is None, reason="ParaView (pvbatch) is not installed")
def test_paraview_reads_the_mill_d50_field(mill_kinematics, tmp_path):
    """The mill's d50_field.vtp (one Voronoi polygon per material point, d50 at every output
    revolution as cell data, mm) as ParaView reads it."""
    from hetmill.model.config import MillConfig
    from hetmill.model.screening import row_medians
    from hetmill.model.solver import run_mill
    from hetmill.scenes.mill.output import write_d50_field

    result = run_mill(mill_kinematics, MillConfig(M=8, revolutions=1, output_revolutions=(0, 1)), progress=False)
    vtp, _ = write_d50_field(result, tmp_path)
    report = pvbatch_report(D50_SCRIPT, vtp, tmp_path)
    assert report["cells"] == mill_kinematics.point_xy.shape[0]
    for label, sizes in zip(("0", "1"), result.history.output_sizes):
        d50_mm = row_medians(sizes) * 1e3
        assert report["arrays"][f"d50_mm_rev_{label}"] == pytest.approx([d50_mm.min(), d50_mm.max()], rel=1e-6)


SERIES_SCRIPT = """
import json, sys
from paraview.simple import GetAnimationScene, OpenDataFile, UpdatePipeline
from paraview import servermanager
source = OpenDataFile(sys.argv[1])
times = list(source.TimestepValues)
scene = GetAnimationScene()
scene.UpdateAnimationUsingDataTimeSteps()
scene.AnimationTime = times[-1]
UpdatePipeline(time=times[-1], proxy=source)
data = servermanager.Fetch(source)
cells, field = data.GetCellData(), data.GetFieldData()
print(json.dumps({"times": times, "revolution": field.GetArray("revolution").GetValue(0),
                  "mill_d50_mm": field.GetArray("mill_d50_mm").GetValue(0),
                  "arrays": {cells.GetArrayName(k): [cells.GetArray(k).GetValue(i) for i in range(data.GetNumberOfCells())]
                             for k in range(cells.GetNumberOfArrays())}}))
"""


@pytest.mark.skipif(PVBATCH is None, reason="ParaView (pvbatch) is not installed")
def test_paraview_steps_through_the_mill_d50_series(mill_kinematics, tmp_path):
    """d50_field.pvd: one time step (s) per output revolution; at the last one the whole
    mill's d50 is summary.json's and every point's d10, d50, d80 are d50_field.nc's."""
    import xarray as xr

    import hetmill

    config = hetmill.MillConfig(M=8, revolutions=1, output_revolutions=(0, 0.5, 1), n_tracers=2)
    hetmill.run_mill(mill_kinematics, config, progress=False).write(tmp_path, animation=False)
    report = pvbatch_report(SERIES_SCRIPT, tmp_path / "d50_field.pvd", tmp_path)
    period_s = 2 * np.pi / mill_kinematics.omega
    assert report["times"] == pytest.approx([0, 0.5 * period_s, period_s])
    assert report["revolution"] == 1.0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert report["mill_d50_mm"] == pytest.approx(summary["d50_mm"], rel=1e-12)
    assert report["mill_d50_mm"] == pytest.approx(summary["d50_mm_at_output"]["1"], rel=1e-12)
    last = xr.open_dataset(tmp_path / "d50_field.nc", engine="scipy").isel(revolution=-1)
    for name in ("d10_mm", "d50_mm", "d80_mm"):
        np.testing.assert_allclose(report["arrays"][name], last[name].values, rtol=1e-12)


MULTIBLOCK_SCRIPT = """
import json, sys
from paraview.simple import OpenDataFile, UpdatePipeline
from paraview import servermanager
source = OpenDataFile(sys.argv[1])
UpdatePipeline(proxy=source)
data = servermanager.Fetch(source)
print(json.dumps([[data.GetMetaData(k).Get(data.NAME()), data.GetBlock(k).GetClassName(),
                   data.GetBlock(k).GetNumberOfCells()] for k in range(data.GetNumberOfBlocks())]))
"""


@pytest.mark.skipif(PVBATCH is None, reason="ParaView (pvbatch) is not installed")
def test_paraview_opens_the_kinematics_folder_as_one_data_set(tmp_path):
    """kinematics.vtm: the fields image, the streamlines and the tessellation in one file."""
    from hetmill.kinematics import rigid_rotation_fields, run_kinematics
    from hetmill.kinematics.output import write_outputs

    fields = rigid_rotation_fields(radius=0.5, omega=1.0, cells=40, rho_b=1500.0)
    kin = run_kinematics(fields, n_streamlines=3, steps_per_revolution=20)
    write_outputs(kin, fields, tmp_path)
    blocks = pvbatch_report(MULTIBLOCK_SCRIPT, tmp_path / "kinematics.vtm", tmp_path)
    assert blocks == [["fields", "vtkImageData", (len(fields.x) - 1) * (len(fields.y) - 1)],
                      ["streamlines", "vtkPolyData", kin.n_streamlines],
                      ["tessellation", "vtkPolyData", kin.point_xy.shape[0]]]
