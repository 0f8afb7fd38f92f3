"""DEM stage: parameter validation, shell geometry, input rendering, and real LIGGGHTS runs."""
from __future__ import annotations

import dataclasses
import json
import math
import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from hetmill.common.dump import iter_frames as read_frames
from liggghts_inputs import LiggghtsError, MillParameters, critical_speed_rpm, prepare_run_folder, run_liggghts
from liggghts_inputs.geometry import extrude_triangles, polygon_area, shell_polygon
from liggghts_inputs.prepare import DUMP_RELATIVE, LOG_NAME, render_input, run_folder_name
from liggghts_inputs.runner import check_run, parse_log
from liggghts_inputs.snapshot import draw_snapshot

REPO = Path(__file__).resolve().parents[1]
MILLS = yaml.safe_load((REPO / "config" / "config.yaml").read_text())["mills"]
HAVE_LIGGGHTS = shutil.which("liggghts") is not None and shutil.which("mpirun") is not None


def mill(name="ag_mill", **overrides) -> MillParameters:
    config = dict(MILLS[name])
    if "speed_fraction_of_critical" in overrides or "speed_rpm" in overrides:
        config.pop("speed_rpm", None)
        config.pop("speed_fraction_of_critical", None)
    config.update(overrides)
    return MillParameters.from_config(name, config)


# ---- validation: every error names its key ---------------------------------------------
@pytest.mark.parametrize("overrides, key", [
    ({"speed_rpm": -13.5}, "speed_rpm"),
    ({"speed_rpm": 0.0}, "speed_rpm"),
    ({"speed_fraction_of_critical": -0.5}, "speed_fraction_of_critical"),
    ({"fill_fraction": 1.0}, "fill_fraction"),
    ({"fill_fraction": 1.3}, "fill_fraction"),
    ({"fill_fraction": 0.0}, "fill_fraction"),
    ({"fill_fraction": 0.85}, "fill_fraction"),          # cannot be inserted at random
    ({"diameter_m": -6.0}, "diameter_m"),
    ({"lifter_count": 100}, "lifter_count"),             # 100 x 0.2 m > circumference 18.8 m
    ({"lifter_height_m": 1.0}, "lifter_height_m"),       # more than a quarter of the radius
    ({"lifter_width_m": 7.0}, "lifter_width_m"),
    ({"lifter_face_angle_deg": 40.0}, "lifter_face_angle_deg"),  # faces meet below the top
    ({"lifter_face_angle_deg": 95.0}, "lifter_face_angle_deg"),
    ({"lifter_count": 2.5}, "lifter_count"),
    ({"slab_thickness_m": 0.2}, "slab_thickness_m"),
    ({"rock_diameter_min_m": 0.3}, "rock_diameter_min_m"),
    ({"rock_diameter_max_m": 2.0}, "rock_diameter_max_m"),
    ({"youngs_modulus_pa": 1e6}, "youngs_modulus_pa"),
    ({"restitution": 1.5}, "restitution"),
    ({"sliding_friction": -0.1}, "sliding_friction"),
    ({"rayleigh_fraction": 0.9}, "rayleigh_fraction"),
    ({"runup_revolutions": 0}, "runup_revolutions"),
    ({"sampling_revolutions": -1}, "sampling_revolutions"),
    ({"frames_per_revolution": 2}, "frames_per_revolution"),
    ({"rho_m_kg_m3": "heavy"}, "rho_m_kg_m3"),
    ({"size_classes": 0}, "size_classes"),
    ({"seed": -3}, "seed"),
])
def test_invalid_parameter_names_its_key(overrides, key):
    with pytest.raises(ValueError, match=f"'{key}'"):
        mill(**overrides)


def test_speed_given_twice_or_not_at_all_is_an_error():
    config = dict(MILLS["ag_mill"], speed_fraction_of_critical=0.5)
    with pytest.raises(ValueError, match="exactly one of 'speed_rpm' and 'speed_fraction_of_critical'"):
        MillParameters.from_config("ag_mill", config)
    config = {k: v for k, v in MILLS["ag_mill"].items() if k != "speed_rpm"}
    with pytest.raises(ValueError, match="exactly one"):
        MillParameters.from_config("ag_mill", config)


def test_unknown_and_missing_keys_are_named():
    with pytest.raises(ValueError, match="unknown parameter.*'speed_rmp'"):
        MillParameters.from_config("ag_mill", dict(MILLS["ag_mill"], speed_rmp=3))
    config = {k: v for k, v in MILLS["ag_mill"].items() if k != "restitution"}
    with pytest.raises(ValueError, match="missing parameter.*'restitution'"):
        MillParameters.from_config("ag_mill", config)


def test_speed_at_or_above_critical_is_refused_with_the_critical_speed():
    critical = 42.3 / math.sqrt(6.0)
    with pytest.raises(ValueError, match=rf"'speed_rpm'.*critical speed N_c = 42.3/sqrt\(D\) = {critical:.4g} rpm"):
        mill(speed_rpm=20.0)
    with pytest.raises(ValueError, match="not below the critical speed"):
        mill(speed_fraction_of_critical=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        params = mill()  # 13.5 rpm is 78 % of critical: accepted, no warning
    assert params.speed_rpm / params.critical_speed_rpm == pytest.approx(0.78, abs=0.01)


def test_speed_as_fraction_of_critical_and_critical_speed_formula():
    assert critical_speed_rpm(6.0) == pytest.approx(42.3 / math.sqrt(6.0), rel=2e-3)
    params = mill(speed_fraction_of_critical=0.5)
    assert params.speed_rpm == pytest.approx(0.5 * critical_speed_rpm(6.0))
    assert params.omega_rad_s == pytest.approx(params.speed_rpm * 2 * math.pi / 60)


def test_rock_count_fills_the_requested_volume_fraction():
    params = mill()
    bulk_volume = params.particle_count * params.mean_rock_volume_m3 / params.bulk_solid_fraction
    mill_volume = math.pi * params.radius_m ** 2 * params.slab_thickness_m
    assert bulk_volume / mill_volume == pytest.approx(params.fill_fraction, abs=params.mean_rock_volume_m3
                                                      / params.bulk_solid_fraction / mill_volume)
    assert params.class_diameters_m[0] == pytest.approx(params.rock_diameter_min_m)
    assert params.class_diameters_m[-1] == pytest.approx(params.rock_diameter_max_m)


def test_time_step_is_the_stated_fraction_of_rayleigh_and_divides_a_revolution():
    params = mill()
    assert params.timestep_s <= params.rayleigh_fraction * params.rayleigh_time_s
    assert params.timestep_s > 0.9 * params.rayleigh_fraction * params.rayleigh_time_s
    assert params.steps_per_revolution * params.timestep_s == pytest.approx(params.revolution_period_s)
    assert params.runup_steps % params.steps_between_frames == 0


def test_hash_depends_only_on_dem_parameters():
    assert run_folder_name(mill()) == run_folder_name(mill())
    assert run_folder_name(mill()) != run_folder_name(mill(speed_rpm=12.0))
    assert run_folder_name(mill()).startswith("ag_mill-")


# ---- geometry ---------------------------------------------------------------------------
def test_shell_polygon_area_and_lifter_profile():
    params = mill()
    polygon = shell_polygon(params)
    radius = np.hypot(polygon[:, 0], polygon[:, 1])
    assert radius.max() == pytest.approx(params.radius_m)
    half_base = math.asin(params.lifter_width_m / params.diameter_m)
    lifter_tip = params.radius_m * math.cos(half_base) - params.lifter_height_m
    assert radius.min() == pytest.approx(math.hypot(lifter_tip, params.lifter_top_width_m / 2))
    # Circle minus the lifter trapezoids minus the thin segments under their chords.
    trapezoid = 0.5 * (params.lifter_width_m + params.lifter_top_width_m) * params.lifter_height_m
    segment = params.radius_m ** 2 * (half_base - 0.5 * math.sin(2 * half_base))
    expected = math.pi * params.radius_m ** 2 - params.lifter_count * (trapezoid + segment)
    assert polygon_area(polygon) == pytest.approx(expected, rel=2e-3)  # polygonal arcs: < 0.2 %


def test_shell_without_lifters_is_a_circle():
    params = mill(lifter_count=0)
    polygon = shell_polygon(params)
    assert polygon_area(polygon) == pytest.approx(math.pi * params.radius_m ** 2, rel=1e-3)


def test_stl_is_the_extruded_shell_with_normals_towards_the_axis(tmp_path):
    params = mill("test_mill")
    folder = prepare_run_folder(params, tmp_path / "run")
    text = (folder / "shell.stl").read_text().split()
    vertices = np.array([text[i + 1:i + 4] for i, word in enumerate(text) if word == "vertex"], float)
    normals = np.array([text[i + 2:i + 5] for i, word in enumerate(text) if word == "facet"], float)
    triangles = vertices.reshape(-1, 3, 3)
    assert len(triangles) == 2 * len(shell_polygon(params))
    assert vertices[:, 2].min() == 0.0 and vertices[:, 2].max() == pytest.approx(params.slab_thickness_m)
    centroid = triangles.mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", normals[:, :2], centroid[:, :2]) < 0)
    assert np.allclose(extrude_triangles(shell_polygon(params), params.slab_thickness_m), triangles,
                       atol=1e-8)


def test_rendered_input_shows_every_derived_number(tmp_path):
    params = mill("test_mill")
    text = render_input(params)
    assert "@{" not in text
    for value in (params.particle_count, params.runup_steps, params.sampling_steps,
                  f"{params.timestep_s:.9g}", f"{params.revolution_period_s:.9g}",
                  params.youngs_modulus_pa, params.sliding_friction, params.rolling_friction):
        assert str(value) in text
    assert text.count("particletemplate/sphere") == params.size_classes
    record = json.loads((prepare_run_folder(params, tmp_path / "r") / "run.json").read_text())
    assert MillParameters(**record["mill"]) == params


# ---- real LIGGGHTS ----------------------------------------------------------------------
needs_liggghts = pytest.mark.skipif(not HAVE_LIGGGHTS, reason="liggghts/mpirun not installed (make liggghts)")


@pytest.fixture(scope="module")
def test_mill_run(test_mill_dem):
    """The test mill of config.yaml: run-up (settling), then half a revolution sampled, serial
    (tests/conftest.py, shared with test_coarse_grain_liggghts)."""
    params, folder, summary = test_mill_dem
    assert params == mill("test_mill")
    return params, folder, summary


@needs_liggghts
@pytest.mark.liggghts
def test_charge_at_the_shell_rotates_with_the_shell(test_mill_run):
    params, folder, summary = test_mill_run
    assert summary["settled_before_sampling"]
    assert summary["settle_revolution"] <= params.runup_revolutions
    assert summary["sampling_revolutions"] == pytest.approx(0.5)
    angular_velocity, frames = [], 0
    for frame in read_frames(folder / DUMP_RELATIVE):
        c = frame.columns
        assert frame.n_atoms == params.particle_count  # no atoms lost
        r2 = c["x"] ** 2 + c["y"] ** 2
        near_shell = (np.sqrt(r2) > 0.9 * params.radius_m) & (c["y"] < 0)
        angular_velocity.append(((c["x"] * c["vy"] - c["y"] * c["vx"]) / r2)[near_shell])
        frames += 1
    assert frames == params.frames(0.5) + 1
    mean = np.concatenate(angular_velocity).mean()
    assert mean == pytest.approx(params.omega_rad_s, rel=0.2)


@needs_liggghts
@pytest.mark.liggghts
def test_summary_records_geometry_mass_and_timing(test_mill_run):
    params, folder, summary = test_mill_run
    on_disk = json.loads((folder / "dem_summary.json").read_text())
    assert on_disk["particle_count"] == params.particle_count
    assert on_disk["omega_rad_s"] == pytest.approx(params.omega_rad_s) and on_disk["omega_rad_s"] > 0
    rock_mass = params.rho_m_kg_m3 * params.mean_rock_volume_m3 * params.particle_count
    assert on_disk["total_particle_mass_kg"] == pytest.approx(rock_mass, rel=0.15)
    assert params.rock_diameter_min_m <= on_disk["mean_particle_diameter_m"] <= params.rock_diameter_max_m
    assert on_disk["sampling_end_s"] - on_disk["sampling_start_s"] == pytest.approx(
        0.5 * params.revolution_period_s)
    for name in ("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius", "mass",
                 *(f"c_stress[{k}]" for k in range(1, 7))):
        assert name in on_disk["dump_columns"]
    assert on_disk["particle_steps_per_s"] > 0 and on_disk["wall_time_s"] > 0


@needs_liggghts
@pytest.mark.liggghts
def test_shell_torque_every_frame_gives_the_net_power(test_mill_run):
    """LIGGGHTS' torque of the rocks on shell and lifters (fix mesh/surface/stress) is written
    once a frame; the drive's power −τ ω is positive and, in the settled cascade, the weight
    of the charge at its centre-of-mass offset (Hogg–Fuerstenau) carries the same torque."""
    params, folder, summary = test_mill_run
    thermo, _ = parse_log(folder / LOG_NAME)
    steps = thermo.column("step")
    assert np.all(np.diff(steps) == params.steps_between_frames)  # one line a frame
    torque = np.loadtxt(folder / "torque.txt")
    assert np.array_equal(torque[:, 0], steps[steps > 0][: len(torque)])  # torque.txt: the same frames
    power = summary["power"]
    sampled = steps > params.runup_steps
    assert power["torque_frames"] == sampled.sum() == params.frames(params.sampling_revolutions)
    expected = -thermo.column("torque_z")[sampled].mean() * params.omega_rad_s / params.slab_thickness_m / 1e3
    assert power["net_power_kw_per_m"] == pytest.approx(expected) and expected > 0
    assert power["net_power_kw_mill"] == pytest.approx(expected * params.length_m)
    # the charge's net power per mass, which the t10 law's strikes share (kW/t = W/kg)
    from hetmill.model.config import MillConfig
    from liggghts_inputs.runner import SUMMARY_NAME, charge_power_per_mass_w_kg

    per_mass = charge_power_per_mass_w_kg(folder / SUMMARY_NAME)
    assert per_mass == pytest.approx(expected / summary["charge_mass_t_per_m"]) and per_mass > 0
    law = MillConfig(crushing_law={"model": "t10"}).with_dem_power(per_mass).crushing_parameters
    assert law.power_per_mass == per_mass
    given = MillConfig(crushing_law={"model": "t10", "power_per_mass": 3.0}).with_dem_power(per_mass)
    assert given.crushing_parameters.power_per_mass == 3.0  # a value in the config wins
    comparison = power["comparison"]
    assert comparison["dem_over_torque_arm"] == pytest.approx(1.0, abs=0.1)
    assert 0.5 < comparison["dem_over_morrell_c"] < 2.0


def test_morrell_c_model_and_torque_arm_in_known_limits():
    from liggghts_inputs.power import morrell_c_net_power_kw, torque_arm_power_w

    # power per metre grows as D^2.5 at the same filling, speed fraction and density
    small, large = (morrell_c_net_power_kw(d, 1.0, 0.3, 0.75, 1.5) for d in (3.0, 6.0))
    assert large / small == pytest.approx(2 ** 2.5, rel=1e-9)
    assert morrell_c_net_power_kw(6.0, 2.0, 0.3, 0.75, 1.5) == pytest.approx(2 * large)  # and as L
    assert 100 < large < 300  # kW/m for a 6 m mill at 30 % filling, 75 % critical (AG range)
    # net = k × charge-motion power, k = 1.26 (Morrell's calibration on industrial mills)
    from liggghts_inputs.power import morrell_c_charge_power_kw
    assert large == pytest.approx(1.26 * morrell_c_charge_power_kw(6.0, 1.0, 0.3, 0.75, 1.5))
    assert torque_arm_power_w(1000.0, -0.5, 2.0) == pytest.approx(1000 * 9.81 * 0.5 * 2.0)


@needs_liggghts
@pytest.mark.liggghts
def test_contact_virial_is_carried_by_the_rocks_in_contact(test_mill_run):
    params, folder, _ = test_mill_run
    frame = next(read_frames(folder / DUMP_RELATIVE))
    c = frame.columns
    position = np.stack([c["x"], c["y"], c["z"]], axis=1)
    separation = position[:, None, :] - position[None, :, :]
    separation[..., 2] -= params.slab_thickness_m * np.round(separation[..., 2] / params.slab_thickness_m)
    distance = np.linalg.norm(separation, axis=2)
    np.fill_diagonal(distance, np.inf)
    touching = (distance < c["radius"][:, None] + c["radius"][None, :]).any(axis=1)
    trace = c["c_stress[1]"] + c["c_stress[2]"] + c["c_stress[3]"]
    # Rock-rock contacts only (wall forces are not in the pair virial); dumped positions are
    # rounded, so allow a grazing contact or two to disagree.
    assert np.count_nonzero(touching != (trace != 0)) <= 2
    assert touching.sum() > 10
    assert trace.sum() < 0  # LAMMPS sign: compression is negative


@needs_liggghts
@pytest.mark.liggghts
def test_snapshot_png(test_mill_run, tmp_path):
    _, folder, _ = test_mill_run
    png = draw_snapshot(folder, tmp_path / "snapshot.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@needs_liggghts
@pytest.mark.liggghts
def test_dump_that_stops_early_is_caught(test_mill_run, tmp_path):
    params, folder, _ = test_mill_run
    copy = Path(shutil.copytree(folder, tmp_path / "copy"))
    dump = copy / DUMP_RELATIVE
    lines = dump.read_text().splitlines(keepends=True)
    frame_length = params.particle_count + 9
    dump.write_text("".join(lines[:-frame_length]))  # drop the last frame
    thermo, errors = parse_log(copy / LOG_NAME)
    with pytest.raises(LiggghtsError, match=r"dump stopped early \(log .*log.liggghts\)"):
        check_run(copy, params, 0, thermo, errors)


@needs_liggghts
@pytest.mark.liggghts
def test_lost_atoms_are_reported_with_the_log(tmp_path):
    params = dataclasses.replace(mill("test_mill"), runup_revolutions=0.3, sampling_revolutions=0.1)
    folder = prepare_run_folder(params, tmp_path / "leaky")
    # A shell too small to hold the charge: the rocks fall out of the box.
    small = dataclasses.replace(params, diameter_m=0.1, lifter_count=0, rock_diameter_max_m=0.02,
                                rock_diameter_min_m=0.02, size_classes=1, fill_fraction=0.05)
    from liggghts_inputs.geometry import write_shell_stl
    write_shell_stl(folder / "shell.stl", small)
    with pytest.raises(LiggghtsError, match=r"Lost atoms.*\(log .*leaky/log.liggghts\)"):
        run_liggghts(folder, params, threads=1, show_progress=False)


@needs_liggghts
@pytest.mark.liggghts
def test_liggghts_error_and_missing_binary_name_the_log(tmp_path):
    params = dataclasses.replace(mill("test_mill"), runup_revolutions=0.1, sampling_revolutions=0.1)
    folder = prepare_run_folder(params, tmp_path / "broken")
    (folder / "shell.stl").unlink()
    with pytest.raises(LiggghtsError, match=r"LIGGGHTS failed \(exit code [1-9]\d*\): ERROR.*broken/log.liggghts"):
        run_liggghts(folder, params, threads=1, show_progress=False)
    with pytest.raises(LiggghtsError, match=r"'no-such-liggghts' not found on PATH.*broken/log.liggghts"):
        run_liggghts(folder, params, threads=1, binary="no-such-liggghts")


@needs_liggghts
@pytest.mark.liggghts
def test_two_mpi_processes_give_a_complete_run(tmp_path):
    params = dataclasses.replace(mill("test_mill"), runup_revolutions=0.3, sampling_revolutions=0.1,
                                 settle_ke_tolerance=10.0, settle_com_tolerance=10.0)
    folder = prepare_run_folder(params, tmp_path / "mpi")
    summary = run_liggghts(folder, params, threads=2, show_progress=False)
    assert re.search(r"(2 by 1|1 by 2) by 1 MPI processor grid", (folder / LOG_NAME).read_text())
    assert summary["particle_count"] == params.particle_count


def test_config_schema_accepts_the_scenes_and_rejects_a_bad_mill():
    import jsonschema
    schema = yaml.safe_load((REPO / "workflow" / "schemas" / "config.schema.yaml").read_text())
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    jsonschema.validate(config, schema)
    config["mills"]["ag_mill"]["fill_fraction"] = 1.2
    with pytest.raises(jsonschema.ValidationError, match="fill_fraction|1.2"):
        jsonschema.validate(config, schema)
    config["mills"]["ag_mill"]["fill_fraction"] = 0.3
    config["mills"]["ag_mill"]["speed_fraction_of_critical"] = 0.5  # two speeds
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(config, schema)


def synthetic_thermo(params: MillParameters, ke_of_revolution):
    """A Thermo (liggghts_inputs.runner) of a run whose kinetic energy follows ke_of_revolution."""
    from liggghts_inputs.runner import THERMO_COLUMNS, Thermo
    steps = np.arange(0, params.runup_steps + params.sampling_steps + 1, params.steps_between_frames)
    revolution = steps / params.steps_per_revolution
    rows = np.zeros((len(steps), len(THERMO_COLUMNS)))
    rows[:, 0] = steps
    rows[:, 1] = params.particle_count
    rows[:, 2] = ke_of_revolution(revolution)
    rows[:, 4] = 0.3 * params.radius_m
    rows[:, 5] = -0.3 * params.radius_m
    return Thermo(rows, loop_time_s=1.0)


def test_settle_revolution_is_where_the_kinetic_energy_stops_changing():
    from liggghts_inputs.runner import settle_analysis
    params = mill()  # run-up 3 revolutions
    ripple = lambda rev: 0.02 * np.sin(2 * np.pi * 24 * rev)  # lifters passing  # noqa: E731
    ramp = settle_analysis(synthetic_thermo(params, lambda rev: np.minimum(rev, 1.25) + ripple(rev)), params)
    assert ramp["settled"] and ramp["settle_revolution"] == pytest.approx(1.0, abs=0.25)
    # Still climbing during the window: the blocks before sampling fall out of its band.
    late = settle_analysis(synthetic_thermo(params, lambda rev: np.minimum(rev, 4.5) + ripple(rev)),
                           params)
    assert not late["settled"] and late["settle_revolution"] > params.runup_revolutions
    # A jump inside the window: the two halves of the window disagree.
    jump = settle_analysis(synthetic_thermo(params, lambda rev: 1 + (rev > 3.5) + ripple(rev)), params)
    assert not jump["settled"] and not jump["sampling_window_steady"]
    drifting = settle_analysis(synthetic_thermo(params, lambda rev: 1 + 0.5 * rev), params)
    assert not drifting["settled"] and not drifting["sampling_window_steady"]


def test_snakemake_path_and_config_path_make_the_same_run_folder(tmp_path, capsys):
    """dem.smk writes the mill's params file (dem_params); the hash must match the one the DAG computed."""
    from liggghts_inputs.__main__ import main
    from liggghts_inputs.prepare import dem_params
    assert main(["folder", "--mill", "ag_mill", "--config", str(REPO / "config" / "config.yaml")]) == 0
    from_config = capsys.readouterr().out.strip()
    params = tmp_path / "params.json"
    params.write_text(json.dumps(dem_params(mill())))
    assert main(["folder", "--params", str(params)]) == 0
    assert capsys.readouterr().out.strip() == from_config == run_folder_name(mill())
    bad = dem_params(mill())
    bad["mill"]["fill_fraction"] = 1.0
    params.write_text(json.dumps(bad))
    assert main(["prepare", "--params", str(params), str(tmp_path / "bad")]) == 1
    assert "'fill_fraction'" in capsys.readouterr().err
