"""Breakage from ore tests (docs/crushing.md, *Breakage from ore tests*): ore presets, the
JK t10 appearance and the abrasion of the tumble test, as numbers (SI inside) and as the
Numba helpers of the `t10` law's kernel (kernel_ore.py).

- Impact (JK drop-weight test): t10 = A (1 − exp(−b E_cs)), A in %, b in t/kWh, E_cs in kWh/t
  (Napier-Munn et al. 1996). t10 is the mass % of the progeny finer than a tenth of the
  parent's size.
- The other points of the progeny curve, t_n (mass % finer than 1/n of the parent), from t10:
  t_n = 1 − (1 − t10)^((9/(n − 1))^α_t) (fractions), n = 2, 4, 25, 50, 75; n = 10 gives t10
  itself, n → 1 gives 1. One exponent α_t (`tn_exponent`, 0.55) spans the family.
- Abrasion (JK tumble test): t_a = t10/10 of the tumble product (3 kg of −55 +38 mm tumbled
  10 min at 53 rpm in a 305 mm drum), so the tumble product's t10 is 10 t_a %.

The progeny curve P(y) (mass fraction finer than y s) is that form at every n = 1/y:
P(y) = 1 − (1 − t10)^((9 y/(1 − y))^α_t), through (1/n, t_n) at every n, rising from 0 at y = 0
(where it is the Gaudin–Schuhmann power law P ∝ y^α_t) to 1 at y = 1; at a small t10 nearly
all the mass stays at the parent's size. A broken equal-mass cell takes y s with y drawn by the
inverse of P, which is closed-form: exact in distribution.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

# the t_n sizes of the JK t-family: the progeny curve's points at y = 1/n (n = 10 is t10)
TN = np.array([1.0, 2.0, 4.0, 10.0, 25.0, 50.0, 75.0])
KWH_PER_T = 3600.0  # J/kg in one kWh/t (3.6 MJ per 1000 kg)

# The JK tumble (abrasion) test (Napier-Munn et al. 1996): its rock size (geometric mean of
# −55 +38 mm), its duration, and its drum's rim speed (305 mm at 53 rpm): the scale of the
# abrasion rate in the mill (docs/crushing.md)
TUMBLE_SIZE_M = float(np.sqrt(0.055 * 0.038))
TUMBLE_TIME_S = 600.0
TUMBLE_RIM_SPEED_M_S = float(np.pi * 0.305 * 53.0 / 60.0)


@dataclass(frozen=True)
class Ore:
    """One ore's test results in the tests' own units, and where they were published."""

    drop_weight_A: float   # %, JK drop-weight test
    drop_weight_b: float   # t/kWh
    abrasion_ta: float     # 1, JK tumble test (t10 of the tumble product / 10)
    smc_mia: float | None  # kWh/t, SMC Test: Morrell's coarse-particle work index
    bond_wi: float | None  # kWh/t, Bond ball-mill work index (None: not reported)
    source: str


# Ores with published test results, hard to soft (docs/crushing.md lists each with its source).
# Values are as the reports print them; a quantity a report does not give is None, never filled in.
HAZEN_2013 = ("Hazen Research, Inc., letter report 'Comminution Testing', Hazen Project 11708, "
              "25 Feb 2013, Table 1 'Summary of SMC Evaluations' (SMC Test, JKSimMet parameters by JKTech)")
ORES: dict[str, Ore] = {
    "smc_example": Ore(87.9, 0.31, 0.21, 25.2, None,
                       "SMC Test report, example ore (SMC Testing Pty Ltd): A = 87.9, b = 0.31, t_a = 0.21, "
                       "M_ia = 25.2 kWh/t"),
    "hazen_53434_3": Ore(67.1, 1.41, 0.96, 9.9, None,
                         f"{HAZEN_2013}, sample HRI 53434-3 (MLI O/Z BBD 075 37.0-40.0 m): sg 2.55, A = 67.1, "
                         "b = 1.41, A x b = 94.6, DWi 2.69 kWh/m3, M_ia = 9.9 kWh/t, t_a = 0.96"),
    "hazen_53434_2": Ore(79.7, 3.27, 2.58, 4.4, None,
                         f"{HAZEN_2013}, sample HRI 53434-2 (MLI O/Z BBD 075 32.5-37.0 m): sg 2.61, A = 79.7, "
                         "b = 3.27, A x b = 260.6, DWi 1.00 kWh/m3, M_ia = 4.4 kWh/t, t_a = 2.58"),
}
DEFAULT_ORE = "smc_example"


def t10_impact(specific_energy_kwh_t, A_pct: float, b_t_per_kwh: float):
    """t10 (%) of an impact of specific energy E_cs (kWh/t): A (1 − exp(−b E_cs))."""
    return A_pct * (1.0 - np.exp(-b_t_per_kwh * np.asarray(specific_energy_kwh_t)))


def tn_from_t10(t10_pct, alpha: float) -> np.ndarray:
    """t_n (%) at every n of TN for the given t10 (%); last axis n."""
    t10 = np.asarray(t10_pct, dtype=float)[..., None] / 100.0
    n = TN[1:]
    tail = 100.0 * (1.0 - (1.0 - t10) ** ((9.0 / (n - 1.0)) ** alpha))
    return np.concatenate([np.full(t10.shape[:-1] + (1,), 100.0), tail], axis=-1)


@njit(cache=True, error_model="numpy")
def progeny_fraction(u, t10, alpha):
    """y = s'/s of an equal-mass cell of a progeny with this t10 (fraction, 0 < t10 < 1): the
    inverse of the progeny curve P(y) = 1 − (1 − t10)^((9 y/(1 − y))^α) at u in [0, 1), in closed
    form: y = G/(9 + G), G = (ln(1 − u)/ln(1 − t10))^(1/α)."""
    # log1p keeps the digits of a small u and a small t10
    g = np.log1p(-u) / np.log1p(-t10)
    big_g = g ** (1.0 / alpha)
    return big_g / (9.0 + big_g)


def progeny_cdf(y, t10_pct: float, alpha: float) -> np.ndarray:
    """P(y) (fraction): the mass fraction of the progeny finer than y × the parent's size,
    1 − (1 − t10)^((9 y/(1 − y))^α) for 0 < y < 1 (t_n of tn_from_t10 at y = 1/n), 1 from y = 1 on."""
    y = np.asarray(y, dtype=float)
    inside = np.clip(y, 0.0, 1.0 - 1e-16)
    tail = -np.expm1(np.log1p(-t10_pct / 100.0) * (9.0 * inside / (1.0 - inside)) ** alpha)
    return np.where(y >= 1.0, 1.0, tail)
