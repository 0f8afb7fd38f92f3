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
             only cushioning can stop crushing.
A law is a registered `LawShape` (`register_law`): one line gives a new name to a new
combination of the kernel's switches. `KineticCrushing` runs the named law as a mechanism
of the time loop (hetmill.model.mechanisms.base): it owns the law's carried rows
(STRENGTH first) and reads v' at the points.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from hetmill.model.mechanisms.base import Mechanism
from hetmill.model.mechanisms.crushing.kernel import (DAMAGE, IMPACT_FACTOR, STRENGTH, crush_step,
                                                      draw_properties, law_constants)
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


LAWS: dict[str, LawShape] = {}


def register_law(name: str, shape: LawShape) -> None:
    """Make `crushing_law: {model: name}` run the kernel with `shape`'s switches."""
    if name in LAWS:
        raise ValueError(f"crushing law {name!r} is registered already")
    LAWS[name] = shape


register_law("quenched", LawShape(quenched_xi=True, point_cushion=False, constants=()))
register_law("damage", LawShape(quenched_xi=True, point_cushion=False, constants=("damage_exponent",)))
register_law("coordination", LawShape(quenched_xi=True, point_cushion=True, constants=("protection_ratio",)))
register_law("annealed", LawShape(quenched_xi=False, point_cushion=True, constants=("protection_ratio",)))
DEFAULT_MODEL = "coordination"


@dataclass(frozen=True)
class CrushingParameters:
    """Table 3 of the paper (SI) and each law's own constants. Every value is a
    config key of the same name under `crushing_law:`."""

    model: str = DEFAULT_MODEL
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
    damage_exponent: float = 5.0        # damage: Tavares–King γ (D_n ∝ e^(2γ/5))
    protection_ratio: float = 2.0       # coordination, annealed: r_c, χ = 0 for s > r_c × Sauter mean

    def __post_init__(self):
        if self.model not in LAWS:
            raise ValueError(f"crushing_law: model must be one of {sorted(LAWS)} (got {self.model!r})")
        for f in fields(self):
            if f.name == "model":
                continue
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float, np.number)) and np.isfinite(value) and value > 0):
                raise ValueError(f"crushing_law: {f.name} must be finite and positive (got {value!r})")
        if self.impact_speed_exponent > 5:
            raise ValueError(f"crushing_law: impact_speed_exponent b_v = {self.impact_speed_exponent} is implausible")
        if self.protection_ratio < 1:
            raise ValueError(f"crushing_law: protection_ratio r_c must be at least 1 (got {self.protection_ratio}); "
                             "below 1 a cell of the point's own Sauter size would be protected")

    @property
    def shape(self) -> LawShape:
        return LAWS[self.model]

    @classmethod
    def from_dict(cls, values: dict) -> "CrushingParameters":
        """Validated: unknown keys, and a law constant given to a law that has no use for it."""
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"crushing_law: unknown keys {sorted(unknown)}; known: {sorted(known)}")
        model = values.get("model", DEFAULT_MODEL)
        if model in LAWS:
            law_constants = {name for shape in LAWS.values() for name in shape.constants}  # the rest are Table 3's
            foreign = (set(values) & law_constants) - set(LAWS[model].constants)
            if foreign:
                raise ValueError(f"crushing_law: {sorted(foreign)} not used by model {model!r} "
                                 f"(its own constants: {list(LAWS[model].constants) or 'none'})")
        return cls(**values)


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

    @classmethod
    def point_fields(cls, config) -> tuple[str, ...]:
        return ("fluctuating_velocity",) if config.crushing else ()

    @classmethod
    def build(cls, config, kin, graph) -> "KineticCrushing | None":
        if not config.crushing:
            return None
        return cls(CrushingParameters.from_dict({"rho_m": kin.rho_m, **config.crushing_law}), config.seed,
                   kin.point_fields["fluctuating_velocity"], kin.dt)

    def advance(self, state, history) -> None:
        if self._slot_speed.shape[0] != state.sizes.shape[0]:
            self._slot_speed = np.empty(state.sizes.shape[0])
        speed = np.take(self.fluctuating_velocity, state.point_of_slot(), out=self._slot_speed)
        history.breaks[state.step] = self.crush(state.sizes, state.carried[self.rows], speed, self.dt, state.step)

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
                   self._constants, shape.quenched_xi, shape.point_cushion, self._breaks)
        return int(self._breaks.sum())


def make_law(values: dict, seed: int) -> KineticCrushing:
    """The law `values` (the `crushing_law:` mapping) names."""
    return KineticCrushing(CrushingParameters.from_dict(values), seed)


__all__ = ["CrushingParameters", "KineticCrushing", "LAWS", "DEFAULT_MODEL", "STRENGTH", "IMPACT_FACTOR", "DAMAGE",
           "make_law", "register_law"]
