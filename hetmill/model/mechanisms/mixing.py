"""Fickian mixing (docs/model.md §3): flux −D ρ* ∇φ_b of every size bin, D from Eq. 9."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Diffusivity:
    """Eq. 9 on fixed fields as a function of the local mean size s̄:
    D = l s̄² |γ̇| / √I with I = |γ̇| s̄ √(ρ_m/P), written as
    D = l s̄^{3/2} |γ̇|^{1/2} (P/ρ_m)^{1/4} so it stays finite as γ̇ → 0 (m²/s).

    The factors of the fields are taken once; a call costs one power per point.
    A tensile coarse-grained P carries no confinement (P⁺ = max(P, 0))."""

    l: float
    shear_root: np.ndarray      # |γ̇|^{1/2} per point, s^−1/2
    pressure_root: np.ndarray   # (P⁺/ρ_m)^{1/4} per point, (m/s)^{1/2}

    @classmethod
    def from_fields(cls, shear_rate, pressure, rho_m: float, l: float) -> "Diffusivity":
        pressure = np.maximum(pressure, 0.0)
        return cls(l, np.sqrt(np.abs(shear_rate)), np.power(pressure / rho_m, 0.25))

    def __call__(self, mean_size, out=None) -> np.ndarray:
        """D at every point from s̄ there (m); out: a buffer of the result's shape."""
        if out is None:
            out = np.empty(np.broadcast(mean_size, self.shear_root, self.pressure_root).shape)
        np.power(mean_size, 1.5, out=out)
        np.multiply(self.l, out, out=out)
        np.multiply(out, self.shear_root, out=out)
        return np.multiply(out, self.pressure_root, out=out)


def diffusivity(mean_size, shear_rate, pressure, rho_m: float, l: float):
    """Eq. 9 (see Diffusivity) for the mean sizes and fields given (m²/s)."""
    return Diffusivity.from_fields(shear_rate, pressure, rho_m, l)(np.asarray(mean_size, dtype=np.float64))
