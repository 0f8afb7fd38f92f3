"""The Snakemake rule of the stage: a DEM run folder in, a fields folder keyed by the
coarse-graining parameters out; changing other config sections re-uses it."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from coarse_grain.cli import fields_params
from hetmill.common import stage_file
from hetmill.common.dump import write_dump
from hetmill.common.fields import load_fields
from hetmill.common.provenance import params_hash

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).with_name("snakemake")


def fake_dem_run(folder: Path):
    """A DEM run folder as the DEM stage leaves it: dump/particles.dump and dem_summary.json."""
    rng = np.random.default_rng(0)
    (folder / "dump").mkdir(parents=True)
    n = 400
    for k in range(3):
        r = 0.18 * np.sqrt(rng.uniform(size=n))
        theta = rng.uniform(np.pi, 2 * np.pi, size=n)
        x, y = r * np.cos(theta), r * np.sin(theta)
        columns = {"id": np.arange(1, n + 1.0), "type": np.ones(n), "x": x, "y": y,
                   "z": rng.uniform(0, 0.06, n), "vx": -4 * y, "vy": 4 * x, "vz": np.zeros(n),
                   "radius": np.full(n, 0.01), "mass": np.full(n, 0.0105)}
        columns.update({f"c_stress[{j}]": np.zeros(n) for j in range(1, 7)})
        write_dump(folder / "dump" / "particles.dump", 1000 * (k + 1),
                   np.array([[-0.21, 0.21], [-0.21, 0.21], [0, 0.06]]), columns, append=k > 0)
    stage_file.write_json(folder / "dem_summary.json", {"radius_m": 0.2, "slab_thickness_m": 0.06,
                                                        "omega_rad_s": 4.0, "rho_m_kg_m3": 2500.0}, "DEM summary", "")


def snakemake(results: Path, configfile: Path, target: str, *extra) -> str:
    command = [str(SNAKEMAKE), "--cores", "1", "--configfile", str(configfile),
               "--config", f"results_dir={results}", *extra, "--", target]
    done = subprocess.run(command, cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout + done.stderr


@pytest.mark.slow  # three snakemake start-ups, ~15 s
def test_rule_builds_fields_and_is_reused_when_other_sections_change(tmp_path):
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    configfile = tmp_path / "config.yaml"
    configfile.write_text(yaml.safe_dump(config))
    results = tmp_path / "results"
    fake_dem_run(results / "dem" / "demo_mill-0123abcd")
    folder = results / "fields" / f"demo_mill-0123abcd-{params_hash(fields_params(config['coarse_grain']))}"
    snakemake(results, configfile, str(folder))
    fields = load_fields(folder / "fields.npz")
    assert fields.n_frames == 3 and fields.omega == 4.0
    assert (folder / "fields.vti").exists() and (folder / "kinetic_pressure.png").exists()
    assert (results / "logs" / "fields" / f"{folder.name}.log").exists()
    # a solver-side change (another section) leaves the fields up to date
    config["validation"]["default"][0]["M"] = [1, 10]
    configfile.write_text(yaml.safe_dump(config))
    assert "Nothing to be done" in snakemake(results, configfile, str(folder), "-n")
    # a coarse-graining change is a new folder
    config["coarse_grain"]["kernel_width_diameters"] = 1.5
    configfile.write_text(yaml.safe_dump(config))
    other = results / "fields" / f"demo_mill-0123abcd-{params_hash(fields_params(config['coarse_grain']))}"
    assert other != folder
    snakemake(results, configfile, str(other))
    assert load_fields(other / "fields.npz").kernel_width == pytest.approx(1.5 * 0.02)
