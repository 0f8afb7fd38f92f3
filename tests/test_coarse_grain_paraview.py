"""ParaView itself opens fields.vti and a mill's d50_field.vtp (Debian `paraview` +
`python3-paraview` give pvbatch, which `make test` installs; skipped where it is not)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from coarse_grain import CoarseGrainParams, MillSlab, coarse_grain
from hetmill.common.dump import Frame
from hetmill.common.fields import UNITS
from hetmill.common.dump import STRESS_COLUMNS
from coarse_grain.vtk_io import write_vti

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
    from hetmill.scenes.mill.output import write_d50_field
    from hetmill.model.screening import row_medians
    from hetmill.model.config import MillConfig
    from hetmill.model.solver import run_mill

    result = run_mill(mill_kinematics, MillConfig(M=8, revolutions=1, output_revolutions=(0, 1)), progress=False)
    vtp, _ = write_d50_field(result, tmp_path)
    report = pvbatch_report(D50_SCRIPT, vtp, tmp_path)
    assert report["cells"] == mill_kinematics.point_xy.shape[0]
    for label, sizes in zip(("0", "1"), result.history.output_sizes):
        d50_mm = row_medians(sizes) * 1e3
        assert report["arrays"][f"d50_mm_rev_{label}"] == pytest.approx([d50_mm.min(), d50_mm.max()], rel=1e-6)
