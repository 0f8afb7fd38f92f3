"""Eq. 9, the diffusivity of the dense granular flow, for the fields stage (its D map at one
size) and the model's mixing (at every step, from each point's mean size s̄):

    D = l s̄² |γ̇| / √I,  I = |γ̇| s̄ √(ρ_m/P)  (the inertial number),

written as D = l s̄^{3/2} |γ̇|^{1/2} (P/ρ_m)^{1/4} so that it stays finite as γ̇ → 0 (m²/s).
A tensile coarse-grained P carries no confinement: P⁺ = max(P, 0) stands for P."""
from __future__ import annotations

import numpy as np


def field_factors(shear_rate, pressure, rho_m: float):
    """The factors of Eq. 9 that the fields fix: |γ̇|^{1/2} (s^−1/2) and (P⁺/ρ_m)^{1/4} ((m/s)^{1/2})."""
    return np.sqrt(np.abs(shear_rate)), np.power(np.maximum(pressure, 0.0) / rho_m, 0.25)


def diffusivity_from_factors(mean_size, l: float, shear_root, pressure_root, out=None) -> np.ndarray:
    """D from s̄ (m) and the field_factors; out: a buffer of the result's shape. One power per point."""
    if out is None:
        out = np.empty(np.broadcast(mean_size, shear_root, pressure_root).shape)
    np.power(mean_size, 1.5, out=out)
    np.multiply(l, out, out=out)
    np.multiply(out, shear_root, out=out)
    return np.multiply(out, pressure_root, out=out)


def diffusivity(mean_size, shear_rate, pressure, rho_m: float, l: float) -> np.ndarray:
    """Eq. 9 for the mean sizes (m) and fields given (m²/s)."""
    return diffusivity_from_factors(np.asarray(mean_size, dtype=np.float64), l,
                                    *field_factors(shear_rate, pressure, rho_m))
