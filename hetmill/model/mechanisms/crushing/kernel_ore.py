"""The Numba kernel of the `t10` law: breakage from ore tests (docs/crushing.md).

Per cell and step, in this order:
  1. abrasion: at the rate r_a = k_a v'/s (k_a from the tumble test's t_a, ore.py) the cell
     is abraded with probability 1 − exp(−r_a Δt), the mass fraction a rock of its size loses
     in Δt, and becomes a fine cell: y drawn from the tumble product's curve below y = 1/2
     (the abraded fines). Equal-mass cells: mass is conserved exactly, the product's
     distribution exactly in expectation.
  2. impact, as the `coordination` law: strike rate v'/(n s), cushion χ from the point's
     Sauter mean (zero beyond r_c), quenched σ_c and ξ. The strike's specific energy is
     E_cs = ½ χ (ξ a_v v'^b_v)² (D/s)^e_m for a striker D ≥ s drawn from the cell's own point
     (else 1): the energy larger rocks, acting as media, deliver to smaller ones. The cell
     breaks when its load 2 ρ_m E_cs exceeds σ_c (2 ρ_m E_cs = χ ρ_m v² with no striker
     factor: Table 3's stress), and takes y from the t10 progeny at E_cs.
With the energy budget (`strike_energy: dem_power`) a striker D > s strikes at (s/D)^e_m of the
cell's rate: a small rock nipped under a larger one takes (D/s)^e_m times the specific energy
as often less, so media concentrate a cell's energy into fewer, harder strikes and add none,
and `strike_power` (the strikes' mean power per mass, which the budget scales the rates by)
does not depend on the strikers.
Draws are counter-based per cell (ore and crushing streams), so the result does not depend
on the thread count.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from hetmill.model.mechanisms.crushing.kernel import IMPACT_FACTOR, N_CHUNKS, STRENGTH, cushion, strength_scale, weibull
from hetmill.model.mechanisms.crushing.ore import KWH_PER_T, progeny_fraction
from hetmill.model.mechanisms.segregation import row_harmonic_span
from hetmill.model.rng import uniform

# uniform draws per cell and step under the crushing key: struck?, progeny, σ_c, ξ, striker;
# under the abrasion key: abraded?, the fine's size, its σ_c, its ξ
DRAWS = 5
ABRASION_DRAWS = 4
# packed constants (ore_constants)
(RHO_M, S_MIN, SIGMA_REF, S_REF, W_S, W_V, PROTECTION_RATIO, A_FRACTION, B_PER_J_KG, TN_ALPHA, MEDIA_EXPONENT,
 ABRASION_COEFFICIENT, T10_ABRASION, P2_ABRASION, NIPPED_MEDIA) = range(15)


def ore_constants(p, abrasion_coefficient: float, t10_abrasion: float, p2_abrasion: float) -> np.ndarray:
    """The kernel's constants from CrushingParameters p (A in %, b in t/kWh converted to SI here)."""
    return np.array([p.rho_m, p.min_breakable_size, p.strength_reference, p.reference_size, p.strength_modulus,
                     p.velocity_modulus, p.protection_ratio, p.drop_weight_A / 100.0,
                     p.drop_weight_b / KWH_PER_T, p.tn_exponent, p.media_exponent, abrasion_coefficient,
                     t10_abrasion, p2_abrasion, float(p.energy_budget)], dtype=np.float64)


@njit(inline="always", cache=True, error_model="numpy")
def _renew(sizes, carried, i, z, s_new, key, c, constants):
    """Cell (i, z) takes the size s_new and fresh σ_c and ξ (draws c and c + 1 under key)."""
    sizes[i, z] = s_new
    carried[STRENGTH, i, z] = weibull(uniform(key, c), constants[W_S],
                                      strength_scale(s_new, constants[SIGMA_REF], constants[S_REF], constants[W_S]))
    carried[IMPACT_FACTOR, i, z] = weibull(uniform(key, c + 1), constants[W_V], 1.0)


@njit(cache=True, error_model="numpy")
def _ore_slot(sizes, carried, i, speed, speed_scale, strike_rate, dt, key, abrasion_key, constants, breaks,
              abrasions):
    n_cells = sizes.shape[1]
    breaks[i] = 0
    abrasions[i] = 0
    if strike_rate[i] <= 0.0:
        return
    rho_m, s_min = constants[RHO_M], constants[S_MIN]
    media_exponent = constants[MEDIA_EXPONENT]
    nipped_media = constants[NIPPED_MEDIA] != 0.0
    abrasion_coefficient = constants[ABRASION_COEFFICIENT]
    speed2 = speed_scale[i] * speed_scale[i]
    sauter = -1.0
    largest = 0.0
    for z in range(n_cells):
        largest = max(largest, sizes[i, z])
    for z in range(n_cells):
        s = sizes[i, z]
        if s < s_min:
            continue
        if abrasion_coefficient > 0.0:
            a = (i * n_cells + z) * ABRASION_DRAWS
            if uniform(abrasion_key, a) < -np.expm1(-abrasion_coefficient * speed[i] / s * dt):
                # a fine of the tumble product: P below y = 1/2, rescaled to (0, P(1/2))
                y = progeny_fraction(uniform(abrasion_key, a + 1) * constants[P2_ABRASION], constants[T10_ABRASION],
                                     constants[TN_ALPHA])
                _renew(sizes, carried, i, z, max(s * y, 1e-12 * s), abrasion_key, a + 2, constants)
                abrasions[i] += 1
                continue
        # the largest load the strike can bring (χ ≤ 1, the largest striker of the point):
        # a cell it cannot break needs none of the draws below
        bound = 1.0 if media_exponent == 0.0 else max(1.0, largest / s) ** media_exponent
        xi2 = carried[IMPACT_FACTOR, i, z] ** 2
        if rho_m * speed2 * xi2 * bound <= carried[STRENGTH, i, z]:
            continue
        # struck? At the cell's own rate first: a nip by media is rarer still (the same draw decides),
        # so most cells need neither the cushion nor a striker
        c = (i * n_cells + z) * DRAWS
        struck = uniform(key, c)
        rate = strike_rate[i] / s
        if struck >= -np.expm1(-rate * dt):
            continue
        if sauter < 0.0:
            sauter = row_harmonic_span(sizes, i)[0]
        chi = cushion(s, sauter, constants[PROTECTION_RATIO])
        if chi == 0.0:
            continue
        striker = sizes[i, min(int(uniform(key, c + 4) * n_cells), n_cells - 1)]
        media = 1.0 if striker <= s or media_exponent == 0.0 else (striker / s) ** media_exponent
        if nipped_media and media > 1.0 and struck >= -np.expm1(-rate / media * dt):
            continue
        energy = 0.5 * chi * speed2 * xi2 * media  # J/kg
        if 2.0 * rho_m * energy <= carried[STRENGTH, i, z]:
            continue
        t10 = constants[A_FRACTION] * -np.expm1(-constants[B_PER_J_KG] * energy)
        y = progeny_fraction(uniform(key, c + 1), t10, constants[TN_ALPHA]) if t10 > 0.0 else 1.0
        _renew(sizes, carried, i, z, max(s * y, 1e-12 * s), key, c + 2, constants)
        breaks[i] += 1


@njit(parallel=True, cache=True, error_model="numpy")
def ore_step(sizes, carried, speed, speed_scale, strike_rate, dt, key, abrasion_key, constants, breaks, abrasions):
    """One step of the `t10` law on every slot: speed[i] = v', speed_scale[i] = a_v v'^b_v,
    strike_rate[i] = v'/n where slot i sits. breaks, abrasions (out): per slot. Slots are dealt
    round-robin to N_CHUNKS work units, as in the Table 3 kernel."""
    n_slots = sizes.shape[0]
    for unit in prange(N_CHUNKS):
        for i in range(unit, n_slots, N_CHUNKS):
            _ore_slot(sizes, carried, i, speed, speed_scale, strike_rate, dt, key, abrasion_key, constants, breaks,
                      abrasions)


@njit(parallel=True, cache=True, error_model="numpy")
def strike_power(sizes, carried, speed_scale, strike_rate, constants, per_slot):
    """The strikes' mean power per mass (W/kg) over every cell: the mean of the strike rate
    v'/(n s) times the strike's specific energy ½ χ (ξ a_v v'^b_v)² over the cells that take
    strikes (s ≥ s_min: finer ones no longer break and move with the pulp), broken or not (a
    striker's media factor is energy-neutral under the budget), every cell in the mean.
    per_slot (scratch, N): each slot's sum, added in slot order, so the result does not depend
    on the thread count."""
    n_slots, n_cells = sizes.shape
    s_min = constants[S_MIN]
    for i in prange(n_slots):
        total = 0.0
        if strike_rate[i] > 0.0:
            sauter = row_harmonic_span(sizes, i)[0]
            speed2 = speed_scale[i] * speed_scale[i]
            for z in range(n_cells):
                s = sizes[i, z]
                if s < s_min:
                    continue
                chi = cushion(s, sauter, constants[PROTECTION_RATIO])
                if chi > 0.0:
                    xi = carried[IMPACT_FACTOR, i, z]
                    total += strike_rate[i] / s * 0.5 * chi * speed2 * xi * xi
        per_slot[i] = total
    mean = 0.0
    for i in range(n_slots):
        mean += per_slot[i]
    return mean / (n_slots * n_cells)
