"""The field contract: the arrays and scalars of one mill cross-section that the
fields stage (coarse_grain) writes and the kinematics stage reads (fields.npz,
docs/coarse_grain.md). The analytic drum fields (hetmill.kinematics.drum) obey it too."""
from __future__ import annotations

from dataclasses import dataclass, field
from dataclasses import fields as dataclass_fields
from pathlib import Path

import numpy as np

from hetmill.common import stage_file

#: kind of fields.npz in its format record (version: hetmill.common.stage_file.FORMAT_VERSIONS)
FILE_KIND = "fields"

#: Units of every array and scalar of the fields file (also written to the VTK file).
UNITS = {
    "x": "m", "y": "m",
    "rho_b": "kg/m^3", "solid_fraction": "1",
    "velocity_x": "m/s", "velocity_y": "m/s", "velocity": "m/s", "fluctuating_velocity": "m/s",
    "kinetic_pressure": "Pa", "contact_pressure": "Pa", "pressure": "Pa",
    "shear_rate": "1/s", "inertial_number": "1",
    "grad_pk_x": "Pa/m", "grad_pk_y": "Pa/m", "mask": "bool",
    "kinetic_stress_xx": "Pa", "kinetic_stress_yy": "Pa", "kinetic_stress_xy": "Pa",
    "contact_stress_xx": "Pa", "contact_stress_yy": "Pa", "contact_stress_xy": "Pa",
    "contact_stress_zz": "Pa", "diffusivity": "m^2/s",
    "rho_m": "kg/m^3", "mean_diameter": "m", "mill_radius": "m", "omega": "rad/s",
    "slab_thickness": "m", "charge_mass": "kg", "kernel_width": "m",
    "mask_solid_fraction": "1", "diffusivity_l": "1", "diffusivity_size": "m",
    "n_frames": "1", "first_timestep": "1", "last_timestep": "1",
}


#: The arrays (ny, nx) and scalars every fields file has: what the kinematics stage reads
#: (docs/coarse_grain.md). The analytic drum field (hetmill.kinematics.drum) has them too.
GRID_ARRAYS = (
    "rho_b", "solid_fraction", "velocity_x", "velocity_y", "fluctuating_velocity",
    "kinetic_pressure", "contact_pressure", "pressure", "shear_rate", "inertial_number",
    "grad_pk_x", "grad_pk_y",
)
SCALARS = ("rho_m", "mean_diameter", "mill_radius", "omega", "slab_thickness", "charge_mass")
CONTRACT_KEYS = ("x", "y", *GRID_ARRAYS, "mask", *SCALARS)
#: Arrays that are magnitudes or densities: negative anywhere the charge is read is a wrong file.
NON_NEGATIVE = ("rho_b", "solid_fraction", "fluctuating_velocity", "kinetic_pressure")


def first_index(bad: np.ndarray) -> tuple:
    """Index of the first True of a boolean array (for naming a bad value)."""
    return tuple(int(i) for i in np.unravel_index(int(np.argmax(bad)), bad.shape))


def tensile_mean_pressure(pressure: np.ndarray) -> str | None:
    """Why `pressure` (the values the charge is read at) is wrong, or None.

    P is not held to P >= 0 value by value: the in-plane coarse-grained P can be tensile
    where contacts are sparse (the frictional part of the virial), and the model reads
    that as no confinement (P+ = max(P, 0), hetmill/model/mechanisms/mixing.py,
    docs/model.md §3.4). A charge under gravity is compressed on the whole, though: a
    negative mean is a flipped sign (LIGGGHTS' stress/atom has the sign of -P), which the
    clip would turn into D = 0 over most of the mill without a word."""
    mean = float(np.mean(pressure))
    if mean < 0:
        return (f"'pressure' is tensile on average (mean {mean:.6g} Pa, negative at {np.mean(pressure < 0):.0%} "
                "of the charge): a charge under gravity is not in tension on the whole (a flipped sign?)")
    return None


@dataclass(frozen=True)
class Fields:
    """Time-averaged fields of one mill cross-section: arrays (ny, nx) on cell centres
    x (nx,), y (ny,) of a uniform grid; SI (see UNITS). Made by coarse-graining a DEM
    (coarse_grain()) or analytically (hetmill.kinematics.drum); checked on creation.

    omega is the shell's angular speed in rad/s, positive counter-clockwise seen from
    +z; charge_mass is the particle mass (kg) of a slab of thickness slab_thickness (m).
    """

    x: np.ndarray
    y: np.ndarray
    rho_b: np.ndarray
    solid_fraction: np.ndarray
    velocity_x: np.ndarray
    velocity_y: np.ndarray
    fluctuating_velocity: np.ndarray
    kinetic_pressure: np.ndarray
    contact_pressure: np.ndarray
    pressure: np.ndarray
    shear_rate: np.ndarray
    inertial_number: np.ndarray
    grad_pk_x: np.ndarray
    grad_pk_y: np.ndarray
    mask: np.ndarray
    rho_m: float
    mean_diameter: float
    mill_radius: float
    omega: float
    slab_thickness: float
    charge_mass: float
    # Beyond the contract (None when not made by coarse-graining, or not in the file):
    kernel_width: float | None = None
    kinetic_stress_xx: np.ndarray | None = None
    kinetic_stress_yy: np.ndarray | None = None
    kinetic_stress_xy: np.ndarray | None = None
    contact_stress_xx: np.ndarray | None = None
    contact_stress_yy: np.ndarray | None = None
    contact_stress_xy: np.ndarray | None = None
    contact_stress_zz: np.ndarray | None = None
    diffusivity: np.ndarray | None = None
    mask_solid_fraction: float | None = None
    diffusivity_l: float | None = None
    diffusivity_size: float | None = None
    n_frames: int | None = None
    first_timestep: int | None = None
    last_timestep: int | None = None
    # where the fields came from, for error messages (not saved)
    source: str = field(default="memory", compare=False)

    def __post_init__(self):
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731 (frozen)
        for axis in ("x", "y"):
            a = np.ascontiguousarray(getattr(self, axis), dtype=np.float64)
            if a.ndim != 1 or a.size < 3:
                raise ValueError(f"{self.source}: '{axis}' must be 1-D with at least 3 cell centres")
            step = np.diff(a)
            if np.any(step <= 0) or np.ptp(step) > 1e-6 * step.mean():
                raise ValueError(f"{self.source}: '{axis}' must be increasing with a uniform spacing")
            set_(axis, a)
        shape = (self.y.size, self.x.size)
        for name in self.names("grid"):
            if name == "mask":
                continue
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if a.shape != shape:
                raise ValueError(f"{self.source}: '{name}' has shape {a.shape}, expected (ny, nx) = {shape}")
            set_(name, a)
        mask = np.ascontiguousarray(self.mask, dtype=bool)
        if mask.shape != shape:
            raise ValueError(f"{self.source}: 'mask' has shape {mask.shape}, expected (ny, nx) = {shape}")
        if not mask.any():
            raise ValueError(f"{self.source}: 'mask' is empty: no charge on the grid")
        set_("mask", mask)
        for name in self.names("grid"):  # outside the mask nothing is read
            if name == "mask":
                continue
            values = getattr(self, name)
            bad = mask & ~np.isfinite(values)
            if bad.any():
                j, i = first_index(bad)
                raise ValueError(f"{self.source}: '{name}' is not finite inside the mask "
                                 f"({values[j, i]} at cell (row {j}, column {i}))")
        for name in NON_NEGATIVE:
            values = getattr(self, name)
            bad = mask & (values < 0)
            if bad.any():
                j, i = first_index(bad)
                raise ValueError(f"{self.source}: '{name}' is negative inside the mask "
                                 f"({values[j, i]:.6g} at cell (row {j}, column {i}))")
        tensile = tensile_mean_pressure(self.pressure[mask])
        if tensile:
            raise ValueError(f"{self.source}: {tensile}")
        for name in SCALARS:
            value = float(getattr(self, name))
            if not np.isfinite(value):
                raise ValueError(f"{self.source}: scalar '{name}' is not finite")
            set_(name, value)
        for name in ("rho_m", "mean_diameter", "mill_radius", "slab_thickness", "charge_mass"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{self.source}: scalar '{name}' must be positive")

    @property
    def spacing(self) -> tuple[float, float]:
        """Cell sizes (hx, hy) in m."""
        return float(self.x[1] - self.x[0]), float(self.y[1] - self.y[0])

    @property
    def grid_spacing(self) -> float:
        """Cell size in m of the coarse-graining grid, which is square (hx = hy)."""
        return self.spacing[0]

    @property
    def mass_flux(self) -> tuple[np.ndarray, np.ndarray]:
        """q = rho_b v (kg m^-2 s^-1), zero outside the mask."""
        return (np.where(self.mask, self.rho_b * self.velocity_x, 0.0),
                np.where(self.mask, self.rho_b * self.velocity_y, 0.0))

    def names(self, kind: str) -> list[str]:
        """Names of the 'grid' arrays (ny, nx) or the 'scalar' values that are set."""
        out = []
        for f in dataclass_fields(self):
            value = getattr(self, f.name)
            if value is None or f.name in ("x", "y", "source"):
                continue
            is_grid = isinstance(value, np.ndarray) and value.ndim >= 1
            if (kind == "grid") == is_grid:
                out.append(f.name)
        return out


def save_fields(fields_: Fields, path: str | Path, inputs_hash: str = "") -> Path:
    """Write fields.npz atomically: every array and scalar that is set, and the format
    record (hetmill.common.stage_file) with inputs_hash (the DEM summary's checksum and the
    coarse-graining parameters, or the analytic field's parameters)."""
    data = {f.name: getattr(fields_, f.name) for f in dataclass_fields(Fields)
            if f.name != "source" and getattr(fields_, f.name) is not None}
    return stage_file.write_npz(path, data, FILE_KIND, inputs_hash)


def load_fields(path: str | Path) -> Fields:
    """Read a fields.npz; ValueError naming the file and what is wrong (missing, empty,
    truncated, corrupt, another format, a missing or misshaped key, a value wrong in
    content: see Fields)."""
    path = Path(path)
    data, _ = stage_file.read_npz(path, FILE_KIND, required=CONTRACT_KEYS)
    values = {}
    for f in dataclass_fields(Fields):
        if f.name in data:
            value = data[f.name]
            values[f.name] = value.item() if value.ndim == 0 else value
    return Fields(**values, source=str(path))
