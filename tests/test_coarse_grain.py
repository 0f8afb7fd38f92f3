"""Coarse-graining on synthetic particles whose fields are known exactly."""
from __future__ import annotations

import gzip
import json

import numba
import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from coarse_grain import CoarseGrainParams, MillSlab, coarse_grain
from coarse_grain.cli import main
from coarse_grain.fields import charge_mask
from coarse_grain.kernel import Accumulator, Grid
from hetmill.common import stage_file
from hetmill.common.dump import STRESS_COLUMNS, Frame, iter_frames, write_dump
from hetmill.common.fields import CONTRACT_KEYS, UNITS, load_fields, save_fields
from hetmill.common.fields_vtk import read_vti

RADIUS = 0.5  # m, mill radius
DIAMETER = 0.02  # m, particle diameter = lattice spacing (simple cubic packing)
LAYERS = 2  # particle layers along z
SLAB = LAYERS * DIAMETER
RHO_M = 2500.0
SLAB_INFO = MillSlab(mill_radius=RADIUS, slab_thickness=SLAB, omega=1.0, rho_m=RHO_M)


def lattice_frame(rng, velocity, timestep, fill_radius=RADIUS - 0.5 * DIAMETER, noise_std=0.0,
                  stress=None, particle_diameter=DIAMETER):
    """A simple cubic packing (spacing DIAMETER, random offset) inside a disc, with
    velocities velocity(x, y) + optional Gaussian noise of std noise_std per component."""
    n_side = int(np.ceil(2 * RADIUS / DIAMETER)) + 2
    offset = rng.uniform(0, DIAMETER, size=2)
    ticks = (np.arange(n_side) - n_side / 2) * DIAMETER
    gx, gy, gz = np.meshgrid(ticks + offset[0], ticks + offset[1],
                             (np.arange(LAYERS) + 0.5) * DIAMETER, indexing="ij")
    x, y, z = gx.ravel(), gy.ravel(), gz.ravel()
    inside = np.hypot(x, y) < fill_radius
    x, y, z = x[inside], y[inside], z[inside]
    n = x.size
    vx, vy = velocity(x, y)
    vx = vx + noise_std * rng.standard_normal(n)
    vy = vy + noise_std * rng.standard_normal(n)
    r = np.full(n, 0.5 * particle_diameter)
    mass = RHO_M * 4 / 3 * np.pi * r ** 3
    columns = {"id": np.arange(1, n + 1.0), "type": np.ones(n), "x": x, "y": y, "z": z,
               "vx": vx, "vy": vy, "vz": np.zeros(n), "radius": r, "mass": mass}
    for k, name in enumerate(STRESS_COLUMNS):
        columns[name] = np.zeros(n) if stress is None else np.full(n, stress[k])
    box = np.array([[-RADIUS, RADIUS], [-RADIUS, RADIUS], [0, SLAB]])
    return Frame(timestep=timestep, box=box, columns=columns, source="synthetic")


def frames(velocity, n_frames=12, seed=1, **kwargs):
    rng = np.random.default_rng(seed)
    return [lattice_frame(rng, velocity, 1000 * (k + 1), **kwargs) for k in range(n_frames)]


def rigid_rotation(omega):
    return lambda x, y: (-omega * y, omega * x)


def interior(fields, margin_widths=4.0, inner=0.0):
    xx, yy = np.meshgrid(fields.x, fields.y)
    r = np.hypot(xx, yy)
    return (r < RADIUS - margin_widths * fields.kernel_width) & (r >= inner)


PARAMS = CoarseGrainParams(kernel_width_diameters=1.5, grid_spacing_m=0.01)


def test_rigid_rotation_recovers_velocity_and_zero_shear():
    omega = 2.0
    # rock centres right up to the shell: the worst case for the interpolation of the mean
    # field at a wall particle (small rocks against the shell, grid spacing ~ their radius)
    f = coarse_grain(frames(rigid_rotation(omega), fill_radius=RADIUS), SLAB_INFO, PARAMS)
    xx, yy = np.meshgrid(f.x, f.y)
    core = interior(f, inner=0.1)
    speed_error = np.hypot(f.velocity_x + omega * yy, f.velocity_y - omega * xx) / (omega * np.hypot(xx, yy))
    assert speed_error[core].max() < 0.01
    # shear rate small against the velocity scale omega: a rigid body does not shear
    assert np.percentile(f.shear_rate[interior(f)], 99) < 0.01 * omega
    # the fluctuating velocity of a rigid rotation is only the sub-kernel variation, also
    # against the shell, where the mean field is interpolated over occupied cells only
    assert f.fluctuating_velocity[core].max() < 0.01 * omega * RADIUS
    assert f.fluctuating_velocity[f.mask].max() < 0.03 * omega * RADIUS


def test_uniform_shear_recovers_imposed_rate():
    rate = 3.0
    f = coarse_grain(frames(lambda x, y: (rate * y, 0 * x)), SLAB_INFO, PARAMS)
    core = interior(f)
    assert np.abs(f.shear_rate[core] / rate - 1).max() < 0.01
    assert np.abs(f.velocity_x[core] - rate * np.meshgrid(f.x, f.y)[1][core]).max() < 0.01 * rate * RADIUS


def test_velocity_noise_recovered_as_fluctuating_velocity():
    std = 0.3  # m/s per in-plane component, so v'^2 = (std^2 + std^2) / 2 = std^2
    omega = 1.0
    f = coarse_grain(frames(rigid_rotation(omega), n_frames=30, noise_std=std), SLAB_INFO, PARAMS)
    core = interior(f)
    ratio = f.fluctuating_velocity[core] ** 2 / std ** 2
    assert abs(ratio.mean() - 1) < 0.05
    assert np.abs(ratio - 1).max() < 0.15
    # p_k = rho_b v'^2 by definition
    np.testing.assert_allclose(f.kinetic_pressure, f.rho_b * f.fluctuating_velocity ** 2,
                               rtol=1e-10, atol=1e-12)
    # the mean field is still the rotation: the noise averages out over ~1700
    # particle samples per kernel (56 per frame x 30 frames), rms error ~ std / 40
    xx, yy = np.meshgrid(f.x, f.y)
    assert np.sqrt(np.mean((f.velocity_y[core] - omega * xx[core]) ** 2)) < 0.05 * std


def test_uniform_packing_recovers_solid_fraction_and_density():
    f = coarse_grain(frames(rigid_rotation(0.0), n_frames=8), SLAB_INFO, PARAMS)
    core = interior(f)
    expected = np.pi / 6  # spheres of diameter a on a simple cubic lattice of spacing a
    assert np.abs(f.solid_fraction[core] / expected - 1).max() < 0.01
    np.testing.assert_allclose(f.rho_b, RHO_M * f.solid_fraction, rtol=1e-12)
    # mask: the packed disc, nothing well outside it
    xx, yy = np.meshgrid(f.x, f.y)
    r = np.hypot(xx, yy)
    assert f.mask[core].all()
    assert not f.mask[r > RADIUS].any()


def test_charge_mask_is_one_piece_without_holes():
    nu = np.zeros((40, 40))
    nu[5:30, 5:30] = 0.5  # the charge ...
    nu[12:16, 12:16] = 0.001  # ... with a sparse core (a flight) inside it
    nu[35:38, 35:38] = 0.5  # and a speck elsewhere
    mask = charge_mask(nu, 0.01)
    assert mask[5:30, 5:30].all()
    assert mask.sum() == 25 * 25


def test_kernel_integrates_to_one_and_mass_is_conserved():
    rng = np.random.default_rng(3)
    grid = Grid.covering(0.3, 0.004)
    width = 0.006
    n = 2000
    x, y = rng.uniform(-0.2, 0.2, size=(2, n))
    mass = rng.uniform(0.5, 2.0, size=n)
    acc = Accumulator(grid, width, n_weights=2)
    acc.add(x, y, np.column_stack([np.ones(n), mass]))
    total = acc.total()
    # each particle's kernel integrates to one on the grid ...
    assert total[0].sum() * grid.cell_area == pytest.approx(n, rel=1e-12)
    # ... so the grid integral of the density is the mass, whatever the width/spacing
    assert total[1].sum() * grid.cell_area == pytest.approx(mass.sum(), rel=1e-12)
    # and the kernel is centred: the first moment is the particle position
    acc1 = Accumulator(grid, width, n_weights=1)
    acc1.add(x[:1], y[:1], np.ones((1, 1)))
    phi = acc1.total()[0]
    xx, yy = np.meshgrid(grid.x, grid.y)
    assert (phi * xx).sum() * grid.cell_area == pytest.approx(x[0], abs=1e-3 * width)
    # the second moment is the Gaussian variance W^2 (truncation at 3W removes ~1 %)
    var = (phi * ((xx - x[0]) ** 2)).sum() * grid.cell_area
    assert var == pytest.approx(width ** 2, rel=0.05)
    # cut off at 3 W
    assert phi[np.hypot(xx - x[0], yy - y[0]) > 3 * width + 1e-12].max() == 0.0


@settings(max_examples=25, deadline=None)
@given(width_cells=st.floats(1.0, 6.0), n=st.integers(1, 300), seed=st.integers(0, 10_000),
       radius=st.floats(0.1, 0.29))
def test_mass_is_conserved_for_any_width_spacing_and_shell(width_cells, n, seed, radius):
    rng = np.random.default_rng(seed)
    grid = Grid.covering(0.3, 0.01)
    r = radius * np.sqrt(rng.uniform(size=n))
    theta = rng.uniform(0, 2 * np.pi, size=n)
    mass = rng.uniform(0.1, 1.0, size=n)
    acc = Accumulator(grid, width_cells * grid.h, n_weights=1, domain=grid.disc(radius))
    acc.add(r * np.cos(theta), r * np.sin(theta), mass[:, None])
    assert acc.outside == 0
    assert acc.total()[0].sum() * grid.cell_area == pytest.approx(mass.sum(), rel=1e-12)


def test_particles_at_the_shell_keep_their_mass_inside():
    grid = Grid.covering(0.3, 0.004)
    inside = grid.disc(0.25)
    acc = Accumulator(grid, 0.006, n_weights=1, domain=inside)
    acc.add(np.array([0.248, 0.0]), np.array([0.0, -0.249]), np.array([[1.0], [2.0]]))
    phi = acc.total()[0]
    assert phi.sum() * grid.cell_area == pytest.approx(3.0, rel=1e-12)
    assert phi[~inside].max() == 0.0 and phi[inside].max() > 0


def test_result_does_not_depend_on_the_thread_count():
    frame_list = frames(rigid_rotation(1.0), n_frames=2, noise_std=0.1)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = coarse_grain(frame_list, SLAB_INFO, PARAMS)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        many = coarse_grain(frame_list, SLAB_INFO, PARAMS)
    finally:
        numba.set_num_threads(before)
    for name in one.names("grid"):
        np.testing.assert_array_equal(getattr(one, name), getattr(many, name))


def test_charge_mass_and_density_integral_agree():
    f = coarse_grain(frames(rigid_rotation(1.0), n_frames=4), SLAB_INFO, PARAMS)
    integral = f.rho_b.sum() * f.grid_spacing ** 2 * f.slab_thickness
    assert integral == pytest.approx(f.charge_mass, rel=1e-10)


def test_contact_stress_sign_and_units():
    """stress/atom S is -pressure*volume: a uniform S_xx = S_yy = -s per atom gives p_c = s n / V."""
    s_per_atom = 1e-3  # Pa m^3
    stress = (-s_per_atom, -s_per_atom, -s_per_atom, 0, 0, 0)
    f = coarse_grain(frames(rigid_rotation(0.0), n_frames=4, stress=stress), SLAB_INFO, PARAMS)
    core = interior(f)
    number_density = 1 / DIAMETER ** 3
    np.testing.assert_allclose(f.contact_pressure[core], s_per_atom * number_density, rtol=0.01)
    assert (f.pressure[core] >= f.contact_pressure[core]).all()


def test_kinetic_term_in_stress_atom_is_removed():
    """With `stress_includes_kinetic`, S = -(m v v + W): W must come out unchanged."""
    omega = 3.0
    base = frames(rigid_rotation(omega), n_frames=3)
    with_ke = frames(rigid_rotation(omega), n_frames=3)
    for frame in with_ke:
        c = frame.columns
        c["c_stress[1]"] = -c["mass"] * c["vx"] ** 2
        c["c_stress[2]"] = -c["mass"] * c["vy"] ** 2
        c["c_stress[4]"] = -c["mass"] * c["vx"] * c["vy"]
    plain = coarse_grain(base, SLAB_INFO, PARAMS)
    corrected = coarse_grain(with_ke, SLAB_INFO, CoarseGrainParams(
        kernel_width_diameters=1.5, grid_spacing_m=0.01, stress_includes_kinetic=True))
    np.testing.assert_allclose(corrected.contact_pressure, plain.contact_pressure, atol=1e-9)


def test_fields_file_round_trip(tmp_path):
    f = coarse_grain(frames(rigid_rotation(1.0), n_frames=2), SLAB_INFO, PARAMS)
    path = save_fields(f, tmp_path / "fields.npz")
    g = load_fields(path)
    with np.load(path) as data:
        assert set(CONTRACT_KEYS) <= set(data.files)
    ny, nx = len(g.y), len(g.x)
    for name in g.names("grid"):
        assert getattr(g, name).shape == (ny, nx)
        np.testing.assert_array_equal(getattr(g, name), getattr(f, name))
    assert g.mask.dtype == bool
    assert g.charge_mass == f.charge_mass and g.omega == 1.0
    stage_file.write_npz(tmp_path / "broken.npz", {"x": g.x, "y": g.y}, "fields", "")
    with pytest.raises(ValueError, match="broken.npz: fields file lacks array"):
        load_fields(tmp_path / "broken.npz")


# ---------------------------------------------------------------- dump reader

def write_frames(path, frame_list, **kwargs):
    for k, frame in enumerate(frame_list):
        write_dump(path, frame.timestep, frame.box, frame.columns, append=k > 0)


@pytest.mark.parametrize("name", ["particles.dump", "particles.dump.gz"])
def test_dump_round_trip_multi_frame(tmp_path, name):
    frame_list = frames(rigid_rotation(1.0), n_frames=3)
    path = tmp_path / name
    write_frames(path, frame_list)
    read = list(iter_frames(path, columns=["x", "vy", "c_stress[4]"]))
    assert [r.timestep for r in read] == [f.timestep for f in frame_list]
    for original, copy in zip(frame_list, read):
        assert set(copy.columns) == {"x", "vy", "c_stress[4]"}
        np.testing.assert_allclose(copy["x"], original["x"], rtol=1e-9)
        np.testing.assert_allclose(copy["vy"], original["vy"], rtol=1e-9, atol=1e-12)
    window = list(iter_frames(path, timestep_range=(2000, None)))
    assert [r.timestep for r in window] == [2000, 3000]


def test_dump_per_frame_files_glob_in_timestep_order(tmp_path):
    frame_list = frames(rigid_rotation(1.0), n_frames=3)
    for frame in frame_list:  # dump200 must come before dump1000: natural order
        write_dump(tmp_path / f"dump{frame.timestep // 10}.liggghts", frame.timestep, frame.box,
                   frame.columns)
    read = list(iter_frames(str(tmp_path / "dump*.liggghts"), columns=["mass"]))
    assert [r.timestep for r in read] == [1000, 2000, 3000]


def test_dump_file_coarse_grains_like_the_frames(tmp_path):
    frame_list = frames(rigid_rotation(1.0), n_frames=2)
    path = tmp_path / "particles.dump"
    write_frames(path, frame_list)
    from_file = coarse_grain(iter_frames(path), SLAB_INFO, PARAMS)
    direct = coarse_grain(frame_list, SLAB_INFO, PARAMS)
    np.testing.assert_allclose(from_file.rho_b, direct.rho_b, rtol=1e-8)


def dump_lines(tmp_path):
    frame_list = frames(rigid_rotation(1.0), n_frames=2)
    path = tmp_path / "good.dump"
    write_frames(path, frame_list)
    return path.read_text().splitlines(keepends=True)


def test_truncated_dump_names_file_and_line(tmp_path):
    lines = dump_lines(tmp_path)
    path = tmp_path / "cut.dump"
    path.write_text("".join(lines[:-10]))
    with pytest.raises(ValueError, match=rf"cut\.dump:{len(lines) - 9}: truncated dump"):
        list(iter_frames(path))
    # cut in the middle of the last line
    path.write_text("".join(lines)[:-15])
    with pytest.raises(ValueError, match=rf"cut\.dump:{len(lines)}: atom line has"):
        list(iter_frames(path))
    # cut inside a header
    n_first = int(lines[3])
    path.write_text("".join(lines[:9 + n_first + 3]))
    with pytest.raises(ValueError, match=rf"cut\.dump:{9 + n_first + 4}: file ended"):
        list(iter_frames(path))


def test_truncated_gzip_dump_names_file(tmp_path):
    data = gzip.compress("".join(dump_lines(tmp_path)).encode())
    path = tmp_path / "cut.dump.gz"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"cut\.dump\.gz:\d+: "):
        list(iter_frames(path))


@pytest.mark.parametrize("bad, message", [("1 2 x 4", "not numeric"), ("nan", "non-finite")])
def test_malformed_atom_line_names_file_and_line(tmp_path, bad, message):
    lines = dump_lines(tmp_path)
    target = 20  # 0-based: an atom line of the first frame
    tokens = lines[target].split()
    if bad == "nan":
        tokens[3] = "nan"
    else:
        tokens[:4] = bad.split()
    lines[target] = " ".join(tokens) + "\n"
    path = tmp_path / "bad.dump"
    path.write_text("".join(lines))
    with pytest.raises(ValueError, match=rf"bad\.dump:{target + 1}: .*{message}"):
        list(iter_frames(path))


@pytest.mark.parametrize("column, value", [("radius", "-0.01"), ("mass", "0")])
def test_a_non_positive_radius_or_mass_names_file_line_and_atom(tmp_path, column, value):
    lines = dump_lines(tmp_path)
    names = lines[8].split()[2:]
    target = 9 + 4  # 0-based: atom 4 of the first frame
    tokens = lines[target].split()
    tokens[names.index(column)] = value
    lines[target] = " ".join(tokens) + "\n"
    path = tmp_path / "bad.dump"
    path.write_text("".join(lines))
    with pytest.raises(ValueError, match=rf"bad\.dump:{target + 1}: atom 4 of timestep 1000 has {column} {value}"):
        list(iter_frames(path))
    assert len(list(iter_frames(path, columns=["x"]))) == 2  # a column not read is not checked


def test_a_frame_without_atoms_is_refused_unless_outside_the_window(tmp_path):
    path = tmp_path / "holey.dump"
    frame = frames(rigid_rotation(1.0), n_frames=1)[0]
    write_dump(path, 500, frame.box, {name: values[:0] for name, values in frame.columns.items()})
    write_dump(path, 1000, frame.box, frame.columns, append=True)
    with pytest.raises(ValueError, match=r"holey\.dump:\d+: frame of timestep 500 has no atoms"):
        list(iter_frames(path))
    assert [f.timestep for f in iter_frames(path, timestep_range=(1000, None))] == [1000]


def test_malformed_header_and_missing_column(tmp_path):
    lines = dump_lines(tmp_path)
    path = tmp_path / "bad.dump"
    path.write_text("".join(lines[:1] + ["abc\n"] + lines[2:]))
    with pytest.raises(ValueError, match=r"bad\.dump:2: timestep is not an integer"):
        list(iter_frames(path))
    path.write_text("".join(lines))
    with pytest.raises(ValueError, match=r"bad\.dump:9: dump has no column\(s\) \['c_stress\[7\]'\]"):
        list(iter_frames(path, columns=["x", "c_stress[7]"]))


# ---------------------------------------------------------------- outputs and CLI

def write_summary(path, **overrides):
    summary = {"radius_m": RADIUS, "slab_thickness_m": SLAB, "omega_rad_s": 2.0, "rho_m_kg_m3": RHO_M,
               "mean_particle_diameter_m": DIAMETER, "timestep_s": 1e-4, "sampling_start_s": 0.2,
               "sampling_end_s": 0.4, "frame_interval_s": 0.1}
    summary.update(overrides)
    return stage_file.write_json(path, {k: v for k, v in summary.items() if v is not None}, "DEM summary", "")


def test_cli_writes_fields_vti_netcdf_and_maps(tmp_path):
    path = tmp_path / "particles.dump"
    write_frames(path, frames(rigid_rotation(2.0), n_frames=5))  # timesteps 1000..5000
    summary = write_summary(tmp_path / "dem_summary.json")
    out = tmp_path / "fields"
    assert main([str(path), "--summary", str(summary), "--out", str(out),
                 "--kernel-width-diameters", "1.5", "--grid-spacing-m", "0.01"]) == 0
    record = json.loads((out / "run.json").read_text())
    # the sampling window 0.2-0.4 s at dt = 1e-4 s is timesteps 2000..4000: three frames
    assert record["n_frames"] == 3 and record["first_timestep"] == 2000
    fields_ = load_fields(out / "fields.npz")
    assert fields_.kernel_width == pytest.approx(1.5 * DIAMETER)
    for name in ["velocity", "fluctuating_velocity", "kinetic_pressure", "diffusivity",
                 "shear_rate", "pressure"]:
        assert (out / f"{name}.png").stat().st_size > 10_000
    arrays, scalars, units = read_vti(out / "fields.vti")
    for name in fields_.names("grid"):
        np.testing.assert_allclose(arrays[name], getattr(fields_, name))
        assert units[name] == UNITS[name]
    np.testing.assert_allclose(arrays["velocity"][..., 1], fields_.velocity_y)
    assert scalars["charge_mass"] == pytest.approx(fields_.charge_mass)
    assert units["kinetic_pressure"] == "Pa" and units["velocity"] == "m/s"
    netcdf = xr.open_dataset(out / "fields.nc", engine="scipy")
    np.testing.assert_array_equal(netcdf.x.values, fields_.x)
    np.testing.assert_array_equal(netcdf.y.values, fields_.y)
    assert netcdf.x.attrs["units"] == "m" and netcdf.y.attrs["units"] == "m"
    for name in fields_.names("grid"):
        assert netcdf[name].dims == ("y", "x") and netcdf[name].attrs["units"] == UNITS[name]
        np.testing.assert_array_equal(netcdf[name].values, getattr(fields_, name))
    for name in fields_.names("scalar"):
        assert float(netcdf[name]) == pytest.approx(float(getattr(fields_, name)))
        assert netcdf[name].attrs["units"] == UNITS[name]


def test_cli_takes_per_frame_files(tmp_path):
    paths = []
    for frame in frames(rigid_rotation(2.0), n_frames=4):
        paths.append(str(tmp_path / f"dump{frame.timestep}.liggghts"))
        write_dump(paths[-1], frame.timestep, frame.box, frame.columns)
    summary = write_summary(tmp_path / "dem_summary.json")
    assert main(paths[::-1] + ["--summary", str(summary), "--out", str(tmp_path / "o"), "--no-plots"]) == 0
    assert json.loads((tmp_path / "o" / "run.json").read_text())["n_frames"] == 3


def test_cli_names_a_missing_summary_key(tmp_path, capsys):
    path = tmp_path / "particles.dump"
    write_frames(path, frames(rigid_rotation(2.0), n_frames=1))
    summary = write_summary(tmp_path / "dem_summary.json", omega_rad_s=None)
    assert main([str(path), "--summary", str(summary), "--out", str(tmp_path / "o")]) == 2
    assert "lacks key(s) ['omega_rad_s']" in capsys.readouterr().err
