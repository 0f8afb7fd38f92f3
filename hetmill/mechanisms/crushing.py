"""Kinetic crushing of heterarchical cells (SPEC §4, this project's law).

Every cell carries, besides its size s, two quenched properties drawn once
when it is created (initial state or new fragment): a strength σ_c ~
Weibull(w_s, σ^m (s/s^m)^(−3/w_s)) and an impact-speed factor ξ ~ Weibull(w_v, 1).
Per step a cell at a point with fluctuating speed v' is struck with
probability 1 − exp(−f Δt), f = v'/(n s); the impact stress is
σ = χ ρ_m (ξ a_v (v'/1 m/s)^b_v)², χ = min(1, (2 s_n/(s + s_n))²) with s_n the
harmonic mean size of the heterarchical neighbours z ± 1 (periodic in z).
It breaks when σ > σ_c: it keeps its mass, takes the size s X with
X ~ Weibull(k, λ) truncated to (0, 1), and new σ_c and ξ. Cells below s_min
no longer break.

Quenched, a survivor of a load survives it again: a point that keeps its
neighbours stops breaking once it has met its largest load (SPEC §4).

The law is one object with two methods (`initial_properties`, `crush`); the
time loop knows nothing else, so the published Part I law can replace it.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numba import njit, prange

from hetmill.rng import STREAM_CRUSH, STREAM_INIT, step_key, uniform

# Rows of the carried array that belong to the crushing law.
STRENGTH = 0        # σ_c, Pa
IMPACT_FACTOR = 1   # ξ, dimensionless
N_PROPERTIES = 2
# Uniform draws per cell and step (struck?, fragment size, new σ_c, new ξ).
_DRAWS = 4


@dataclass(frozen=True)
class CrushingParameters:
    """Table 3 of the paper (SI). Every value is a config key of the same name."""

    rho_m: float = 2500.0               # rock density, kg/m³
    free_path_ratio: float = 0.05       # n: mean free path / grain size
    fragment_shape: float = 4.0         # k of the fragment-size Weibull
    fragment_scale: float = 1.0         # λ of the fragment-size Weibull
    strength_reference: float = 50.0e3  # σ^m at s^m, Pa
    reference_size: float = 0.010       # s^m, m
    strength_modulus: float = 2.0       # w_s
    velocity_modulus: float = 6.0       # w_v
    impact_speed_coefficient: float = 1.5   # a_v, m/s
    impact_speed_exponent: float = 0.4      # b_v
    min_breakable_size: float = 0.001   # s_min, m
    redraw_impact_factor: bool = False  # per-impact alternative: ξ drawn anew at every impact

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "redraw_impact_factor":
                continue
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"crushing: {f.name} must be finite and positive (got {value})")
        if self.impact_speed_exponent > 5:
            raise ValueError(f"crushing: impact_speed_exponent b_v = {self.impact_speed_exponent} is implausible")

    @classmethod
    def from_dict(cls, values: dict) -> "CrushingParameters":
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"crushing: unknown keys {sorted(unknown)}; known: {sorted(known)}")
        return cls(**values)


@njit(inline="always", cache=True)
def _weibull(u, shape, scale):
    return scale * (-np.log(1.0 - u)) ** (1.0 / shape)


@njit(inline="always", cache=True)
def _strength_scale(s, sigma_ref, s_ref, w_s):
    return sigma_ref * (s / s_ref) ** (-3.0 / w_s)


@njit(parallel=True, cache=True)
def _draw_properties(sizes, out, key, sigma_ref, s_ref, w_s, w_v):
    n_points, n_cells = sizes.shape
    for i in prange(n_points):
        for z in range(n_cells):
            c = (i * n_cells + z) * 2
            out[STRENGTH, i, z] = _weibull(uniform(key, c), w_s, _strength_scale(sizes[i, z], sigma_ref, s_ref, w_s))
            out[IMPACT_FACTOR, i, z] = _weibull(uniform(key, c + 1), w_v, 1.0)


@njit(inline="always", cache=True)
def _impact_stress(sizes, i, z, s, impact_factor, speed_scale, rho_m):
    """σ = χ ρ_m (ξ a_v v'^b_v)² of cell (i, z) of size s, χ from its neighbours z ± 1."""
    n_cells = sizes.shape[1]
    left = sizes[i, z - 1] if z > 0 else sizes[i, n_cells - 1]
    right = sizes[i, z + 1] if z < n_cells - 1 else sizes[i, 0]
    s_n = 2.0 / (1.0 / left + 1.0 / right)
    cushion = min(1.0, (2.0 * s_n / (s + s_n)) ** 2)
    v = impact_factor * speed_scale
    return cushion * rho_m * v * v


@njit(parallel=True, cache=True)
def _crush(sizes, carried, speed_scale, strike_rate, dt, key, rho_m, s_min, k, lam, sigma_ref, s_ref,
           w_s, w_v, redraw):
    """One step of the law on every slot. speed_scale[i] = a_v (v'/1 m/s)^b_v and
    strike_rate[i] = v'/n at the point where slot i sits. Returns breaks per slot.

    Quenched ξ: the load test comes first and the strike draw only for a cell its load
    can break. Draws are counter-based (keyed by cell), so skipping one changes no
    other: the result is that of drawing first, at a fraction of the cost once the
    charge has stalled (most cells are struck every step and survive)."""
    n_slots, n_cells = sizes.shape
    breaks = np.zeros(n_slots, dtype=np.int64)
    # F(1) of the fragment Weibull: X is drawn from (0, F(1)) of its CDF, i.e. truncated to (0, 1)
    below_one = 1.0 - np.exp(-(1.0 / lam) ** k)
    for i in prange(n_slots):
        if strike_rate[i] <= 0.0:
            continue
        for z in range(n_cells):
            s = sizes[i, z]
            if s < s_min:
                continue
            # z − 1 may already have broken in this step (z runs in order: deterministic)
            if not redraw and (_impact_stress(sizes, i, z, s, carried[IMPACT_FACTOR, i, z], speed_scale[i], rho_m)
                               <= carried[STRENGTH, i, z]):
                continue
            c = (i * n_cells + z) * _DRAWS
            if uniform(key, c) >= 1.0 - np.exp(-strike_rate[i] / s * dt):
                continue
            if redraw:
                carried[IMPACT_FACTOR, i, z] = _weibull(uniform(key, c + 3), w_v, 1.0)
                if (_impact_stress(sizes, i, z, s, carried[IMPACT_FACTOR, i, z], speed_scale[i], rho_m)
                        <= carried[STRENGTH, i, z]):
                    continue
            x = lam * (-np.log(1.0 - uniform(key, c + 1) * below_one)) ** (1.0 / k)
            if x <= 0.0:  # u = 0 exactly: keep a positive size
                x = 1e-12
            s_new = s * x
            sizes[i, z] = s_new
            carried[STRENGTH, i, z] = _weibull(uniform(key, c + 2), w_s, _strength_scale(s_new, sigma_ref, s_ref, w_s))
            carried[IMPACT_FACTOR, i, z] = _weibull(uniform(key, c + 3), w_v, 1.0)
            breaks[i] += 1
    return breaks


class KineticCrushing:
    """SPEC §4 behind the two-method interface the time loop uses."""

    n_properties = N_PROPERTIES

    def __init__(self, parameters: CrushingParameters, seed: int):
        self.p = parameters
        self.seed = int(seed)

    def initial_properties(self, sizes: np.ndarray, out: np.ndarray) -> None:
        """Fill out[0:2] (σ_c, ξ) for the cells of `sizes` (drawn once, quenched)."""
        p = self.p
        _draw_properties(sizes, out, step_key(self.seed, 0, STREAM_INIT + 16), p.strength_reference,
                         p.reference_size, p.strength_modulus, p.velocity_modulus)

    def crush(self, sizes: np.ndarray, carried: np.ndarray, fluctuating_speed: np.ndarray, dt: float,
              step: int) -> int:
        """One step on every slot; fluctuating_speed (N,) m/s is v' where each slot
        currently sits. carried[0:2] are this law's rows. Returns the number of breaks."""
        p = self.p
        v = np.ascontiguousarray(np.maximum(fluctuating_speed, 0.0))
        speed_scale = p.impact_speed_coefficient * v ** p.impact_speed_exponent
        breaks = _crush(sizes, carried, speed_scale, v / p.free_path_ratio, dt,
                        step_key(self.seed, step, STREAM_CRUSH), p.rho_m, p.min_breakable_size,
                        p.fragment_shape, p.fragment_scale, p.strength_reference, p.reference_size,
                        p.strength_modulus, p.velocity_modulus, p.redraw_impact_factor)
        return int(breaks.sum())
