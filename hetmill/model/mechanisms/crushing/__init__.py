"""Kinetic crushing of heterarchical cells: named laws behind one interface (SPEC §4,
docs/crushing.md).

Config: `crushing_law: {model: NAME, ...constants}`. Every law shares Table 3's
impact model (strike rate f = v'/(n s), impact stress σ = χ ρ_m (ξ a_v v'^b_v)²,
Weibull strength with its size effect, Weibull fragments) and differs in what
stops a cell from breaking:
  quenched   σ_c and ξ drawn once per cell, χ from the neighbours z ± 1: a
             survivor of its largest load survives it again (the SPEC §4 law);
  damage     the quenched law plus Tavares–King damage: every sub-critical
             impact lowers the struck cell's strength by the factor 1 − D_n;
  coordination  quenched σ_c and ξ, χ from the Sauter mean of the whole point
             (a coordination-number estimate from the point's size distribution)
             and exactly zero for a cell more than r_c times larger (embedded in
             fines): a cell stops breaking when its load is below its strength or
             when fines surround it, and sorting of the point unsettles the latter;
  annealed   ξ drawn anew at every impact, with the coordination law's cushion:
             only cushioning can stop crushing.
A law is an object with `n_properties` (carried rows, STRENGTH first), and two
methods, `initial_properties` and `crush`; the time loop knows nothing else.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hetmill.model.mechanisms.crushing.kernel import (DAMAGE, IMPACT_FACTOR, STRENGTH, crush_step,
                                                draw_properties)
from hetmill.model.rng import STREAM_CRUSH, STREAM_INIT, step_key


@dataclass(frozen=True)
class LawShape:
    """The switches of the shared kernel that make one named law."""

    quenched_xi: bool     # ξ carried (drawn with the cell) or drawn at every impact
    point_cushion: bool   # χ from the point's Sauter mean (else from z ± 1)
    constants: tuple      # the law's own constants (names of CrushingParameters fields)

    @property
    def damage(self) -> bool:
        return "damage_exponent" in self.constants

    @property
    def n_properties(self) -> int:
        return 3 if self.damage else 1 + int(self.quenched_xi)


LAWS = {
    "quenched": LawShape(quenched_xi=True, point_cushion=False, constants=()),
    "damage": LawShape(quenched_xi=True, point_cushion=False, constants=("damage_exponent",)),
    "coordination": LawShape(quenched_xi=True, point_cushion=True, constants=("protection_ratio",)),
    "annealed": LawShape(quenched_xi=False, point_cushion=True, constants=("protection_ratio",)),
}
DEFAULT_MODEL = "coordination"
# Constants that belong to some law only (the rest are Table 3's, shared by all).
_LAW_CONSTANTS = {name for shape in LAWS.values() for name in shape.constants}
# Rows of the quenched law (kept for callers that build its carried array by hand).
N_PROPERTIES = LAWS["quenched"].n_properties


# after LAWS and DEFAULT_MODEL, which the parameters read
from hetmill.model.mechanisms.crushing.parameters import CrushingParameters  # noqa: E402


class KineticCrushing:
    """One named law (parameters.model) behind the two-method interface."""

    def __init__(self, parameters: CrushingParameters, seed: int):
        self.p = parameters
        self.shape = parameters.shape
        self.n_properties = self.shape.n_properties
        self.seed = int(seed)
        self._breaks = np.zeros(0, dtype=np.int64)  # breaks per slot of the last step
        self._per_slot = np.zeros((3, 0))  # v', a_v v'^b_v and v'/n of every slot: filled anew every step

    def initial_properties(self, sizes: np.ndarray, out: np.ndarray) -> None:
        """Fill this law's rows of out (σ_c; ξ when quenched; D = 0 when damaging)."""
        p = self.p
        draw_properties(sizes, out, step_key(self.seed, 0, STREAM_INIT + 16), p.strength_reference,
                        p.reference_size, p.strength_modulus, p.velocity_modulus, self.shape.quenched_xi,
                        self.shape.damage)

    def crush(self, sizes: np.ndarray, carried: np.ndarray, fluctuating_speed: np.ndarray, dt: float,
              step: int) -> int:
        """One step on every slot; fluctuating_speed (N,) m/s is v' where each slot
        currently sits. Returns the number of breaks."""
        p, shape = self.p, self.shape
        if self._breaks.shape[0] != sizes.shape[0]:
            self._breaks = np.zeros(sizes.shape[0], dtype=np.int64)
            self._per_slot = np.zeros((3, sizes.shape[0]))
        v, speed_scale, strike_rate = self._per_slot
        np.maximum(fluctuating_speed, 0.0, out=v)
        np.power(v, p.impact_speed_exponent, out=speed_scale)
        speed_scale *= p.impact_speed_coefficient
        np.divide(v, p.free_path_ratio, out=strike_rate)
        crush_step(sizes, carried, speed_scale, strike_rate, dt, step_key(self.seed, step, STREAM_CRUSH),
                   p.rho_m, p.min_breakable_size, p.fragment_shape, p.fragment_scale, p.strength_reference,
                   p.reference_size, p.strength_modulus, p.velocity_modulus, shape.quenched_xi, shape.point_cushion,
                   p.protection_ratio if shape.point_cushion else np.inf,
                   p.damage_exponent if shape.damage else 0.0, self._breaks)
        return int(self._breaks.sum())


def make_law(values: dict, seed: int) -> KineticCrushing:
    """The law `values` (the `crushing_law:` mapping) names."""
    return KineticCrushing(CrushingParameters.from_dict(values), seed)


__all__ = ["CrushingParameters", "KineticCrushing", "LAWS", "DEFAULT_MODEL", "N_PROPERTIES", "STRENGTH",
           "IMPACT_FACTOR", "DAMAGE", "make_law"]
