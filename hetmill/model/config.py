"""One mill run's parameters (docs/model.md): SI inside; keys that are not SI name their unit."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from hetmill.common.provenance import params_hash
from hetmill.common.ranges import out_of_range
from hetmill.model.mechanisms.crushing import CrushingParameters


# allowed Python types of each MillConfig annotation (a whole number is a float too)
_NUMBER = (int, float, np.integer, np.floating)
_FIELD_TYPES = {"int": (int, np.integer), "bool": (bool,), "str": (str,), "float": _NUMBER,
                "float | None": _NUMBER, "tuple": (tuple,), "dict": (dict,)}


@dataclass(frozen=True)
class MillConfig:
    """One mill run. SI inside; keys that are not SI name their unit."""

    M: int = 100
    seed: int = 1
    crushing: bool = True
    segregation: bool = True
    mixing: bool = True
    scheme: str = "pair"                 # swap scheme of SPEC §3
    exact_substeps: bool = True          # pair scheme: closed-form limit of the sub-steps
    p_max: float = 0.5                   # largest swap probability per (sub-)step
    swap_passes: int = 1                 # segregation + mixing passes per advection step, each Δt/n
    revolutions: float = 13.0            # used when no operating point is given
    throughput_t_per_h: float | None = None   # operating point: all three or none
    speed_rpm: float | None = None
    charge_mass_t: float | None = None        # the whole 3-D mill's charge, not the DEM slab
    output_revolutions: tuple = (0.0, 0.25, 1.0, 4.0, 13.0)
    frames_per_revolution: int = 4       # d50 field frames for the animation
    feed_size_min_mm: float = 10.0
    feed_size_max_mm: float = 250.0
    c0_per_s: float = 0.05               # segregation rate c_o (Table 3)
    mixing_l: float = 10.0               # l of Eq. 9 (Table 3)
    grate_size_mm: float = 50.0
    n_tracers: int = 12
    crushing_law: dict = field(default_factory=dict)  # `model` and CrushingParameters overrides (SI)
    operation: str = "batch"             # batch: one charge; continuous: throughput through the grate every step
    grate_open_radius_fraction: float = 0.667   # continuous: cells this far out (of R) can reach the grate (2/3)
    steady_tolerance: float = 0.02       # continuous: largest change of % passing / 100 over a residence time
    steady_age_tolerance: float = 0.02   # continuous: largest change of the hold-up's mean age over a residence time τ, in τ
    pebble_port_mm: float | None = None  # continuous: pebble ports of this size in the grate (None: none)
    pebble_port_open_fraction: float = 0.1   # continuous: share of the grate's open area in pebble ports
    product_window_residence_times: float = 2.0  # continuous: product accumulated over this many mean residence times
    max_revolutions: float = 300.0       # continuous: end of the run if it never gets steady

    RANGES = {"M": "[1, 100000]", "seed": "[0, inf)", "swap_passes": "[1, 10000]", "revolutions": "(0, 1000]",
              "frames_per_revolution": "[1, 200]", "grate_size_mm": "(0, inf)", "n_tracers": "[0, 10000]",
              "grate_open_radius_fraction": "[0, 1)", "steady_tolerance": "(0, 1]",
              "steady_age_tolerance": "(0, 1]", "pebble_port_mm": "(0, inf)", "pebble_port_open_fraction": "(0, 1]",
              "product_window_residence_times": "(0, inf)", "max_revolutions": "(0, 100000]"}

    def __post_init__(self):
        if isinstance(self.seed, (list, tuple)):
            raise ValueError(f"mill: seed must be an integer (got {self.seed!r}; for an ensemble give the run "
                             "`seeds: [...]`, which the pipeline expands)")
        for f in fields(self):  # types first: a string "0.3" or "abc" is named, not compared
            value = getattr(self, f.name)
            allowed = _FIELD_TYPES[f.type]
            if value is None and "None" in f.type:
                continue
            if isinstance(value, bool) != (allowed == (bool,)) or not isinstance(value, allowed):
                raise ValueError(f"mill: {f.name} must be {f.type.replace(' | None', ' or null')} (got {value!r})")
            if isinstance(value, (float, np.floating)) and not np.isfinite(value):
                raise ValueError(f"mill: {f.name} must be finite (got {value})")
        if self.scheme not in ("pair", "paper"):
            raise ValueError(f"mill: scheme must be 'pair' or 'paper' (got {self.scheme!r})")
        problems = out_of_range(self.__dict__, self.RANGES)
        if problems:
            raise ValueError("mill: " + "; ".join(problems))
        op = (self.throughput_t_per_h, self.speed_rpm, self.charge_mass_t)
        if any(v is not None for v in op) and not all(v is not None and v > 0 for v in op):
            raise ValueError("mill: the operating point needs throughput_t_per_h, speed_rpm and charge_mass_t, "
                             f"all positive (got {op})")
        if self.operation not in ("batch", "continuous"):
            raise ValueError(f"mill: operation must be 'batch' or 'continuous' (got {self.operation!r})")
        if self.operation == "continuous":
            if self.throughput_t_per_h is None:
                raise ValueError("mill: operation 'continuous' needs the operating point "
                                 "(throughput_t_per_h, speed_rpm, charge_mass_t)")
        if self.pebble_port_mm is not None:
            if self.operation != "continuous":
                raise ValueError("mill: pebble_port_mm is a grate of continuous operation (operation: continuous)")
            if not self.pebble_port_mm > self.grate_size_mm:
                raise ValueError(f"mill: pebble_port_mm {self.pebble_port_mm} must exceed grate_size_mm "
                                 f"{self.grate_size_mm} (the ports pass what the grate holds back)")
        if not self.revolutions > 0:
            raise ValueError(f"mill: revolutions must be positive (got {self.revolutions})")
        if not 0 < self.feed_size_min_mm <= self.feed_size_max_mm:
            raise ValueError("mill: need 0 < feed_size_min_mm <= feed_size_max_mm")
        for key in ("c0_per_s", "mixing_l"):
            value = getattr(self, key)
            if not value > 0:
                raise ValueError(f"mill: {key} must be positive (got {value})")
        if not 0 < self.p_max <= 1:
            raise ValueError(f"mill: p_max must lie in (0, 1] (got {self.p_max})")
        if not all(np.isfinite(r) and r >= 0 for r in self.output_revolutions):
            raise ValueError(f"mill: output_revolutions must be finite and non-negative (got {self.output_revolutions})")
        CrushingParameters.from_dict(self.crushing_law)  # fail early on a bad key

    @classmethod
    def from_dict(cls, values: dict) -> "MillConfig":
        known = set(cls.__dataclass_fields__)
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"mill: unknown keys {sorted(unknown)}")
        values = dict(values)
        if "output_revolutions" in values:
            revolutions = values["output_revolutions"]
            if not isinstance(revolutions, (list, tuple)) or not all(
                    isinstance(r, (int, float)) and not isinstance(r, bool) for r in revolutions):
                raise ValueError(f"mill: output_revolutions must be a list of numbers (got {revolutions!r})")
            values["output_revolutions"] = tuple(float(r) for r in revolutions)
        config = cls(**values)
        # a snapshot past the end would silently be the last state: refused from a config
        # (the Python API clips, for short benchmark runs)
        # a continuous run lasts until its product window is full, at most max_revolutions
        end = config.max_revolutions if config.operation == "continuous" else config.residence_revolutions()
        late = [r for r in config.output_revolutions if r > end * (1 + 1e-9)]
        if late:
            raise ValueError(f"mill: output_revolutions {late} lie beyond the run's {end:.6g} revolutions "
                             "(revolutions, or the operating point's residence time)")
        return config

    def residence_revolutions(self) -> float:
        """Charge mass / mass through per revolution, or the configured number."""
        if self.throughput_t_per_h is None:
            return self.revolutions
        tonnes_per_revolution = self.throughput_t_per_h / (60.0 * self.speed_rpm)
        return self.charge_mass_t / tonnes_per_revolution

    def hash(self) -> str:
        return params_hash(asdict(self))

    @classmethod
    def from_yaml(cls, path: str | Path, run: str | None = None) -> "MillConfig":
        """One run of a YAML config file, read strictly (`hetmill.common.strict_yaml`).

        Parameters
        ----------
        path : str or Path
            The pipeline config (`mill_solver:` defaults and `runs:`), or a flat file of
            MillConfig keys (one run).
        run : str, optional
            Name under `runs:`; needed when the file has more than one run.

        Returns
        -------
        MillConfig
            `mill_solver` updated by `runs.<run>` (see `resolve_run`), checked.

        Raises
        ------
        ValueError
            A key or value the model refuses, or no such run; the message names the file.
        """
        from hetmill.common import strict_yaml

        values, _ = resolve_run(strict_yaml.load(path), run)
        try:
            return cls.from_dict(values)
        except (TypeError, ValueError) as error:
            raise ValueError(f"{path}: {error}") from None


# keys of a pipeline run that are not MillConfig fields: used by workflow/rules/mill.smk only
WORKFLOW_RUN_KEYS = ("source", "target", "group", "seeds")


def resolve_run(config: dict, run: str | None) -> tuple[dict, str | None]:
    """MillConfig keys of one run and the run's `kinematics:` file (None: not given).

    Parameters
    ----------
    config : dict
        A pipeline config (`mill_solver:` defaults updated by `runs.<run>`; a run's
        `source` names the DEM mill, `target` the Snakemake target) or, without `runs:`,
        the keys of one flat run.
    run : str or None
        Name under `runs:`; None when there is exactly one.

    Returns
    -------
    tuple of (dict, str or None)
        The keys for `MillConfig.from_dict` and the `kinematics` value.
    """
    if "runs" not in config:
        values = dict(config)
        return values, values.pop("kinematics", None)
    runs = config["runs"] or {}
    if run is None:
        if len(runs) != 1:
            raise ValueError(f"the config has runs {sorted(runs)}: choose one with --run")
        run = next(iter(runs))
    if run not in runs:
        raise ValueError(f"no run {run!r} under runs: (have {sorted(runs)})")
    values = {**(config.get("mill_solver") or {}), **runs[run]}
    for workflow_key in WORKFLOW_RUN_KEYS:
        values.pop(workflow_key, None)
    return values, values.pop("kinematics", None)
