"""Fickian mixing (SPEC §3): flux −D ρ* ∇φ_b of every size bin, D from Eq. 9."""
from __future__ import annotations

import numpy as np


def diffusivity(mean_size, shear_rate, pressure, rho_m: float, l: float):
    """D = l s̄² |γ̇| / √I with I = |γ̇| s̄ √(ρ_m/P), written as
    D = l s̄^{3/2} |γ̇|^{1/2} (P/ρ_m)^{1/4} so it stays finite as γ̇ → 0 (m²/s)."""
    pressure = np.maximum(pressure, 0.0)  # a tensile coarse-grained P carries no confinement
    return l * np.power(mean_size, 1.5) * np.sqrt(np.abs(shear_rate)) * np.power(pressure / rho_m, 0.25)
