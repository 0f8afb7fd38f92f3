"""The named crushing laws: each a set of switches of the one crushing kernel
(hetmill.model.mechanisms.crushing.kernel), registered by name (docs/crushing.md,
docs/extending.md)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LawShape:
    """The switches of the shared kernel that make one named law."""

    quenched_xi: bool     # ξ carried (drawn with the cell) or drawn at every impact
    point_cushion: bool   # χ from the point's Sauter mean (else from z ± 1)
    constants: tuple      # the law's own constants (names of CrushingParameters fields)
    appearance: str = "weibull"  # fragments: Table 3's s X, X ~ Weibull; or "t10", the ore tests' progeny

    @property
    def damage(self) -> bool:
        return "damage_exponent" in self.constants

    @property
    def n_properties(self) -> int:
        return 3 if self.damage else 1 + int(self.quenched_xi)


# the ore's test results: filled from the `ore` preset where the config gives none
ORE_KEYS = ("drop_weight_A", "drop_weight_b", "abrasion_ta", "smc_mia", "bond_wi")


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
# breakage from ore tests (kernel_ore.py): the coordination law's strikes, cushion and strengths,
# the JK t10 progeny, abrasion from t_a, the energy of larger rocks as media, and strikes that
# share the DEM's net power
register_law("t10", LawShape(quenched_xi=True, point_cushion=True,
                             constants=("protection_ratio", "ore", *ORE_KEYS, "tn_exponent", "media_exponent",
                                        "abrasion_rate_factor", "strike_energy", "power_per_mass"),
                             appearance="t10"))
DEFAULT_MODEL = "coordination"
