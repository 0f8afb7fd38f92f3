"""The crushing law's parameters: Table 3 of the paper (SI) and each law's own constants
(docs/crushing.md). Every field is a config key of the same name under `crushing_law:`;
its unit, range and doc are its field metadata (hetmill.common.parameters)."""
from __future__ import annotations

from dataclasses import dataclass, fields

from hetmill.common.parameters import check_fields, param
from hetmill.model.mechanisms.crushing.laws import DEFAULT_MODEL, LAWS, ORE_KEYS, LawShape
from hetmill.model.mechanisms.crushing.ore import DEFAULT_ORE, ORES

_POSITIVE = "(0, inf)"
STRIKE_ENERGIES = ("dem_power", "kinematic")


@dataclass(frozen=True)
class CrushingParameters:
    """Table 3 of the paper (SI) and each law's own constants. Every value is a
    config key of the same name under `crushing_law:`."""

    model: str = param(DEFAULT_MODEL, choices=LAWS, doc="named crushing law (docs/crushing.md)")
    rho_m: float = param(2500.0, range=_POSITIVE, unit="kg/m3", doc="rock density; default the kinematics' value")
    free_path_ratio: float = param(0.05, range=_POSITIVE, doc="n: mean free path / grain size")
    fragment_shape: float = param(4.0, range=_POSITIVE, doc="k of the fragment-size Weibull")
    fragment_scale: float = param(1.0, range=_POSITIVE, doc="lambda of the fragment-size Weibull")
    strength_reference: float = param(50.0e3, range=_POSITIVE, unit="Pa",
                                      doc="sigma^m, strength scale at the reference size")
    reference_size: float = param(0.010, range=_POSITIVE, unit="m", doc="s^m, the reference size of the strength")
    strength_modulus: float = param(2.0, range=_POSITIVE, doc="w_s, Weibull modulus of the strength")
    velocity_modulus: float = param(6.0, range=_POSITIVE, doc="w_v, Weibull modulus of the impact speed factor xi")
    impact_speed_coefficient: float = param(1.5, range=_POSITIVE, unit="m/s", doc="a_v")
    # above 5 the impact speed a_v v'^b_v is implausible
    impact_speed_exponent: float = param(0.4, range="(0, 5]", doc="b_v")
    min_breakable_size: float = param(0.001, range=_POSITIVE, unit="m", doc="s_min: smaller cells no longer break")
    damage_exponent: float = param(5.0, range=_POSITIVE,
                                   doc="damage law: Tavares-King damage accumulation coefficient gamma")
    # below 1 a cell of the point's own Sauter size would be protected
    protection_ratio: float = param(2.0, range="[1, inf)",
                                    doc="coordination, annealed: r_c; a cell larger than r_c x its point's "
                                        "Sauter mean takes no load")
    # the t10 law (breakage from ore tests), in the tests' own units; None: the preset `ore`'s value
    ore: str = param(DEFAULT_ORE, choices=ORES, doc="t10: ore preset whose test results fill the ore keys not given")
    drop_weight_A: float | None = param(None, range="(0, 100)", unit="%",
                                        doc="t10: JK drop-weight A, the largest t10 of an impact")
    drop_weight_b: float | None = param(None, range=_POSITIVE, unit="t/kWh",
                                        doc="t10: JK drop-weight b, t10 = A (1 - exp(-b E_cs))")
    abrasion_ta: float | None = param(None, range="(0, 10]",
                                      doc="t10: JK abrasion t_a, a tenth of the tumble product's t10")
    smc_mia: float | None = param(None, range=_POSITIVE, unit="kWh/t",
                                  doc="t10: SMC M_ia, Morrell's coarse work index (energy-size lines only)")
    bond_wi: float | None = param(None, range=_POSITIVE, unit="kWh/t",
                                  doc="t10: Bond ball-mill work index (energy-size lines only; null: none)")
    tn_exponent: float = param(0.55, range=_POSITIVE,
                               doc="t10: alpha_t of t_n = 1 - (1 - t10)^((9/(n-1))^alpha_t)")
    media_exponent: float = param(1.0, range="[0, 3]",
                                  doc="t10: e_m, a striker D > s multiplies the strike's energy by (D/s)^e_m")
    abrasion_rate_factor: float = param(1.0, range="[0, inf)",
                                        doc="t10: multiplies the abrasion rate scaled from the tumble test (0: off)")
    strike_energy: str = param("dem_power", choices=STRIKE_ENERGIES,
                               doc="t10: dem_power, the strikes share the DEM's net power (their rates scaled by "
                                   "min(1, power_per_mass / their own mean power per mass)); kinematic, Table 3's "
                                   "rates whatever power they carry")
    power_per_mass: float | None = param(None, range=_POSITIVE, unit="W/kg",
                                         doc="t10, dem_power: the charge's net power per mass; null: the DEM "
                                             "run's (`hetmill mill --dem-summary`, which the pipeline gives)")

    def __post_init__(self):
        if self.model in LAWS and LAWS[self.model].appearance == "t10" and self.ore in ORES:
            preset = ORES[self.ore]
            for key in ORE_KEYS:  # a value given in the config wins over the preset's
                if getattr(self, key) is None:
                    object.__setattr__(self, key, getattr(preset, key))
        check_fields(self, "crushing_law")

    @property
    def energy_budget(self) -> bool:
        """The t10 law's strikes share the DEM's net power (strike_energy: dem_power)."""
        return self.shape.appearance == "t10" and self.strike_energy == "dem_power"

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
