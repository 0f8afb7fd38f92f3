"""Continuum fields on a regular grid: the input of the kinematics stage.

The coarse-graining stage writes them as `fields.npz`; the analytic rolling-drum
field (`drum.py`) builds the same object, so both go through one downstream path.
Arrays are (ny, nx) on cell centres `x` (nx,), `y` (ny,); everything SI.
"""
from __future__ import annotations

from dataclasses import dataclass, fields as dataclass_fields
from pathlib import Path

import numpy as np

GRID_ARRAYS = (
    "rho_b", "solid_fraction", "velocity_x", "velocity_y", "fluctuating_velocity",
    "kinetic_pressure", "contact_pressure", "pressure", "shear_rate", "inertial_number",
    "grad_pk_x", "grad_pk_y",
)
SCALARS = ("rho_m", "mean_diameter", "mill_radius", "omega", "slab_thickness", "charge_mass")


@dataclass(frozen=True)
class GridFields:
    """Time-averaged fields of one mill cross-section (see module docstring).

    omega is the shell's angular speed in rad/s, positive counter-clockwise
    seen from +z; charge_mass is the particle mass (kg) of a slab of
    thickness slab_thickness (m).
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
    source: str = "memory"

    def __post_init__(self):
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731 (frozen)
        for axis in ("x", "y"):
            a = np.ascontiguousarray(self.__getattribute__(axis), dtype=np.float64)
            if a.ndim != 1 or a.size < 3:
                raise ValueError(f"{self.source}: '{axis}' must be 1-D with at least 3 cell centres")
            step = np.diff(a)
            if np.any(step <= 0) or np.ptp(step) > 1e-6 * step.mean():
                raise ValueError(f"{self.source}: '{axis}' must be increasing with a uniform spacing")
            set_(axis, a)
        shape = (self.y.size, self.x.size)
        for name in GRID_ARRAYS:
            a = np.ascontiguousarray(self.__getattribute__(name), dtype=np.float64)
            if a.shape != shape:
                raise ValueError(f"{self.source}: '{name}' has shape {a.shape}, expected (ny, nx) = {shape}")
            set_(name, a)
        mask = np.ascontiguousarray(self.mask, dtype=bool)
        if mask.shape != shape:
            raise ValueError(f"{self.source}: 'mask' has shape {mask.shape}, expected {shape}")
        if not mask.any():
            raise ValueError(f"{self.source}: 'mask' is empty: no charge on the grid")
        set_("mask", mask)
        for name in GRID_ARRAYS:  # outside the mask nothing is read
            if not np.all(np.isfinite(self.__getattribute__(name)[mask])):
                raise ValueError(f"{self.source}: '{name}' is not finite inside the mask")
        for name in SCALARS:
            value = float(self.__getattribute__(name))
            if not np.isfinite(value):
                raise ValueError(f"{self.source}: scalar '{name}' is not finite")
            set_(name, value)
        for name in ("rho_m", "mean_diameter", "mill_radius", "slab_thickness", "charge_mass"):
            if self.__getattribute__(name) <= 0:
                raise ValueError(f"{self.source}: scalar '{name}' must be positive")

    @property
    def spacing(self) -> tuple[float, float]:
        return float(self.x[1] - self.x[0]), float(self.y[1] - self.y[0])

    @property
    def mass_flux(self) -> tuple[np.ndarray, np.ndarray]:
        """q = rho_b v (kg m^-2 s^-1), zero outside the mask."""
        return (np.where(self.mask, self.rho_b * self.velocity_x, 0.0),
                np.where(self.mask, self.rho_b * self.velocity_y, 0.0))

    @classmethod
    def from_npz(cls, path: str | Path) -> "GridFields":
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"fields file {path} does not exist")
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in ("x", "y", "mask", *GRID_ARRAYS, *SCALARS) if k not in data.files]
            if missing:
                raise ValueError(f"{path}: missing keys {missing}")
            values = {k: data[k] for k in ("x", "y", "mask", *GRID_ARRAYS)}
            values.update({k: float(data[k]) for k in SCALARS})
        return cls(**values, source=str(path))

    def to_npz(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f.name: getattr(self, f.name) for f in dataclass_fields(self) if f.name != "source"}
        np.savez_compressed(path, **arrays)
        return path
