"""Cache keys include the code: a change to one module re-plans exactly the stages that
run it (hetmill.common.provenance.code_version in every stage's params and folder hash).

On a copy of the sources, every output of the config/ci.yaml DAG is laid down as it
would be after a complete run; then one module is changed and `snakemake -n` tells
which jobs it would run."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hetmill.common.provenance import code_version, source_closure

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).with_name("snakemake")
SOURCES = ("Snakefile", "workflow", "config", "hetmill", "coarse_grain", "liggghts_inputs")
DIRECTORY_RULES = ("dem_run", "coarse_grain", "kinematics_fields", "kinematics_drum")


def dry_run(checkout: Path, configfile: Path) -> dict[str, list[str]]:
    """{rule: [its jobs' first output]} of `snakemake -n` in the checkout, with its code."""
    env = dict(os.environ, PYTHONPATH=str(checkout))
    done = subprocess.run([str(SNAKEMAKE), "-n", "--cores", "1", "--configfile", str(configfile),
                           "--replace-workflow-config"], cwd=checkout, env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    jobs = {}
    for rule, outputs in re.findall(r"^rule (\w+):\n(?:    .*\n)*?    output: (.*)$", done.stdout, re.MULTILINE):
        jobs.setdefault(rule, []).append(outputs.split(", "))
    return jobs


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A checkout whose results hold every output of the CI DAG (written in place of a run)."""
    tmp = tmp_path_factory.mktemp("code")
    checkout = tmp / "checkout"
    checkout.mkdir()
    for name in SOURCES:
        source = REPO / name
        if source.is_dir():
            shutil.copytree(source, checkout / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(source, checkout / name)
    config = yaml.safe_load((REPO / "config" / "ci.yaml").read_text())
    config["results_dir"] = str(tmp / "results")
    configfile = tmp / "ci.yaml"
    configfile.write_text(yaml.safe_dump(config))
    plan = dry_run(checkout, configfile)
    assert {"dem_run", "coarse_grain", "kinematics_fields", "mill_run"} <= set(plan), plan
    stamp = 1.7e9
    for rule, jobs in plan.items():
        for outputs in jobs:
            for output in outputs:
                path = Path(output)
                if rule in DIRECTORY_RULES:
                    path.mkdir(parents=True, exist_ok=True)
                else:
                    path.parent.mkdir(parents=True, exist_ok=True)
                    path.touch()
    for path in (tmp / "results").rglob("*"):
        os.utime(path, (stamp, stamp))
    assert dry_run(checkout, configfile) == {}, "the laid-down outputs are not complete"
    return checkout, configfile


def changed_plan(built, module: str) -> dict:
    checkout, configfile = built
    path = checkout / module
    original = path.read_text()
    path.write_text(original + "\n# a change of this file only\n")
    try:
        return dry_run(checkout, configfile)
    finally:
        path.write_text(original)


def test_a_kernel_change_replans_fields_and_everything_after_but_no_dem(built):
    plan = changed_plan(built, "coarse_grain/kernel.py")
    assert "dem_run" not in plan and "kinematics_drum" not in plan, plan
    for rule in ("coarse_grain", "kinematics_fields", "mill_run"):
        assert len(plan.get(rule, [])) == 1, plan


def test_a_mechanism_change_replans_the_mill_but_no_dem_fields_or_kinematics(built):
    plan = changed_plan(built, "hetmill/model/mechanisms/crushing/kernel.py")
    for rule in ("dem_run", "coarse_grain", "kinematics_fields", "kinematics_drum"):
        assert rule not in plan, plan
    assert len(plan.get("mill_run", [])) == 1, plan


def test_a_lab_drum_change_replans_no_mill_run(built):
    plan = changed_plan(built, "hetmill/scenes/lab_drum/run.py")
    for rule in ("dem_run", "coarse_grain", "kinematics_fields", "kinematics_drum", "mill_run"):
        assert rule not in plan, plan


def test_each_stage_hashes_the_files_it_runs():
    """The LIGGGHTS input template is part of the DEM's code (a data file beside its modules)."""
    assert REPO / "liggghts_inputs" / "in.mill.template" in source_closure("liggghts_inputs.__main__")
    assert REPO / "coarse_grain" / "kernel.py" not in source_closure("liggghts_inputs.__main__")
    assert REPO / "hetmill" / "model" / "mechanisms" / "crushing" / "kernel.py" not in source_closure("hetmill.kinematics.__main__")
    assert REPO / "hetmill" / "model" / "mechanisms" / "crushing" / "kernel.py" in source_closure("hetmill.model.solver")
    assert code_version("coarse_grain.cli") != code_version("hetmill.kinematics.__main__")


def test_a_scene_s_code_version_holds_no_other_scene():
    """The mill's code is not the lab drum's, and neither reaches the DEM or the fields stage."""
    mill = set(source_closure("hetmill.api.mill", "hetmill.scenes.mill.params", "hetmill.model.solver",
                              "hetmill.scenes.mill.output"))
    lab = set(source_closure("hetmill.api.lab_drum", "hetmill.scenes.lab_drum.params", "hetmill.scenes.lab_drum.run",
                             "hetmill.scenes.lab_drum.output"))
    validation = set(source_closure("hetmill.scenes.validation.run", "hetmill.scenes.validation.plots"))
    assert REPO / "hetmill" / "scenes" / "lab_drum" / "run.py" not in mill
    assert REPO / "hetmill" / "scenes" / "mill" / "output.py" not in lab
    # the cell maps the mill and the lab drums share are no part of the validation's code
    assert REPO / "hetmill" / "scenes" / "plots.py" not in validation
    assert REPO / "hetmill" / "scenes" / "validation" / "plots.py" not in mill | lab
    for closure in (mill, lab, set(source_closure("hetmill.kinematics.__main__"))):
        assert not any(p.is_relative_to(REPO / "coarse_grain") or p.is_relative_to(REPO / "liggghts_inputs")
                       for p in closure)
