"""The one Numba kernel every crushing law runs (docs/crushing.md).

A law is a choice of three switches on the same impact model (docs/model.md §4):
  - the impact-speed factor ξ is quenched (drawn with the cell, carried) or
    annealed (drawn anew at every impact, not carried);
  - the cushion χ is set by the heterarchical neighbours z ± 1 or by the
    Sauter mean of the whole material point, and is exactly zero beyond a
    size ratio r_c (the cell is embedded in finer material: no load reaches it);
  - sub-critical impacts leave the cell as it was, or damage it (Tavares–King:
    its strength falls by the factor 1 − D_n of every impact).
Everything else is shared: strike rate f = v'/(n s), impact stress
σ = χ ρ_m (ξ a_v (v'/1 m/s)^b_v)², break when σ exceeds the (damaged)
strength, fragment s X with X ~ Weibull(k, λ) truncated to (0, 1), Weibull
strength with the size effect σ_0(s) = σ^m (s/s^m)^(−3/w_s).

Carried rows: STRENGTH (σ_c, Pa) always; IMPACT_FACTOR (ξ) when ξ is quenched;
DAMAGE (D, the strength lost so far, 0 ≤ D < 1) when impacts damage.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from hetmill.model.mechanisms.segregation import row_harmonic_span
from hetmill.model.rng import uniform

# error_model="numpy": divisions without the ZeroDivisionError test (the divisors are sizes,
# strengths, Weibull shapes and the load of a struck cell, all > 0), as the swap kernels
# (hetmill/model/mechanisms/swaps/pair.py).

STRENGTH = 0
IMPACT_FACTOR = 1
DAMAGE = 2
# Uniform draws per cell and step: struck?, fragment size, new σ_c, ξ (new or per impact).
DRAWS = 4
# An annealed break needs ξ^w_v > this: probability e^-40 ≈ 4e-18 per impact, skipped.
_NEGLIGIBLE_EXPONENT = 40.0
# Work units of a step (fixed: the result does not depend on the thread count).
N_CHUNKS = 64
# The law's constants, packed in this order into one float64 array for the step kernel
# (law_constants below): the kernel's signature stays short and the same for every law.
(RHO_M, S_MIN, FRAGMENT_SHAPE, FRAGMENT_SCALE, SIGMA_REF, S_REF, W_S, W_V, PROTECTION_RATIO,
 DAMAGE_EXPONENT) = range(10)


def law_constants(rho_m, s_min, k, lam, sigma_ref, s_ref, w_s, w_v, protection_ratio, gamma) -> np.ndarray:
    """The constants of crush_step in their packed order (gamma = 0: no damage; protection_ratio
    = inf: no cushion cut-off)."""
    return np.array([rho_m, s_min, k, lam, sigma_ref, s_ref, w_s, w_v, protection_ratio, gamma], dtype=np.float64)


@njit(inline="always", cache=True, error_model="numpy")
def weibull(u, shape, scale):
    return scale * (-np.log(1.0 - u)) ** (1.0 / shape)


@njit(inline="always", cache=True, error_model="numpy")
def strength_scale(s, sigma_ref, s_ref, w_s):
    return sigma_ref * (s / s_ref) ** (-3.0 / w_s)


@njit(cache=True, error_model="numpy")
def draw_properties(sizes, out, key, sigma_ref, s_ref, w_s, w_v, quenched_xi, damage):
    """σ_c of every cell, ξ when quenched, D = 0 when the law damages. Serial, as the feed's
    sizes (hetmill.model.state): called at every step of continuous operation for a few cells."""
    n_points, n_cells = sizes.shape
    for i in range(n_points):
        for z in range(n_cells):
            c = (i * n_cells + z) * 2
            out[STRENGTH, i, z] = weibull(uniform(key, c), w_s, strength_scale(sizes[i, z], sigma_ref, s_ref, w_s))
            if quenched_xi:
                out[IMPACT_FACTOR, i, z] = weibull(uniform(key, c + 1), w_v, 1.0)
            if damage:
                out[DAMAGE, i, z] = 0.0


@njit(inline="always", cache=True, error_model="numpy")
def cushion(s, s_n, protection_ratio):
    """χ = (2 s_n/(s + s_n))² (load shared over the (1 + s/s_n)²/4 times more contacts
    of a grain larger than its surroundings), 1 for s ≤ s_n, 0 beyond s > r_c s_n."""
    if s > protection_ratio * s_n:
        return 0.0
    return min(1.0, (2.0 * s_n / (s + s_n)) ** 2)


@njit(inline="always", cache=True, error_model="numpy")
def damage_increment(load_ratio, gamma):
    """Tavares–King D_n of one sub-critical impact of energy ratio e = σ/σ_eff < 1:
    the root of D = (2γ e / (2γ + 5 − 5 D))^(2γ/5), by fixed-point iteration from 0
    (the map increases in D, so the iterates rise monotonically to the smallest root;
    1 when there is none below 1: the impact breaks the cell)."""
    d = 0.0
    exponent = 2.0 * gamma / 5.0
    for _ in range(100):
        if 2.0 * gamma + 5.0 - 5.0 * d <= 2.0 * gamma * load_ratio:
            return 1.0
        new = (2.0 * gamma * load_ratio / (2.0 * gamma + 5.0 - 5.0 * d)) ** exponent
        if new - d < 1e-12:
            return min(1.0, new)
        d = new
    return min(1.0, d)


@njit(cache=True, error_model="numpy")
def _crush_slot(sizes, carried, i, speed_scale, strike_rate, dt, key, constants, quenched_xi, point_cushion,
                below_one, cushion_size):
    """One step of the law on slot i (see crush_step); returns its breaks."""
    rho_m, s_min, k, lam = constants[RHO_M], constants[S_MIN], constants[FRAGMENT_SHAPE], constants[FRAGMENT_SCALE]
    sigma_ref, s_ref, w_s, w_v = constants[SIGMA_REF], constants[S_REF], constants[W_S], constants[W_V]
    protection_ratio, gamma = constants[PROTECTION_RATIO], constants[DAMAGE_EXPONENT]
    n_cells = sizes.shape[1]
    if strike_rate[i] <= 0.0:
        return 0
    damage = gamma > 0.0
    load_first = quenched_xi and not damage
    breaks = 0
    speed2 = speed_scale[i] * speed_scale[i]
    # σ/ξ² at χ = 1, the largest cushion: a cell whose ξ² times this is at most its
    # strength cannot break at any χ (rounding is monotone, so the test is exact), and
    # neither χ nor the point's Sauter mean is then needed
    uncushioned_load = rho_m * speed2
    # the point's Sauter mean, computed at the row's first candidate (or the one given)
    sauter = cushion_size[i] if cushion_size.shape[0] else -1.0
    for z in range(n_cells):
        s = sizes[i, z]
        if s < s_min:
            continue
        if load_first and uncushioned_load * carried[IMPACT_FACTOR, i, z] ** 2 <= carried[STRENGTH, i, z]:
            continue
        if point_cushion:
            if sauter < 0.0:
                # the Sauter mean at the start of the step (of equal-mass cells: their
                # harmonic mean s̃): no cell of the row has broken yet, since only candidates break
                sauter = row_harmonic_span(sizes, i)[0]
            s_n = sauter
        else:  # z − 1 may already have broken in this step (z runs in order: deterministic)
            left = sizes[i, z - 1] if z > 0 else sizes[i, n_cells - 1]
            right = sizes[i, z + 1] if z < n_cells - 1 else sizes[i, 0]
            s_n = 2.0 / (1.0 / left + 1.0 / right)
        chi = cushion(s, s_n, protection_ratio)
        if chi == 0.0:
            continue
        strength = carried[STRENGTH, i, z] * (1.0 - carried[DAMAGE, i, z]) if damage else carried[STRENGTH, i, z]
        unit_load = chi * rho_m * speed2  # σ / ξ²
        if load_first and unit_load * carried[IMPACT_FACTOR, i, z] ** 2 <= strength:
            continue
        c = (i * n_cells + z) * DRAWS
        if uniform(key, c) >= 1.0 - np.exp(-strike_rate[i] / s * dt):
            continue
        if quenched_xi:
            load = unit_load * carried[IMPACT_FACTOR, i, z] ** 2
        else:
            # ξ > x  ⇔  −ln(1 − u) > x^w_v: skip the loads that cannot matter
            exponent = (strength / unit_load) ** (0.5 * w_v)
            if exponent > _NEGLIGIBLE_EXPONENT:
                continue
            xi = weibull(uniform(key, c + 3), w_v, 1.0)
            load = unit_load * xi * xi
        if load <= strength:
            if damage:
                d_n = damage_increment(load / strength, gamma)
                carried[DAMAGE, i, z] = 1.0 - (1.0 - carried[DAMAGE, i, z]) * (1.0 - d_n)
                if carried[DAMAGE, i, z] < 1.0:
                    continue
            else:
                continue
        x = lam * (-np.log(1.0 - uniform(key, c + 1) * below_one)) ** (1.0 / k)
        if x <= 0.0:  # u = 0 exactly: keep a positive size
            x = 1e-12
        s_new = s * x
        sizes[i, z] = s_new
        carried[STRENGTH, i, z] = weibull(uniform(key, c + 2), w_s, strength_scale(s_new, sigma_ref, s_ref, w_s))
        if quenched_xi:
            carried[IMPACT_FACTOR, i, z] = weibull(uniform(key, c + 3), w_v, 1.0)
        if damage:
            carried[DAMAGE, i, z] = 0.0
        breaks += 1
    return breaks


@njit(parallel=True, cache=True, error_model="numpy")
def crush_step(sizes, carried, speed_scale, strike_rate, dt, key, constants, quenched_xi, point_cushion, breaks,
               cushion_size):
    """One step of the law on every slot. speed_scale[i] = a_v (v'/1 m/s)^b_v and
    strike_rate[i] = v'/n at the point where slot i sits; constants: law_constants(...).
    breaks[i] (out): breaks of slot i. cushion_size (N,) m, when not empty, replaces each
    slot's own Sauter mean in the point cushion (a pooled estimate of it, say).

    Draws are counter-based (keyed by cell), so skipping one changes no other. With
    quenched ξ and no damage the load test comes first and the strike draw only for a
    cell its load can break: the result is that of drawing first, at a fraction of the
    cost once the charge has stalled. The slots are dealt round-robin to N_CHUNKS work
    units: the cells that can break crowd the slots at the impact zone, which a split
    into contiguous blocks would give to one thread."""
    n_slots = sizes.shape[0]
    # F(1) of the fragment Weibull: X is drawn from (0, F(1)) of its CDF, i.e. truncated to (0, 1)
    below_one = 1.0 - np.exp(-(1.0 / constants[FRAGMENT_SCALE]) ** constants[FRAGMENT_SHAPE])
    for unit in prange(N_CHUNKS):
        for i in range(unit, n_slots, N_CHUNKS):
            breaks[i] = _crush_slot(sizes, carried, i, speed_scale, strike_rate, dt, key, constants, quenched_xi,
                                    point_cushion, below_one, cushion_size)
