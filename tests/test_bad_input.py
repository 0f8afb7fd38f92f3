"""The catalogue of bad input (docs/robustness.md): every case is refused with a nonzero exit
code, a message naming the key or file, no traceback, and no finished output changed.

Config cases run `snakemake -n` on config/ci.yaml edited as a user would edit it (so the
line numbers in the messages are real); file cases run the stage CLIs in this process on
the small synthetic mill of tests/conftest.py and the analytic rigid-rotation field."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from coarse_grain.cli import main as coarse_grain_cli
from hetmill.cli import main as hetmill_cli
from hetmill.common import stage_file
from hetmill.common.dump import iter_frames, write_dump
from hetmill.common.fields import save_fields
from hetmill.common.folder_lock import folder_lock
from hetmill.kinematics.__main__ import main as kinematics_cli
from hetmill.kinematics.drum import rigid_rotation_fields
from hetmill.model.config import MillConfig
from hetmill.model.solver import MillSolver, memory_estimate_bytes, run_mill
from liggghts_inputs.__main__ import main as liggghts_cli
from tests.conftest import synthetic_mill_kinematics
from tests.test_fields_rule import fake_dem_run

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).with_name("snakemake")
CI_TEXT = (REPO / "config" / "ci.yaml").read_text()
# A small flat mill run: two revolutions of the synthetic mill (80 steps), three tracers.
RUN = {"M": 8, "revolutions": 2.0, "output_revolutions": [0, 1, 2], "n_tracers": 3, "frames_per_revolution": 2}


def params(folder: Path, section: str, values: dict) -> str:
    """A params file as a Snakemake rule writes it (the stage's resolved parameters)."""
    path = folder / f"{section}_params.json"
    path.write_text(json.dumps({section: values}))
    return str(path)


def no_traceback(text: str):
    assert "Traceback" not in text and not re.search(r'^\s*File "', text, re.M), text[-3000:]


def files_of(folder: Path) -> dict:
    """Every file's bytes under folder (the lock file's holder record aside)."""
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != ".lock"} if folder.exists() else {}


# ------------------------------------------------------------------ config: snakemake -n


def edited(pattern: str, replacement: str) -> str:
    text, n = re.subn(pattern, replacement, CI_TEXT, flags=re.M)
    assert n == 1, pattern
    return text


def appended(extra: str) -> str:
    return CI_TEXT + extra


def line_of(text: str, needle: str) -> int:
    return next(i + 1 for i, line in enumerate(text.splitlines()) if needle in line)


CONFIG_CASES = {
    # case: (config text, --config overrides, strings the message must hold; "@FILE:<needle>"
    # is the file and the line of <needle> in it)
    "second mill_solver section": (appended("mill_solver:\n  M: 7\n"), [],
                                   [f"my_config.yaml:{CI_TEXT.count(chr(10)) + 1}", "'mill_solver' given twice",
                                    f"first at line {line_of(CI_TEXT, 'mill_solver:')}"]),
    "duplicate key in mill_solver": (edited(r"^  M: 10$", "  M: 10\n  M: 12"), [], ["'M' given twice", "@FILE:  M: 12"]),
    "duplicate key in a mill": (edited(r"^    restitution: 0.3$", "    restitution: 0.3\n    restitution: 0.5"), [],
                                ["'restitution' given twice"]),
    "duplicate run name": (edited(r"^  ci_all_three: \{source: test_mill, target: final\}$",
                                  "  ci_all_three: {source: test_mill, target: final}\n  ci_all_three: {source: test_mill}"),
                           [], ["'ci_all_three' given twice"]),
    "duplicate key in a flow mapping": (edited(r"^  ci_all_three: \{source: test_mill, target: final\}$",
                                               "  ci_all_three: {source: test_mill, M: 4, M: 5}"), [], ["'M' given twice"]),
    "quoted 0.3 for p_max": (edited(r"^  p_max: 0.5$", '  p_max: "0.3"'), [], ["mill_solver.p_max", "@FILE:p_max", "'0.3'"]),
    "quoted 10 for M": (edited(r"^  M: 10$", '  M: "10"'), [], ["mill_solver.M", "@FILE:  M:"]),
    "M abc": (edited(r"^  M: 10$", "  M: abc"), [], ["mill_solver.M", "'abc'", "@FILE:  M: abc"]),
    "run M abc (--config)": (CI_TEXT, ["runs={ci_all_three: {source: test_mill, M: abc}}"],
                             ["runs.ci_all_three.M", "--config"]),
    "run grate_size_mm -5 (--config)": (CI_TEXT, ["runs={ci_all_three: {source: test_mill, grate_size_mm: -5}}"],
                                        ["runs.ci_all_three.grate_size_mm", "--config"]),
    "run grate NaN": (edited(r"^  ci_all_three: \{source: test_mill, target: final\}$",
                             "  ci_all_three: {source: test_mill, target: final, grate_size_mm: .nan}"), [],
                      ["runs.ci_all_three.grate_size_mm", "not a finite number", "@FILE:ci_all_three"]),
    "run unknown key": (edited(r"^  ci_all_three: \{source: test_mill, target: final\}$",
                               "  ci_all_three: {source: test_mill, target: final, grate_mm: 5}"), [],
                        ["grate_mm", "runs.ci_all_three"]),
    "run without source": (edited(r"^  ci_all_three: \{source: test_mill, target: final\}$",
                                  "  ci_all_three: {target: final}"), [], ["runs.ci_all_three", "source"]),
    "run source not a mill": (edited(r"^  ci_all_three: \{source: test_mill, target: final\}$",
                                     "  ci_all_three: {source: nomill, target: final}"), [],
                              ["runs.ci_all_three.source", "nomill"]),
    "run target bogus": (edited(r"^  ci_all_three: \{source: test_mill, target: final\}$",
                                "  ci_all_three: {source: test_mill, target: later}"), [],
                         ["runs.ci_all_three.target", "later"]),
    "run revolutions below output_revolutions": (
        edited(r"^  ci_all_three: \{source: test_mill, target: final\}$",
               "  ci_all_three: {source: test_mill, target: final, revolutions: 1}"), [],
        ["output_revolutions", "beyond the run's 1 revolutions", "ci_all_three"]),
    "run operating point incomplete": (
        edited(r"^  ci_all_three: \{source: test_mill, target: final\}$",
               "  ci_all_three: {source: test_mill, target: final, throughput_t_per_h: 600}"), [],
        ["operating point", "ci_all_three"]),
    "run crushing_law unknown key": (CI_TEXT, ["runs={ci_all_three: {source: test_mill, crushing_law: {strength: 1}}}"],
                                     ["runs.ci_all_three.crushing_law", "strength"]),
    "feed_size_max_mm inf": (edited(r"^  feed_size_max_mm: 25$", "  feed_size_max_mm: .inf"), [],
                             ["mill_solver.feed_size_max_mm", "not a finite number", "@FILE:feed_size_max_mm"]),
    "feed_size_max_mm inf (--config)": (CI_TEXT, ["mill_solver={feed_size_max_mm: .inf}"],
                                        ["mill_solver.feed_size_max_mm", "--config"]),
    "grate NaN": (edited(r"^  grate_size_mm: 5$", "  grate_size_mm: .nan"), [], ["mill_solver.grate_size_mm", "@FILE:grate"]),
    "c0 negative infinity": (edited(r"^  c0_per_s: 0.05$", "  c0_per_s: -.inf"), [], ["mill_solver.c0_per_s"]),
    "feed min above max": (edited(r"^  feed_size_min_mm: 2$", "  feed_size_min_mm: 30"), [],
                           ["feed_size_min_mm", "@FILE:feed_size_min_mm"]),
    "output_revolutions beyond revolutions": (edited(r"^  output_revolutions: \[0, 1, 2\]$", "  output_revolutions: [0, 1, 5]"),
                                              [], ["mill_solver.output_revolutions", "beyond", "@FILE:output_revolutions"]),
    "output_revolutions not numbers": (edited(r"^  output_revolutions: \[0, 1, 2\]$", "  output_revolutions: [0, one]"),
                                       [], ["mill_solver.output_revolutions.1", "'one'"]),
    "p_max above one": (edited(r"^  p_max: 0.5$", "  p_max: 1.5"), [], ["mill_solver.p_max", "1.5"]),
    "scheme bogus": (edited(r"^  scheme: pair$", "  scheme: pairs"), [], ["mill_solver.scheme", "pairs"]),
    "crushing not a boolean": (edited(r"^  crushing: true$", "  crushing: yes please"), [], ["mill_solver.crushing"]),
    "n_tracers 20000": (edited(r"^  n_tracers: 4$", "  n_tracers: 20000"), [], ["mill_solver.n_tracers", "20000"]),
    "M 200000": (edited(r"^  M: 10$", "  M: 200000"), [], ["mill_solver.M", "200000"]),
    "unknown mill_solver key": (edited(r"^  M: 10$", "  M: 10\n  grate_mm: 5"), [], ["grate_mm", "mill_solver"]),
    "crushing_law inf": (edited(r"^  n_tracers: 4$", "  n_tracers: 4\n  crushing_law: {fragment_shape: .inf}"), [],
                         ["mill_solver.crushing_law.fragment_shape"]),
    "speed 1.2 of critical": (edited(r"^    speed_fraction_of_critical: 0.6$", "    speed_fraction_of_critical: 1.2"), [],
                              ["mills.test_mill.speed_fraction_of_critical", "N_c = 42.3/sqrt(D) = 66.88 rpm",
                               "@FILE:speed_fraction_of_critical"]),
    "speed_rpm above critical": (edited(r"^    speed_fraction_of_critical: 0.6$", "    speed_rpm: 80"), [],
                                 ["mills.test_mill.speed_rpm", "critical speed N_c"]),
    "both speeds": (edited(r"^    speed_fraction_of_critical: 0.6$", "    speed_fraction_of_critical: 0.6\n    speed_rpm: 30"), [],
                    ["mills.test_mill"]),
    "fill fraction NaN": (edited(r"^    fill_fraction: 0.30$", "    fill_fraction: .nan"), [],
                          ["mills.test_mill.fill_fraction", "not a finite number"]),
    "unknown mill key": (edited(r"^    restitution: 0.3$", "    restitution: 0.3\n    lifter_angle_deg: 15"), [],
                         ["lifter_angle_deg", "mills.test_mill"]),
    "rock larger than the slab": (edited(r"^    slab_thickness_m: 0.06$", "    slab_thickness_m: 0.031"), [],
                                  ["mills.test_mill.slab_thickness_m"]),
    "dem target not a mill": (edited(r"^  targets: \[test_mill\]$", "  targets: [big_mill]"), [],
                              ["dem.targets", "big_mill"]),
    "kernel width inf": (edited(r"^  kernel_width_diameters: 1.0$", "  kernel_width_diameters: .inf"), [],
                         ["coarse_grain.kernel_width_diameters"]),
    "n_streamlines as a string": (edited(r"^  n_streamlines: 8$", '  n_streamlines: "8"'), [], ["kinematics.n_streamlines"]),
    "lab drum negative diameter": (edited(r"^    diameter: 0.138$", "    diameter: -0.138"), [],
                                   ["lab_drums.mixing_drum.diameter"]),
    "validation M zero": (edited(r"M: \[10\], seeds: \[1\]", "M: [0], seeds: [1]"), [], ["validation.default.0.M.0"]),
    "unknown section": (appended("mill_solvers:\n  M: 7\n"), [], ["mill_solvers", "(top level)"]),
    "results_dir a number (--config)": (CI_TEXT, ["results_dir=5"], ["results_dir", "--config"]),
}


def run_snakemake_dry(tmp_path: Path, text: str, overrides: list) -> subprocess.CompletedProcess:
    configfile = tmp_path / "my_config.yaml"
    configfile.write_text(text)
    command = [str(SNAKEMAKE), "-n", "--cores", "1", "--configfile", str(configfile), "--replace-workflow-config",
               "--config", f"results_dir={tmp_path / 'results'}", *overrides]
    if any(o.startswith("results_dir=") for o in overrides):
        command = [c for c in command if not c.startswith("results_dir=") or c in overrides]
    return subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("case", CONFIG_CASES)
def test_bad_config_is_refused_at_the_door(tmp_path, case):
    text, overrides, wanted = CONFIG_CASES[case]
    done = run_snakemake_dry(tmp_path, text, overrides)
    output = done.stdout + done.stderr
    assert done.returncode != 0, output[-3000:]
    assert "config error" in output, output[-3000:]
    for want in wanted:
        if want.startswith("@FILE:"):
            want = f"my_config.yaml:{line_of(text, want[6:].splitlines()[-1])}"
        assert want in output, f"{want!r} not in:\n{output[-3000:]}"
    no_traceback(output)
    assert not (tmp_path / "results").exists()  # nothing ran


def test_good_configs_still_pass(tmp_path):
    """The guard is not a wall: ci.yaml, a --config override of a nested number (a string
    on the command line), and an operating point in a run are accepted."""
    for text, overrides in [(CI_TEXT, []), (CI_TEXT, ["mill_solver={M: 12, p_max: 0.4}"]),
                            (edited(r"^  ci_all_three: \{source: test_mill, target: final\}$",
                                    "  ci_all_three: {source: test_mill, target: final, throughput_t_per_h: 0.5, "
                                    "speed_rpm: 40, charge_mass_t: 0.1}"), [])]:
        done = run_snakemake_dry(tmp_path, text, overrides)
        assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]


@pytest.mark.xfail(strict=True, reason="snakemake parses every --configfile itself before the workflow starts and "
                                       "says only 'Config file must be given as JSON or YAML' (docs/robustness.md)")
@pytest.mark.parametrize("text", ["", "# only a comment\n", "mill_solver:\n  M: [10\n", "- M: 10\n"],
                         ids=["empty", "comment-only", "YAML syntax error", "a list"])
def test_an_unreadable_configfile_given_to_snakemake_is_named(tmp_path, text):
    done = run_snakemake_dry(tmp_path, text, [])
    output = done.stdout + done.stderr
    assert done.returncode != 0
    no_traceback(output)
    assert "my_config.yaml" in output


# ------------------------------------------------------------------ CLI config files


@pytest.fixture(scope="module")
def kin():
    return synthetic_mill_kinematics()


@pytest.fixture(scope="module")
def kin_file(kin, tmp_path_factory):
    return kin.save(tmp_path_factory.mktemp("kin") / "kinematics.npz", "synthetic")


@pytest.fixture(scope="module")
def finished(kin_file, tmp_path_factory):
    """A finished mill run: its folder, the config it ran, and the bytes of its files."""
    folder = tmp_path_factory.mktemp("finished")
    config = folder.parent / "finished_run.yaml"
    config.write_text(yaml.safe_dump({**RUN, "kinematics": str(kin_file)}))
    out = folder / "out"
    assert hetmill_cli(["mill", str(config), "--out", str(out), "--quiet", "--no-animation"]) == 0
    return out, config, files_of(out)


def refused(capsys, code: int, rc: int, wanted: list[str]):
    err = capsys.readouterr().err
    assert rc == code, err
    for want in wanted:
        assert want in err, f"{want!r} not in {err!r}"
    no_traceback(err)
    return err


MILL_CONFIG_CASES = {
    "empty file": ("", ["mill.yaml", "empty"]),
    "comment-only file": ("# M: 10\n", ["mill.yaml", "empty (or holds only comments)"]),
    "duplicate key": ("M: 8\nM: 9\nrevolutions: 1\n", ["mill.yaml:2", "'M' given twice"]),
    "duplicate section": ("mill_solver: {M: 8}\nruns: {a: {seed: 2}}\nmill_solver: {M: 9}\n",
                          ["mill.yaml:3", "'mill_solver' given twice"]),
    "quoted 0.3": ("p_max: '0.3'\nrevolutions: 1\noutput_revolutions: [0, 1]\n", ["mill.yaml", "p_max", "'0.3'"]),
    "M abc": ("M: abc\nrevolutions: 1\noutput_revolutions: [0, 1]\n", ["mill.yaml", "M must be int", "'abc'"]),
    "grate NaN": ("grate_size_mm: .nan\nrevolutions: 1\noutput_revolutions: [0, 1]\n", ["mill.yaml", "grate_size_mm"]),
    "feed inf": ("feed_size_max_mm: .inf\nrevolutions: 1\noutput_revolutions: [0, 1]\n", ["mill.yaml", "feed_size_max_mm"]),
    "output beyond revolutions": ("revolutions: 1\noutput_revolutions: [0, 2]\n", ["mill.yaml", "output_revolutions", "beyond"]),
    "a list": ("- 1\n- 2\n", ["mill.yaml:1", "must be a mapping"]),
    "not YAML": ("M: [8\n", ["mill.yaml", "not valid YAML"]),
}


@pytest.mark.parametrize("case", MILL_CONFIG_CASES)
def test_bad_mill_config_file_is_refused(tmp_path, capsys, finished, kin_file, case):
    text, wanted = MILL_CONFIG_CASES[case]
    out, _, before = finished
    (tmp_path / "mill.yaml").write_text(text)
    rc = hetmill_cli(["mill", str(tmp_path / "mill.yaml"), "--kinematics", str(kin_file), "--out", str(out), "--quiet"])
    refused(capsys, 2, rc, wanted)
    assert files_of(out) == before


def test_more_tracers_than_cells_are_refused(tmp_path, capsys, kin_file):
    (tmp_path / "mill.yaml").write_text("M: 1\nn_tracers: 10000\nrevolutions: 1\noutput_revolutions: [0, 1]\n")
    out = tmp_path / "o"
    rc = hetmill_cli(["mill", str(tmp_path / "mill.yaml"), "--kinematics", str(kin_file), "--out", str(out), "--quiet"])
    refused(capsys, 2, rc, ["n_tracers = 10000 exceeds the"])
    assert files_of(out) == {}


def test_a_missing_mill_config_file_is_named(tmp_path, capsys, kin_file):
    rc = hetmill_cli(["mill", str(tmp_path / "nothing.yaml"), "--kinematics", str(kin_file), "--out", str(tmp_path / "o")])
    refused(capsys, 2, rc, ["nothing.yaml", "does not exist"])


def test_a_params_file_with_nan_is_refused(tmp_path, capsys, kin_file):
    rc = hetmill_cli(["mill", "--params", params(tmp_path, "mill", {**RUN, "c0_per_s": float("nan")}), "--kinematics",
                      str(kin_file), "--out", str(tmp_path / "o")])
    refused(capsys, 2, rc, ["c0_per_s"])


@pytest.mark.parametrize("text, wanted", [("", ["empty"]), ("mills: {a: {}}\nmills: {b: {}}\n", ["mills.yaml:2", "'mills'"]),
                                          ("mills:\n  test_mill: {x: 1\n", ["not valid YAML"])])
def test_bad_liggghts_inputs_config_is_named(tmp_path, capsys, text, wanted):
    (tmp_path / "mills.yaml").write_text(text)
    rc = liggghts_cli(["folder", "--config", str(tmp_path / "mills.yaml"), "--mill", "test_mill"])
    refused(capsys, 1, rc, ["mills.yaml", *wanted])


def test_liggghts_inputs_refuses_a_speed_above_critical(tmp_path, capsys):
    mill = yaml.safe_load(CI_TEXT)["mills"]["test_mill"]
    mill = {**mill, "speed_fraction_of_critical": 1.05}
    rc = liggghts_cli(["prepare", "--params", params(tmp_path, "mill", {**mill, "name": "test_mill"}), str(tmp_path / "dem")])
    refused(capsys, 1, rc, ["speed_rpm", "critical speed N_c = 42.3/sqrt(D) = 66.88 rpm"])
    assert not (tmp_path / "dem" / "in.mill").exists()


@pytest.mark.parametrize("text", ["", "# lab scenes\n"])
def test_an_empty_lab_drum_config_is_named(tmp_path, capsys, kin_file, text):
    (tmp_path / "lab.yaml").write_text(text)
    rc = hetmill_cli(["lab-drum", str(tmp_path / "lab.yaml"), "--scene", "mixing", "--kinematics", str(kin_file),
                      "--out", str(tmp_path / "o")])
    refused(capsys, 2, rc, ["lab.yaml", "empty"])


# ------------------------------------------------------------------ stage files


def written(target: Path, data) -> Path:
    (target.write_text if isinstance(data, str) else target.write_bytes)(data)
    return target


def damaged(source: Path, target: Path, how: str) -> Path:
    data = bytearray(source.read_bytes())
    if how == "empty":
        data = bytearray()
    elif how == "truncated":
        data = data[: len(data) // 2]
    elif how.startswith("flip"):  # one bit, at a fraction of the file
        at = int(float(how[4:]) * (len(data) - 1))
        data[at] ^= 0x10
    elif how == "garbage":
        data = bytearray(b"not an npz file at all\n" * 10)
    target.write_bytes(bytes(data))
    return target


def rewritten(source: Path, target: Path, kind: str, change) -> Path:
    """The file re-written with a valid format record after change(arrays): an edit made
    with the format's own writer, which only the value checks can catch."""
    arrays, record = stage_file.read_npz(source, kind)
    change(arrays)
    return stage_file.write_npz(target, arrays, kind, record["inputs_hash"], compressed=kind != "mill checkpoint")


def legacy(source: Path, target: Path) -> Path:
    """The file as the previous version wrote it: plain np.savez, no format record."""
    with np.load(source) as data:
        arrays = {k: data[k] for k in data.files}
    np.savez(target, **arrays)
    return target


def edited_in_place(source: Path, target: Path) -> Path:
    """One array changed and the old format record put back: what an edit by hand does."""
    with np.load(source) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["point_mass"] = arrays["point_mass"] * 1.01
    np.savez(target, **arrays)
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "a") as new:
        new.comment = old.comment
    return target


KINEMATICS_CASES = {
    "empty": (lambda s, t: damaged(s, t, "empty"), ["empty (0 bytes)"]),
    "truncated": (lambda s, t: damaged(s, t, "truncated"), ["truncated or corrupt"]),
    "bit flipped early": (lambda s, t: damaged(s, t, "flip0.05"), []),
    "bit flipped in the middle": (lambda s, t: damaged(s, t, "flip0.5"), []),
    "bit flipped late": (lambda s, t: damaged(s, t, "flip0.97"), []),
    "not an npz": (lambda s, t: damaged(s, t, "garbage"), ["truncated or corrupt"]),
    "older format": (legacy, ["no format record"]),
    "without edges": (lambda s, t: rewritten(s, t, "kinematics", lambda a: a.pop("edges")), ["lacks array(s) ['edges']"]),
    "dt NaN": (lambda s, t: rewritten(s, t, "kinematics", lambda a: a.update(dt=np.array(np.nan))), ["'dt'"]),
    "dt negative": (lambda s, t: rewritten(s, t, "kinematics", lambda a: a.update(dt=np.array(-0.1))), ["'dt'"]),
    "negative point_mass": (lambda s, t: rewritten(s, t, "kinematics", lambda a: a["point_mass"].__setitem__(3, -1.0)),
                            ["'point_mass'"]),
    "edge to a missing point": (lambda s, t: rewritten(s, t, "kinematics", lambda a: a["edges"].__setitem__((0, 1), 10**6)),
                                ["'edges'"]),
    "edited values": (edited_in_place, ["checksum mismatch"]),
}


def edges_changed(change):
    """The graph arrays (edges, edge_lengths, edge_normals) rewritten together by change(arrays)."""
    return lambda s, t: rewritten(s, t, "kinematics", change)


def without_edges(arrays):
    for name in ("edges", "edge_lengths", "edge_normals"):
        arrays[name] = arrays[name][:0]


def without_point(arrays, point: int):
    keep = ~np.any(arrays["edges"] == point, axis=1)
    for name in ("edges", "edge_lengths", "edge_normals"):
        arrays[name] = arrays[name][keep]


def with_edge_repeated(arrays, edge: int, reverse: bool):
    e = arrays["edges"][edge]
    arrays["edges"] = np.vstack([arrays["edges"], e[::-1] if reverse else e])
    arrays["edge_lengths"] = np.append(arrays["edge_lengths"], arrays["edge_lengths"][edge])
    arrays["edge_normals"] = np.vstack([arrays["edge_normals"], arrays["edge_normals"][edge]])


def scaled(name: str, factor, at=None):
    def change(arrays):
        if at is None:
            arrays[name] = arrays[name] * factor
        else:
            arrays[name][at] *= factor
    return lambda s, t: rewritten(s, t, "kinematics", change)


# Well-formed, correctly checksummed files wrong in content: only the semantic checks of
# KinematicsResult.check catch them.
KINEMATICS_CASES.update({
    "point_xy NaN": (scaled("point_xy", np.nan, (4, 0)), ["'point_xy' is not finite at point 4"]),
    "point field NaN": (scaled("field_shear_rate", np.nan, 2), ["'field_shear_rate' is not finite at point 2"]),
    "negative fluctuating velocity": (scaled("field_fluctuating_velocity", -1.0, 6),
                                      ["'field_fluctuating_velocity' is negative at point 6"]),
    "negative kinetic pressure": (scaled("field_kinetic_pressure", -1.0, 0), ["'field_kinetic_pressure' is negative"]),
    "rho_b zero": (scaled("field_rho_b", 0.0, 9), ["'field_rho_b' is not positive at point 9"]),
    "pressure of flipped sign": (scaled("field_pressure", -1.0), ["'field_pressure' is tensile on average"]),
    "no edges": (edges_changed(without_edges), ["'edges' is empty"]),
    "a self-loop": (edges_changed(lambda a: a["edges"].__setitem__((3, 1), a["edges"][3, 0])),
                    ["'edges' row 3 joins point"]),
    "an edge twice": (edges_changed(lambda a: with_edge_repeated(a, 7, reverse=False)), ["both join points"]),
    "an edge twice, reversed": (edges_changed(lambda a: with_edge_repeated(a, 7, reverse=True)), ["both join points"]),
    "an isolated point": (edges_changed(lambda a: without_point(a, 11)), ["'edges' falls apart into 2 pieces",
                                                                          "point 11 is not connected"]),
    "zero edge length": (scaled("edge_lengths", 0.0, 5), ["'edge_lengths' row 5 is 0.0"]),
    "dt of no whole number of steps": (scaled("dt", 1.01), ["'dt'", "steps per revolution"]),
    "dt of another steps per revolution": (scaled("dt", 40 / 41), ["'streamline_n_points'", "'streamline_period'"]),
    "a streamline period edited": (scaled("streamline_period", 1.2, 2), ["streamline 2", "'streamline_period'"]),
})



@pytest.mark.parametrize("case", KINEMATICS_CASES)
def test_a_bad_kinematics_file_is_refused_naming_it(tmp_path, capsys, finished, kin_file, case):
    make, wanted = KINEMATICS_CASES[case]
    out, config, before = finished
    bad = make(kin_file, tmp_path / "bad_kinematics.npz")
    rc = hetmill_cli(["mill", str(config), "--kinematics", str(bad), "--out", str(out), "--quiet"])
    refused(capsys, 2, rc, [str(bad), *wanted])
    assert files_of(out) == before


def test_a_missing_kinematics_file_is_named(tmp_path, capsys, finished):
    out, config, before = finished
    rc = hetmill_cli(["mill", str(config), "--kinematics", str(tmp_path / "none.npz"), "--out", str(out)])
    refused(capsys, 2, rc, ["none.npz", "does not exist"])
    assert files_of(out) == before


def test_every_single_bit_flip_of_a_kinematics_file_is_caught(tmp_path, kin_file):
    """40 positions spread over the file (zip headers, npy headers, data, the record)."""
    for at in np.linspace(0.0, 1.0, 40):
        bad = damaged(kin_file, tmp_path / "flipped.npz", f"flip{at}")
        with pytest.raises(stage_file.StageFileError, match=re.escape(str(bad))):
            from hetmill.kinematics.pipeline import KinematicsResult

            KinematicsResult.load(bad)


@pytest.fixture(scope="module")
def fields_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fields")
    return save_fields(rigid_rotation_fields(radius=0.5, omega=1.0, cells=40), folder / "fields.npz", "rigid")


FIELDS_CASES = {
    "empty": (lambda s, t: damaged(s, t, "empty"), ["empty"]),
    "truncated": (lambda s, t: damaged(s, t, "truncated"), ["truncated or corrupt"]),
    "bit flipped": (lambda s, t: damaged(s, t, "flip0.6"), []),
    "older format": (legacy, ["no format record"]),
    "a kinematics file": (None, ["is a 'kinematics' file, not a 'fields' file"]),
    "without rho_b": (lambda s, t: rewritten(s, t, "fields", lambda a: a.pop("rho_b")), ["lacks array(s) ['rho_b']"]),
    "omega NaN": (lambda s, t: rewritten(s, t, "fields", lambda a: a.update(omega=np.array(np.nan))), ["'omega'"]),
}


def at_charge_cell(name: str, value: float):
    """fields.npz with `name` set to value at the first mask cell, (row j, column i)."""
    def change(arrays):
        j, i = np.argwhere(arrays["mask"])[0]
        arrays[name][j, i] = value
    return lambda s, t: rewritten(s, t, "fields", change)


def tensile(arrays):
    arrays["pressure"] = np.where(arrays["mask"], -100.0, 0.0)


# Well-formed, correctly checksummed fields wrong in content: caught by the checks of Fields.
FIELDS_CASES.update({
    "NaN kinetic pressure in the mask": (at_charge_cell("kinetic_pressure", np.nan),
                                         ["'kinetic_pressure' is not finite inside the mask", "at cell (row"]),
    "negative kinetic pressure": (at_charge_cell("kinetic_pressure", -5.0), ["'kinetic_pressure' is negative", "-5"]),
    "negative fluctuating velocity": (at_charge_cell("fluctuating_velocity", -0.1), ["'fluctuating_velocity' is negative"]),
    "negative rho_b": (at_charge_cell("rho_b", -1.0), ["'rho_b' is negative"]),
    "negative solid fraction": (at_charge_cell("solid_fraction", -0.2), ["'solid_fraction' is negative"]),
    "tensile pressure": (lambda s, t: rewritten(s, t, "fields", tensile), ["'pressure' is tensile on average", "-100"]),
})


@pytest.mark.parametrize("case", FIELDS_CASES)
def test_a_bad_fields_file_is_refused_naming_it(tmp_path, capsys, fields_file, kin_file, case):
    make, wanted = FIELDS_CASES[case]
    bad = (make or (lambda s, t: written(t, kin_file.read_bytes())))(fields_file, tmp_path / "bad_fields.npz")
    out = tmp_path / "kinematics"
    rc = kinematics_cli([str(bad), "--out", str(out), "--n-streamlines", "4", "--steps-per-revolution", "20"])
    refused(capsys, 2, rc, [str(bad), *wanted])
    assert not (out / "kinematics.npz").exists()


@pytest.fixture(scope="module")
def dem_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dem") / "run"
    fake_dem_run(folder)
    return folder


def edited_summary(source: Path, target: Path) -> Path:
    body = json.loads(source.read_text())
    body["omega_rad_s"] = 40.0
    target.write_text(json.dumps(body))
    return target


SUMMARY_CASES = {
    "empty": (lambda s, t: written(t, ""), ["DEM summary file", "empty"]),
    "truncated": (lambda s, t: written(t, s.read_text()[:40]), ["truncated or corrupt"]),
    "edited": (edited_summary, ["checksum mismatch"]),
    "older format": (lambda s, t: written(t, json.dumps({k: v for k, v in json.loads(s.read_text()).items()
                                                         if k != stage_file.RECORD_KEY})), ["no format record"]),
    "missing key": (lambda s, t: stage_file.write_json(t, {"radius_m": 0.2}, "DEM summary", ""), ["lacks key(s)"]),
}


@pytest.mark.parametrize("case", SUMMARY_CASES)
def test_a_bad_dem_summary_is_refused_naming_it(tmp_path, capsys, dem_run, case):
    make, wanted = SUMMARY_CASES[case]
    bad = make(dem_run / "dem_summary.json", tmp_path / "dem_summary.json")
    out = tmp_path / "fields"
    rc = coarse_grain_cli([str(dem_run / "dump" / "particles.dump"), "--summary", str(bad), "--out", str(out), "--no-plots"])
    refused(capsys, 2, rc, [str(bad), *wanted])
    assert not (out / "fields.npz").exists()


def edited_dump(change):
    """The fake DEM run's dump with change(frames) applied to its frames (read in full)."""
    def make(source: Path, target: Path) -> Path:
        frames = list(iter_frames(source))
        change(frames)
        for k, frame in enumerate(frames):
            write_dump(target, frame.timestep, frame.box, frame.columns, append=k > 0)
        return target
    return make


def emptied(frame):
    frame.columns = {name: values[:0] for name, values in frame.columns.items()}


DUMP_CASES = {
    "a frame with no atoms": (edited_dump(lambda f: emptied(f[1])), ["frame of timestep 2000 has no atoms"]),
    "a negative radius": (edited_dump(lambda f: f[0]["radius"].__setitem__(17, -0.01)),
                          ["atom 17 of timestep 1000 has radius -0.01"]),
    "a zero mass": (edited_dump(lambda f: f[2]["mass"].__setitem__(3, 0.0)), ["atom 3 of timestep 3000 has mass 0"]),
}


@pytest.mark.parametrize("case", DUMP_CASES)
def test_a_bad_dump_is_refused_naming_it(tmp_path, capsys, dem_run, case):
    make, wanted = DUMP_CASES[case]
    bad = make(dem_run / "dump" / "particles.dump", tmp_path / "bad.dump")
    out = tmp_path / "fields"
    rc = coarse_grain_cli([str(bad), "--summary", str(dem_run / "dem_summary.json"), "--out", str(out), "--no-plots"])
    refused(capsys, 2, rc, [str(bad), *wanted])
    assert not (out / "fields.npz").exists()


# ------------------------------------------------------------------ checkpoints


@pytest.fixture(scope="module")
def interrupted(kin, tmp_path_factory):
    """A mill run stopped after 50 of its 80 steps (what a kill leaves: the checkpoint of
    step 40): its checkpoint and config."""
    folder = tmp_path_factory.mktemp("interrupted")
    config = MillConfig.from_dict(RUN)
    run_mill(kin, config, checkpoint=folder / "checkpoint.npz", stop_after_step=50, progress=False)
    return folder / "checkpoint.npz", config


def checkpoint_inputs(kin, config) -> str:
    return stage_file.inputs_hash({"config": config.hash(), "kinematics": kin.checksum()})


def edited_checkpoint(change):
    def make(kin, config, source, target):
        arrays, _ = stage_file.read_npz(source, "mill checkpoint")
        change(arrays)
        return stage_file.write_npz(target, arrays, "mill checkpoint", checkpoint_inputs(kin, config), compressed=False)
    return make


def other_kinematics(kin, tmp_path):
    """Kinematics of the same size and shape, other fields (another run's file)."""
    fields = dict(kin.point_fields, fluctuating_velocity=kin.point_fields["fluctuating_velocity"] * 1.5)
    return replace(kin, point_fields=fields).save(tmp_path / "other_kinematics.npz", "other")


CHECKPOINT_CASES = {
    # case: (make(kin, config, checkpoint, target) -> checkpoint, kinematics to resume on, config, wanted)
    "another kinematics of the same size": (None, "other", RUN, ["made from other inputs", "another run's file"]),
    "another config": (None, "same", {**RUN, "seed": 2}, ["made from other inputs"]),
    "empty": (lambda k, c, s, t: damaged(s, t, "empty"), "same", RUN, ["empty"]),
    "truncated": (lambda k, c, s, t: damaged(s, t, "truncated"), "same", RUN, ["truncated or corrupt"]),
    "bit flipped": (lambda k, c, s, t: damaged(s, t, "flip0.5"), "same", RUN, []),
    "bit flipped near the end": (lambda k, c, s, t: damaged(s, t, "flip0.9"), "same", RUN, []),
    "older format": (lambda k, c, s, t: legacy(s, t), "same", RUN, ["no format record"]),
    "step 10^6": (edited_checkpoint(lambda a: a.update(step=np.int64(10**6))), "same", RUN,
                  ["step 1000000 lies outside the run's 0 to 80 steps"]),
    "negative step": (edited_checkpoint(lambda a: a.update(step=np.int64(-3))), "same", RUN, ["step -3"]),
    "NaN strengths": (edited_checkpoint(lambda a: a["carried"][0].__setitem__((5, 2), np.nan)), "same", RUN,
                      ["cell properties must be finite"]),
    "negative size": (edited_checkpoint(lambda a: a["sizes"].__setitem__((7, 1), -0.01)), "same", RUN,
                      ["sizes must be finite and positive"]),
    "offset out of range": (edited_checkpoint(lambda a: a["offsets"].__setitem__(0, 10**5)), "same", RUN,
                            ["ring offsets out of range"]),
    "history of another length": (edited_checkpoint(lambda a: a.update(history_breaks=a["history_breaks"][:-3])), "same",
                                  RUN, ["history 'breaks'"]),
}


CHECKPOINT_CASES["step disagreeing with the offsets"] = (
    edited_checkpoint(lambda a: a.update(step=a["step"] + 1)), "same", RUN,
    ["'step' 41 disagrees with its ring 'offsets'", "ring 0"])
CHECKPOINT_CASES["one ring's offset edited"] = (
    edited_checkpoint(lambda a: a["offsets"].__setitem__(2, (a["offsets"][2] + 1) % np.diff(a["streamline_start"])[2])),
    "same", RUN, ["disagrees with its ring 'offsets': ring 2", "1 of 5 rings disagree"])
CHECKPOINT_CASES["a tracer twice"] = (edited_checkpoint(lambda a: a["carried"][2].__setitem__(a["carried"][2] == 1, 0.0)),
                                      "same", RUN, ["tracer ids"])


@pytest.mark.parametrize("case", CHECKPOINT_CASES)
def test_a_bad_checkpoint_is_refused_naming_it(tmp_path, capsys, kin, kin_file, interrupted, case):
    make, which, run, wanted = CHECKPOINT_CASES[case]
    source, config = interrupted
    out = tmp_path / "out"
    out.mkdir()
    target = out / "checkpoint.npz"
    if make is None:
        target.write_bytes(source.read_bytes())
    else:
        make(kin, config, source, target)
    before = target.read_bytes()
    kinematics = kin_file if which == "same" else other_kinematics(kin, tmp_path)
    rc = hetmill_cli(["mill", "--params", params(tmp_path, "mill", run), "--kinematics", str(kinematics), "--out", str(out),
                      "--quiet", "--no-animation"])
    refused(capsys, 2, rc, [str(target), *wanted])
    assert target.read_bytes() == before and not (out / "summary.json").exists()


def test_a_good_checkpoint_resumes(tmp_path, capsys, kin, kin_file, interrupted):
    """The guard lets the real thing through: the interrupted run resumes and finishes."""
    source, _ = interrupted
    out = tmp_path / "out"
    out.mkdir()
    (out / "checkpoint.npz").write_bytes(source.read_bytes())
    rc = hetmill_cli(["mill", "--params", params(tmp_path, "mill", RUN), "--kinematics", str(kin_file), "--out", str(out),
                      "--quiet", "--no-animation"])
    assert rc == 0, capsys.readouterr().err
    assert json.loads((out / "summary.json").read_text())["n_steps"] == 80


# ------------------------------------------------------------------ bounds, tracers


def test_a_run_beyond_the_machines_memory_is_refused_with_the_estimate(tmp_path, capsys, kin, kin_file):
    available = next(int(line.split()[1]) * 1024 for line in Path("/proc/meminfo").read_text().splitlines()
                     if line.startswith("MemAvailable:"))
    per_output = 8 * kin.point_xy.shape[0] * 100_000
    outputs = list(np.linspace(0, 1, int(available / per_output) + 2))
    run = {**RUN, "M": 100_000, "output_revolutions": outputs}
    assert memory_estimate_bytes(MillSolver(kin, MillConfig.from_dict(run))) > available
    rc = hetmill_cli(["mill", "--params", params(tmp_path, "mill", run), "--kinematics", str(kin_file),
                      "--out", str(tmp_path / "o")])
    err = refused(capsys, 2, rc, ["M = 100000", "GB available"])
    assert re.search(r"needs about [0-9.]+ GB", err)


def test_ten_thousand_tracers_at_M_10_each_have_their_own_cell():
    big = synthetic_mill_kinematics(steps_per_revolution=100, n_streamlines=12)  # 1200 points, 12 000 cells
    solver = MillSolver(big, MillConfig(M=10, n_tracers=10_000, revolutions=0.05, output_revolutions=(0,)))
    state = solver.initial_state()
    ids = state.carried[2]
    assert np.array_equal(np.sort(ids[ids >= 0]), np.arange(10_000))  # each id once: no cell holds two
    history = solver.new_history(state)
    solver.step(state, history)
    assert np.all(history.tracer_point[:2] >= 0)  # every tracer has a path (no phantom)
    with pytest.raises(ValueError, match="n_tracers = 10000 exceeds the 9600 cells"):
        MillSolver(big, MillConfig(M=8, n_tracers=10_000)).initial_state()


# ------------------------------------------------------------------ locks


@pytest.mark.parametrize("cli, argv", [
    ("mill", lambda out, k, f, d: ["mill", "--params", params(out.parent, "mill", RUN), "--kinematics", str(k),
                                   "--out", str(out)]),
    ("kinematics", lambda out, k, f, d: [str(f), "--out", str(out)]),
    ("coarse_grain", lambda out, k, f, d: [str(d / "dump" / "particles.dump"), "--summary", str(d / "dem_summary.json"),
                                           "--out", str(out)]),
    ("liggghts_inputs", lambda out, k, f, d: ["prepare", "--params", params(out.parent, "mill", {
        **yaml.safe_load(CI_TEXT)["mills"]["test_mill"], "name": "test_mill"}), str(out)]),
    ("validate", lambda out, k, f, d: ["validate", "segregation", "--M", "2", "--cells-per-side", "4", "--out", str(out)]),
])
def test_a_folder_in_use_is_refused_naming_the_other_run(tmp_path, capsys, kin_file, fields_file, dem_run, cli, argv):
    out = tmp_path / "out"
    main = {"mill": hetmill_cli, "validate": hetmill_cli, "kinematics": kinematics_cli,
            "coarse_grain": coarse_grain_cli, "liggghts_inputs": liggghts_cli}[cli]
    with folder_lock(out, command="the first run"):
        rc = main(argv(out, kin_file, fields_file, dem_run))
    refused(capsys, 1 if cli == "liggghts_inputs" else 2, rc, [str(out), f"PID {os.getpid()}: the first run"])
    assert [p.name for p in out.iterdir()] == [".lock"]  # nothing written


def test_two_mill_clis_on_one_out_the_second_is_refused_and_the_first_finishes(tmp_path, kin_file):
    run = {**RUN, "revolutions": 6.0, "output_revolutions": [0, 3, 6]}
    command = [sys.executable, "-m", "hetmill", "mill", "--params", params(tmp_path, "mill", run), "--kinematics", str(kin_file),
               "--quiet", "--no-animation", "--out"]
    env = dict(os.environ, NUMBA_THREADING_LAYER="workqueue")
    first = subprocess.Popen(command + [str(tmp_path / "shared")], env=env, cwd=REPO, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    lock = tmp_path / "shared" / ".lock"
    deadline = time.monotonic() + 120
    while not (lock.exists() and f"PID {first.pid}" in lock.read_text()):
        assert first.poll() is None and time.monotonic() < deadline, first.communicate()
        time.sleep(0.05)
    began = time.monotonic()
    second = subprocess.run(command + [str(tmp_path / "shared")], env=env, cwd=REPO, capture_output=True, text=True)
    refused_after = time.monotonic() - began
    assert first.poll() is None, "the first run ended before the second was tried: make it longer"
    assert second.returncode == 2 and f"PID {first.pid}" in second.stderr and "in use by another run" in second.stderr
    no_traceback(second.stderr)
    assert refused_after < 30  # at once: the time to start Python, not the first run's time
    out, err = first.communicate(timeout=600)
    assert first.returncode == 0, err
    alone = subprocess.run(command + [str(tmp_path / "alone")], env=env, cwd=REPO, capture_output=True, text=True)
    assert alone.returncode == 0, alone.stderr
    for name in ("psd.csv", "tracers.csv", "d50_field.vtp"):
        assert (tmp_path / "shared" / name).read_bytes() == (tmp_path / "alone" / name).read_bytes(), name


@pytest.mark.parametrize("text, wanted", [("", "not JSON"), ("{\"mill\": 3}", "no 'coarse_grain' object"),
                                          ("{\"coarse_grain\": {\"kernel_width\": 1}}", "kernel_width")])
def test_a_bad_params_file_of_the_fields_stage_is_named(tmp_path, capsys, dem_run, text, wanted):
    (tmp_path / "params.json").write_text(text)
    rc = coarse_grain_cli([str(dem_run / "dump" / "particles.dump"), "--summary", str(dem_run / "dem_summary.json"),
                           "--out", str(tmp_path / "fields"), "--params", str(tmp_path / "params.json")])
    refused(capsys, 2, rc, ["params.json", wanted])
    assert not (tmp_path / "fields").exists()
