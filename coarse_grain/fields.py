"""Time-averaged continuum fields of a DEM slab of a rotating mill.

Definitions (SI; the slab is periodic along z with thickness L_z, so the 2-D
kernel phi (kernel.py, integral 1 over x-y) divided by L_z is a 3-D density):

    rho_b    = < sum_p m_p phi_p > / L_z                    bulk density
    nu       = < sum_p V_p phi_p > / L_z,  V_p = 4/3 pi r_p^3  solid fraction
    vbar     = < sum_p m_p v_p phi_p > / < sum_p m_p phi_p >   (in-plane, mass-weighted)
    dv_p     = v_p - vbar(r_p)      vbar interpolated at the particle (second pass), bilinear
               over the cells holding material (kernel.interpolate)
    sigma^k  = < sum_p m_p dv_p dv_p phi_p > / L_z           kinetic stress (compression +)
    v'^2     = < sum_p m_p |dv_p|^2 phi_p > / (2 < sum_p m_p phi_p >)   (in-plane: x, y)
    p_k      = (sigma^k_xx + sigma^k_yy) / 2 = rho_b v'^2    kinetic pressure
    sigma^c  = < sum_p W_p phi_p > / L_z                     contact stress (compression +)
    p_c      = (sigma^c_xx + sigma^c_yy) / 2,   P = p_k + p_c
    mask     = nu > threshold: its largest connected piece, holes filled (charge_mask)
    |gamma_dot| = sqrt(2 D':D'),  D' the in-plane deviatoric part of the strain rate
             = sqrt((dvx/dx - dvy/dy)^2 + (dvx/dy + dvy/dx)^2)  (0 for rigid rotation,
               G for simple shear vx = G y)
    I        = |gamma_dot| sbar sqrt(rho_m / P)              inertial number (sbar = mean DEM
               diameter; 0 where P <= 0)
    D        = Eq. 9 (docs/model.md §3, hetmill.common.diffusivity) at the one size s, a map only: the solver
               recomputes it with its own local sizes
<.> is the mean over the frames of the sampling window. Pressures are in-plane
means, consistently for the kinetic and the contact part.

Per-atom virial. LIGGGHTS `compute stress/atom` gives S_ab = -[m v_a v_b + W_ab]
per atom in pressure*volume units, with the sign of minus the pressure
(S_xx < 0 in compression). The contact part used here is W = -S when the
compute was restricted to the pair term (`stress/atom NULL pair` or `virial`),
or W = -S - m v v when it also holds the kinetic term (`ke`, the default with no
keyword): set `stress_includes_kinetic`. Walls (fix wall/gran) do not enter
the per-atom virial, so the contact stress is low within a grain or two of
the shell: documented, not corrected.
"""
from __future__ import annotations

import itertools
import logging
import tempfile
from dataclasses import dataclass
from typing import Iterable

import numpy as np
from scipy import ndimage

from hetmill.common.diffusivity import diffusivity
from hetmill.common.dump import STRESS_COLUMNS, Frame
from hetmill.common.fields import Fields
from hetmill.common.ranges import out_of_range

from .kernel import Accumulator, Grid, interpolate

log = logging.getLogger(__name__)

#: Columns a frame must have (names as in the LIGGGHTS dump).
REQUIRED_COLUMNS = ("x", "y", "vx", "vy", "radius", "mass") + STRESS_COLUMNS


@dataclass(frozen=True)
class MillSlab:
    """What the dump does not say: the mill and material of the DEM run (SI)."""

    mill_radius: float
    slab_thickness: float
    omega: float  # rad/s, + is counter-clockwise seen from +z
    rho_m: float

    def __post_init__(self):
        for name in ("mill_radius", "slab_thickness", "rho_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if not np.isfinite(self.omega):
            raise ValueError(f"omega must be finite, got {self.omega!r}")


@dataclass(frozen=True)
class CoarseGrainParams:
    """Coarse-graining choices (the config section `coarse_grain`)."""

    kernel_width_diameters: float = 1.0  # Gaussian width W in mean DEM diameters
    grid_spacing_m: float | None = None  # None: W / 2
    mask_solid_fraction: float = 0.01  # charge = cells with nu above this (see charge_mask)
    stress_includes_kinetic: bool = False  # see the module docstring
    diffusivity_l: float = 10.0  # l of Eq. 9 for the D map (paper section 4 calibration)
    diffusivity_size_m: float | None = None  # s of Eq. 9 for the D map; None: mean DEM diameter

    RANGES = {"kernel_width_diameters": "(0, 10]", "diffusivity_l": "(0, inf)", "diffusivity_size_m": "(0, inf)"}

    def __post_init__(self):
        problems = out_of_range(self.__dict__, self.RANGES)
        if problems:
            raise ValueError("coarse_grain: " + "; ".join(problems))
        if not self.kernel_width_diameters > 0:
            raise ValueError(f"kernel_width_diameters must be > 0, got {self.kernel_width_diameters}")
        if self.grid_spacing_m is not None and not self.grid_spacing_m > 0:
            raise ValueError(f"grid_spacing_m must be > 0, got {self.grid_spacing_m}")
        if not 0 <= self.mask_solid_fraction < 1:
            raise ValueError(f"mask_solid_fraction must be in [0, 1), got {self.mask_solid_fraction}")


def _stress_virial(frame: Frame, stress_includes_kinetic: bool, mass, vx, vy) -> np.ndarray:
    """Per-atom contact virial W (n, 4): xx, yy, xy, zz, compression positive (Pa m^3)."""
    s = [frame[c] for c in STRESS_COLUMNS]  # xx yy zz xy xz yz
    virial = np.column_stack([-s[0], -s[1], -s[3], -s[2]])
    if stress_includes_kinetic:
        vz = frame["vz"]
        virial[:, 0] -= mass * vx * vx
        virial[:, 1] -= mass * vy * vy
        virial[:, 2] -= mass * vx * vy
        virial[:, 3] -= mass * vz * vz
    return virial


def _check_frame(frame: Frame, stress_includes_kinetic: bool) -> None:
    needed = REQUIRED_COLUMNS + (("vz",) if stress_includes_kinetic else ())
    missing = [c for c in needed if c not in frame.columns]
    if missing:
        raise ValueError(f"{frame.source}: timestep {frame.timestep} lacks column(s) {missing}")


def coarse_grain(frames: Iterable[Frame], slab: MillSlab, params: CoarseGrainParams = CoarseGrainParams(),
                 mean_diameter: float | None = None, progress=None) -> Fields:
    """Two passes over the frames of the sampling window -> time-averaged Fields.

    Pass 1 accumulates mass, momentum, volume and contact virial and spills the
    particles' (x, y, vx, vy, m) to a temporary binary file; pass 2 reads that
    back and accumulates the kinetic stress of the velocity relative to the
    pass-1 mean field interpolated at each particle. `mean_diameter` (m):
    None takes the number mean of 2 r over the first frame. `progress(k)` is
    called after each frame of pass 1 and 2 (k counts both passes).
    """
    frames = iter(frames)
    first = next(frames, None)
    if first is None:
        raise ValueError("no frame in the sampling window: nothing to coarse-grain")
    _check_frame(first, params.stress_includes_kinetic)
    if mean_diameter is None:
        mean_diameter = 2.0 * float(np.mean(first["radius"]))
    if not mean_diameter > 0:
        raise ValueError(f"mean particle diameter must be positive, got {mean_diameter}")
    width = params.kernel_width_diameters * mean_diameter
    h = params.grid_spacing_m if params.grid_spacing_m is not None else 0.5 * width
    grid = Grid.covering(slab.mill_radius + h, h)
    inside_shell = grid.disc(slab.mill_radius)
    # m, m vx, m vy, V, Wxx, Wyy, Wxy, Wzz
    first_pass = Accumulator(grid, width, n_weights=8, domain=inside_shell)

    n_frames = 0
    total_mass = 0.0
    particle_counts = []
    timesteps = []
    with tempfile.TemporaryFile() as spill:
        for frame in itertools.chain([first], frames):
            _check_frame(frame, params.stress_includes_kinetic)
            x, y, vx, vy, m = (frame[c] for c in ("x", "y", "vx", "vy", "mass"))
            volume = (4.0 / 3.0) * np.pi * frame["radius"] ** 3
            weights = np.empty((x.size, 8))
            weights[:, 0] = m
            weights[:, 1] = m * vx
            weights[:, 2] = m * vy
            weights[:, 3] = volume
            weights[:, 4:8] = _stress_virial(frame, params.stress_includes_kinetic, m, vx, vy)
            first_pass.add(x, y, weights)
            spill.write(np.stack([x, y, vx, vy, m]).tobytes())
            particle_counts.append(x.size)
            timesteps.append(frame.timestep)
            total_mass += float(m.sum())
            n_frames += 1
            if progress is not None:
                progress(n_frames)
        sums = first_pass.total() / (n_frames * slab.slab_thickness)
        rho_b = sums[0]
        occupied = rho_b > 0
        velocity_x = np.divide(sums[1], rho_b, out=np.zeros_like(rho_b), where=occupied)
        velocity_y = np.divide(sums[2], rho_b, out=np.zeros_like(rho_b), where=occupied)

        # m dvx dvx, m dvy dvy, m dvx dvy
        second_pass = Accumulator(grid, width, n_weights=3, domain=inside_shell)
        spill.seek(0)
        not_interpolated = 0
        for k, count in enumerate(particle_counts):
            x, y, vx, vy, m = np.fromfile(spill, dtype=np.float64, count=5 * count).reshape(5, count)
            dvx = vx - interpolate(grid, velocity_x, occupied, x, y)
            dvy = vy - interpolate(grid, velocity_y, occupied, x, y)
            unplaced = np.isnan(dvx)
            if unplaced.any():  # no occupied cell around it: no mean flow to compare with
                not_interpolated += int(unplaced.sum())
                dvx[unplaced] = dvy[unplaced] = 0.0
            second_pass.add(x, y, np.column_stack([m * dvx * dvx, m * dvy * dvy, m * dvx * dvy]))
            if progress is not None:
                progress(n_frames + k + 1)
    kinetic = second_pass.total() / (n_frames * slab.slab_thickness)

    if first_pass.outside:
        log.warning("%d particle positions (over all frames) lie more than 3 kernel widths "
                    "outside the shell and were left out", first_pass.outside)
    if not_interpolated:
        log.warning("%d particle positions (over all frames) had no occupied cell around them "
                    "and count as without fluctuation", not_interpolated)
    return _derived_fields(grid, slab, params, mean_diameter, width, rho_b, sums[3],
                           velocity_x, velocity_y, kinetic, sums[4:8],
                           charge_mass=total_mass / n_frames, n_frames=n_frames,
                           timesteps=(timesteps[0], timesteps[-1]))


def gradient(field_: np.ndarray, domain: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(d/dx, d/dy) of a cell-centred field by differences that stay inside `domain`:
    central where both neighbours are inside, one-sided where one is, 0 where none is
    (so the empty cells beyond the shell do not make a spurious jump)."""
    def along(axis):
        f = np.moveaxis(field_, axis, 0)
        d = np.moveaxis(domain, axis, 0)
        out = np.zeros_like(f)
        inside = d[1:-1]
        has_lo, has_hi = d[:-2] & inside, d[2:] & inside
        out[1:-1] = np.where(has_lo & has_hi, (f[2:] - f[:-2]) / (2 * h),
                             np.where(has_hi, (f[2:] - f[1:-1]) / h,
                                      np.where(has_lo, (f[1:-1] - f[:-2]) / h, 0.0)))
        out[1:-1][~inside] = 0.0
        return np.moveaxis(out, 0, axis)
    return along(1), along(0)


def shear_rate(velocity_x: np.ndarray, velocity_y: np.ndarray, domain: np.ndarray, h: float) -> np.ndarray:
    """|gamma_dot| = sqrt(2 D':D') of the in-plane deviatoric strain rate."""
    dvx_dx, dvx_dy = gradient(velocity_x, domain, h)
    dvy_dx, dvy_dy = gradient(velocity_y, domain, h)
    return np.sqrt((dvx_dx - dvy_dy) ** 2 + (dvx_dy + dvy_dx) ** 2)


def _derived_fields(grid, slab, params, mean_diameter, width, rho_b, volume_density,
                    velocity_x, velocity_y, kinetic, contact, charge_mass, n_frames, timesteps) -> Fields:
    x, y = grid.x, grid.y
    occupied = rho_b > 0
    fluct2 = np.divide(0.5 * (kinetic[0] + kinetic[1]), rho_b, out=np.zeros_like(rho_b), where=occupied)
    kinetic_pressure = 0.5 * (kinetic[0] + kinetic[1])
    contact_pressure = 0.5 * (contact[0] + contact[1])
    pressure = kinetic_pressure + contact_pressure
    # differences only between cells holding material (inside the shell, rho_b > 0)
    gamma_dot = shear_rate(velocity_x, velocity_y, occupied, grid.h)
    positive = pressure > 0
    inertial = np.zeros_like(pressure)
    inertial[positive] = gamma_dot[positive] * mean_diameter * np.sqrt(slab.rho_m / pressure[positive])
    grad_pk_x, grad_pk_y = gradient(kinetic_pressure, occupied, grid.h)
    solid_fraction = volume_density
    size = params.diffusivity_size_m if params.diffusivity_size_m is not None else mean_diameter
    return Fields(
        x=x, y=y, rho_b=rho_b, solid_fraction=solid_fraction,
        velocity_x=velocity_x, velocity_y=velocity_y, fluctuating_velocity=np.sqrt(fluct2),
        kinetic_pressure=kinetic_pressure, contact_pressure=contact_pressure, pressure=pressure,
        shear_rate=gamma_dot, inertial_number=inertial, grad_pk_x=grad_pk_x, grad_pk_y=grad_pk_y,
        mask=charge_mask(solid_fraction, params.mask_solid_fraction),
        rho_m=float(slab.rho_m), mean_diameter=float(mean_diameter), mill_radius=float(slab.mill_radius),
        omega=float(slab.omega), slab_thickness=float(slab.slab_thickness),
        charge_mass=float(charge_mass), kernel_width=float(width),
        kinetic_stress_xx=kinetic[0], kinetic_stress_yy=kinetic[1], kinetic_stress_xy=kinetic[2],
        contact_stress_xx=contact[0], contact_stress_yy=contact[1], contact_stress_xy=contact[2],
        contact_stress_zz=contact[3],
        diffusivity=diffusivity(size, gamma_dot, pressure, slab.rho_m, params.diffusivity_l),
        mask_solid_fraction=float(params.mask_solid_fraction), diffusivity_l=float(params.diffusivity_l),
        diffusivity_size=float(size), n_frames=int(n_frames),
        first_timestep=int(timesteps[0]), last_timestep=int(timesteps[1]),
    )



def charge_mask(solid_fraction: np.ndarray, threshold: float) -> np.ndarray:
    """Cells with nu > threshold, reduced to the largest connected piece with its holes
    filled: one simply connected charge domain (the stream function needs that), where
    the sparse core of a cataracting flight or a few empty cells do not punch holes."""
    above = solid_fraction > threshold
    labels, count = ndimage.label(above)
    if count == 0:
        return above
    sizes = ndimage.sum_labels(above, labels, index=np.arange(1, count + 1))
    largest = labels == 1 + int(np.argmax(sizes))
    return ndimage.binary_fill_holes(largest)


def mask_mass_fraction(fields_: Fields) -> float:
    """Fraction of the slab's mass that lies in the charge mask (the rest is the sparse
    flight or the kernel's edge; the boundary flux itself needs the stream function)."""
    total = float(fields_.rho_b.sum())
    return float(fields_.rho_b[fields_.mask].sum()) / total if total else 0.0
