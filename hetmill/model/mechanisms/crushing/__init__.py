"""Kinetic crushing of heterarchical cells: named laws behind one interface (docs/model.md §4,
docs/crushing.md).

Config: `crushing_law: {model: NAME, ...constants}`. Every law shares Table 3's
impact model (strike rate f = v'/(n s), impact stress σ = χ ρ_m (ξ a_v v'^b_v)²,
Weibull strength with its size effect, Weibull fragments) and differs in what
stops a cell from breaking:
  quenched   σ_c and ξ drawn once per cell, χ from the neighbours z ± 1: a
             survivor of its largest load survives it again (the docs/model.md §4 law);
  damage     the quenched law plus Tavares–King damage: every sub-critical
             impact lowers the struck cell's strength by the factor 1 − D_n;
  coordination  quenched σ_c and ξ, χ from the Sauter mean of the whole point
             (a coordination-number estimate from the point's size distribution)
             and exactly zero for a cell more than r_c times larger (embedded in
             fines): a cell stops breaking when its load is below its strength or
             when fines surround it, and sorting of the point unsettles the latter;
  annealed   ξ drawn anew at every impact, with the coordination law's cushion:
             only cushioning can stop crushing;
  t10        breakage from ore tests (kernel_ore.py): the coordination law's strikes, with
             the strike's specific energy setting the JK t10 progeny, abrasion from t_a,
             larger rocks of the point as media, and (strike_energy: dem_power) strike
             rates scaled each step so that the strikes carry no more than the DEM's net
             power.
A law is a registered `LawShape` (`register_law`): one line gives a new name to a new
combination of the kernel's switches. `KineticCrushing` runs the named law as a mechanism
of the time loop (hetmill.model.mechanisms.base): it owns the law's carried rows
(STRENGTH first) and reads v' at the points.
"""
from __future__ import annotations

import numpy as np

from hetmill.model.mechanisms.base import Mechanism
from hetmill.model.mechanisms.crushing.kernel import DAMAGE, IMPACT_FACTOR, STRENGTH, crush_step, draw_properties, law_constants
from hetmill.model.mechanisms.crushing.kernel_ore import ore_constants, ore_step, strike_power
from hetmill.model.mechanisms.crushing.laws import DEFAULT_MODEL, LAWS, LawShape, register_law
from hetmill.model.mechanisms.crushing.ore import TUMBLE_RIM_SPEED_M_S, TUMBLE_SIZE_M, TUMBLE_TIME_S, tn_from_t10
from hetmill.model.mechanisms.crushing.parameters import CrushingParameters
from hetmill.model.rng import STREAM_ABRASION, STREAM_CRUSH, STREAM_INIT_PROPERTIES, step_key

# crush()'s default cushion_size: none given, every slot's cushion from its own Sauter mean
_OWN_SAUTER_MEAN = np.zeros(0)


class KineticCrushing(Mechanism):
    """One named law (parameters.model) as a mechanism of the time loop."""

    name = "crushing"

    def __init__(self, parameters: CrushingParameters, seed: int, fluctuating_velocity: np.ndarray | None = None,
                 dt: float = 0.0):
        self.p = parameters
        self.shape = parameters.shape
        self.n_properties = self.n_rows = self.shape.n_properties
        self.seed = int(seed)
        self.fluctuating_velocity, self.dt = fluctuating_velocity, dt  # v' by point (m/s), the step (s)
        self._breaks = np.zeros(0, dtype=np.int64)  # breaks per slot of the last step
        self._per_slot = np.zeros((3, 0))  # v', a_v v'^b_v and v'/n of every slot: filled anew every step
        self._slot_speed = np.zeros(0)     # v' where each slot sits
        p, shape = parameters, self.shape
        self._constants = law_constants(p.rho_m, p.min_breakable_size, p.fragment_shape, p.fragment_scale,
                                        p.strength_reference, p.reference_size, p.strength_modulus,
                                        p.velocity_modulus, p.protection_ratio if shape.point_cushion else np.inf,
                                        p.damage_exponent if shape.damage else 0.0)
        self.ore = shape.appearance == "t10"
        self._abrasions = np.zeros(0, dtype=np.int64)  # t10 law: abraded cells per slot of the last step
        self.abraded = 0  # t10 law: abraded cells of the last step
        # t10 law, energy budget: the strikes' own mean power per mass (W/kg) at the last step and
        # the factor their rates took, min(1, power_per_mass / that)
        self.strike_power_w_kg, self.strike_rate_factor = 0.0, 1.0
        self._slot_power = np.zeros(0)
        if self.ore:
            self._constants = ore_constants(p, *abrasion_constants(p))
        if p.energy_budget and p.power_per_mass is None:
            raise ValueError("crushing_law: model t10 with strike_energy: dem_power needs the charge's net power per "
                             "mass: give power_per_mass (W/kg), run `hetmill mill` with --dem-summary, or set "
                             "strike_energy: kinematic")

    @classmethod
    def point_fields(cls, config) -> tuple[str, ...]:
        return ("fluctuating_velocity",) if config.crushing else ()

    @classmethod
    def build(cls, config, kin, graph) -> "KineticCrushing | None":
        if not config.crushing:
            return None
        return cls(config.crushing_parameters_for(kin.rho_m), config.seed,
                   kin.point_fields["fluctuating_velocity"], kin.dt)

    def advance(self, state, history) -> None:
        if self._slot_speed.shape[0] != state.sizes.shape[0]:
            self._slot_speed = np.empty(state.sizes.shape[0])
        speed = np.take(self.fluctuating_velocity, state.point_of_slot(), out=self._slot_speed)
        history.breaks[state.step] = self.crush(state.sizes, state.carried[self.rows], speed, self.dt, state.step)

    def initial_properties(self, sizes: np.ndarray, out: np.ndarray, seed: int | None = None) -> None:
        """Fill this law's rows of out (σ_c; ξ when quenched; D = 0 when damaging), drawn under
        `seed` (default: the law's own)."""
        p = self.p
        key = step_key(self.seed if seed is None else seed, 0, STREAM_INIT_PROPERTIES)
        draw_properties(sizes, out, key, p.strength_reference,
                        p.reference_size, p.strength_modulus, p.velocity_modulus, self.shape.quenched_xi,
                        self.shape.damage)

    def crush(self, sizes: np.ndarray, carried: np.ndarray, fluctuating_speed: np.ndarray, dt: float,
              step: int, cushion_size: np.ndarray = _OWN_SAUTER_MEAN) -> int:
        """One step on every slot; fluctuating_speed (N,) m/s is v' where each slot
        currently sits. Returns the number of breaks (the t10 law's abrasions included; self.abraded
        holds those of the last step). cushion_size (N,) m, laws with the point cushion only:
        the size each slot's cushion takes in place of its own Sauter mean."""
        p, shape = self.p, self.shape
        if cushion_size.shape[0] and (self.ore or not shape.point_cushion):
            raise ValueError(f"crushing law {p.model!r}: its kernel does not use a given cushion_size (the size "
                             "that replaces a point's Sauter mean in the cushion; the coordination and annealed laws' does)")
        if self._breaks.shape[0] != sizes.shape[0]:
            self._breaks = np.zeros(sizes.shape[0], dtype=np.int64)
            self._per_slot = np.zeros((3, sizes.shape[0]))
        v, speed_scale, strike_rate = self._per_slot
        np.maximum(fluctuating_speed, 0.0, out=v)
        np.power(v, p.impact_speed_exponent, out=speed_scale)
        speed_scale *= p.impact_speed_coefficient
        np.divide(v, p.free_path_ratio, out=strike_rate)
        if self.ore:
            if self._abrasions.shape[0] != sizes.shape[0]:
                self._abrasions = np.zeros(sizes.shape[0], dtype=np.int64)
                self._slot_power = np.zeros(sizes.shape[0])
            if p.energy_budget:
                self.strike_power_w_kg = strike_power(sizes, carried, speed_scale, strike_rate, self._constants,
                                                      self._slot_power)
                self.strike_rate_factor = min(1.0, p.power_per_mass / self.strike_power_w_kg) \
                    if self.strike_power_w_kg > 0.0 else 1.0
                strike_rate *= self.strike_rate_factor
            ore_step(sizes, carried, v, speed_scale, strike_rate, dt, step_key(self.seed, step, STREAM_CRUSH),
                     step_key(self.seed, step, STREAM_ABRASION), self._constants, self._breaks, self._abrasions)
            self.abraded = int(self._abrasions.sum())
            return int(self._breaks.sum()) + self.abraded  # an abraded cell is broken too: into a fine
        crush_step(sizes, carried, speed_scale, strike_rate, dt, step_key(self.seed, step, STREAM_CRUSH),
                   self._constants, shape.quenched_xi, shape.point_cushion, self._breaks, cushion_size)
        return int(self._breaks.sum())


def abrasion_constants(p: CrushingParameters) -> tuple[float, float, float]:
    """(k_a, t10 of the tumble product, its t2) of the t10 law, fractions: the abrasion rate
    r_a = k_a v'/s is the tumble test's abraded fraction t2 per test time, at the test drum's
    rim speed and rock size, scaled with v' (sliding distance) and 1/s (surface per mass),
    times abrasion_rate_factor (docs/crushing.md)."""
    t10 = 10.0 * p.abrasion_ta  # % (t_a = t10/10 of the tumble product)
    t2 = float(tn_from_t10(t10, p.tn_exponent)[1]) / 100.0
    k_a = p.abrasion_rate_factor * t2 / TUMBLE_TIME_S * TUMBLE_SIZE_M / TUMBLE_RIM_SPEED_M_S
    return k_a, t10 / 100.0, t2


def make_law(values: dict, seed: int) -> KineticCrushing:
    """The law `values` (the `crushing_law:` mapping) names."""
    return KineticCrushing(CrushingParameters.from_dict(values), seed)


__all__ = ["CrushingParameters", "KineticCrushing", "LAWS", "LawShape", "DEFAULT_MODEL", "STRENGTH", "IMPACT_FACTOR", "DAMAGE",
           "make_law", "register_law"]
