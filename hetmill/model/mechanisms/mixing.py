"""Fickian mixing (docs/model.md §3): flux −D ρ* ∇φ_b of every size bin, D from Eq. 9
(hetmill.common.diffusivity, shared with the fields stage's D map)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hetmill.common.diffusivity import diffusivity_from_factors, field_factors


@dataclass(frozen=True)
class Diffusivity:
    """Eq. 9 on fixed fields as a function of the local mean size s̄ (m²/s). The field
    factors are taken once, so a call at every step costs one power per point."""

    l: float
    shear_root: np.ndarray      # |γ̇|^{1/2} per point, s^−1/2
    pressure_root: np.ndarray   # (P⁺/ρ_m)^{1/4} per point, (m/s)^{1/2}

    @classmethod
    def from_fields(cls, shear_rate, pressure, rho_m: float, l: float) -> "Diffusivity":
        return cls(l, *field_factors(shear_rate, pressure, rho_m))

    def __call__(self, mean_size, out=None) -> np.ndarray:
        """D at every point from s̄ there (m); out: a buffer of the result's shape."""
        return diffusivity_from_factors(mean_size, self.l, self.shear_root, self.pressure_root, out)
