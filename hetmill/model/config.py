"""One mill run's parameters (docs/model.md): SI inside; keys that are not SI name their unit.
Each field's unit, range (or choices), default and doc are its metadata
(hetmill.common.parameters), which checks a run and generates the mill sections of the
config schema (python -m hetmill.model.schema --write)."""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from functools import cached_property
from pathlib import Path

from hetmill.common.parameters import check_fields, param
from hetmill.common.provenance import params_hash
from hetmill.model.mechanisms.crushing import DEFAULT_MODEL, LAWS, CrushingParameters

_POSITIVE = "(0, inf)"
_FRACTION = "(0, 1]"
# The random streams take the seed as a 64-bit unsigned integer (hetmill.model.rng); a larger
# integer fails inside the compiled kernels. 32 bits are far more seeds than any study runs and
# stay exact as a float (the range checks compare in float).
SEED_RANGE = "[0, 4294967295]"


@dataclass(frozen=True)
class MillConfig:
    """One mill run. SI inside; keys that are not SI name their unit."""

    M: int = param(100, range="[1, 100000]", doc="heterarchical cells per material point")
    seed: int = param(1, range=SEED_RANGE, doc="seed of the run's random streams (an unsigned 32-bit integer)")
    crushing: bool = param(True, doc="crushing on/off (docs/model.md §4)")
    segregation: bool = param(True, doc="segregation on/off")
    mixing: bool = param(True, doc="mixing on/off")
    scheme: str = param("pair", choices=("pair", "paper"), doc="swap scheme (docs/model.md §3)")
    exact_substeps: bool = param(True, doc="pair scheme: closed-form limit of the sub-steps (one draw per pair)")
    p_max: float = param(0.5, range=_FRACTION, doc="largest swap probability per sub-step")
    swap_passes: int = param(16, range="[1, 10000]",
                             doc="segregation + mixing passes per advection step, each of dt/n (a pass moves a "
                                 "cell one neighbour at most; 16: within 2 % of the converged d50 on the AG mill, "
                                 "docs/mill.md)")
    revolutions: float = param(13.0, range="(0, 1000]", doc="revolutions when no operating point is given")
    throughput_t_per_h: float | None = param(None, range=_POSITIVE, unit="t/h",
                                             doc="operating point (all three or none): throughput")
    speed_rpm: float | None = param(None, range=_POSITIVE, unit="rpm", doc="operating point: mill speed")
    charge_mass_t: float | None = param(None, range=_POSITIVE, unit="t",
                                        doc="operating point: charge of the whole 3-D mill, not the DEM slab")
    output_revolutions: tuple = param((0.0, 0.25, 1.0, 4.0, 13.0), range="[0, inf)",
                                      doc="revolutions of the PSD and d50 snapshots, within the run")
    frames_per_revolution: int = param(4, range="[1, 200]", doc="d50 animation frames per revolution")
    feed_size_min_mm: float = param(10.0, range=_POSITIVE, unit="mm",
                                    doc="smallest feed size (at most feed_size_max_mm)")
    feed_size_max_mm: float = param(250.0, range=_POSITIVE, unit="mm", doc="largest feed size")
    feed_distribution: str = param("log_uniform", choices=("log_uniform", "rosin_rammler"),
                                   doc="feed sizes (initial charge and continuous feed): log-uniform, or "
                                       "Rosin-Rammler truncated to feed_size_min_mm..feed_size_max_mm")
    feed_x63_mm: float = param(100.0, range=_POSITIVE, unit="mm",
                               doc="rosin_rammler feed: the size 63.2 % of the feed passes (untruncated)")
    feed_spread: float = param(1.0, range="(0, 10]", doc="rosin_rammler feed: the spread n")
    c0_per_s: float = param(0.05, range=_POSITIVE, unit="1/s", doc="segregation rate c_o (Table 3)")
    mixing_l: float = param(10.0, range=_POSITIVE, doc="l of Eq. 9 (Table 3), dimensionless")
    grate_size_mm: float = param(50.0, range=_POSITIVE, unit="mm", doc="grate aperture s_g")
    n_tracers: int = param(12, range="[0, 10000]", doc="tracer cells followed every step")
    crushing_law: dict = param(default_factory=dict, keys=CrushingParameters,
                               doc="the crushing law and its constants (SI; docs/crushing.md); "
                                   "Table 3 values by default")
    operation: str = param("batch", choices=("batch", "continuous"),
                           doc="batch: one charge screened at the end; continuous: the throughput through the "
                               "grate every step (docs/engineering.md)")
    grate_open_radius_fraction: float = param(0.667, range="[0, 1)",
                                              doc="continuous: cells at points at least this fraction of the "
                                                  "radius from the axis can reach the grate (2/3)")
    steady_tolerance: float = param(0.02, range=_FRACTION,
                                    doc="continuous: steady when no sieve's passing fraction changed by more "
                                        "than this over one mean residence time")
    steady_age_tolerance: float = param(0.02, range=_FRACTION,
                                        doc="continuous: and the hold-up's mean age changed by at most this many "
                                            "mean residence times over the last one")
    pebble_port_mm: float | None = param(None, range=_POSITIVE, unit="mm",
                                         doc="continuous: pebble ports of this size (above grate_size_mm) in the "
                                             "grate; their oversize leaves as a pebble stream (null: no ports)")
    pebble_port_open_fraction: float = param(0.1, range=_FRACTION,
                                             doc="continuous: share of the grate's open area in pebble ports")
    product_window_residence_times: float = param(2.0, range=_POSITIVE,
                                                  doc="continuous: product accumulated over this many mean "
                                                      "residence times once steady")
    max_revolutions: float = param(300.0, range="(0, 100000]", doc="continuous: end of a run that never gets steady")

    def __post_init__(self):
        if isinstance(self.seed, (list, tuple)):
            raise ValueError(f"mill: seed must be an integer (got {self.seed!r}; for an ensemble give the run "
                             "`seeds: [...]`, which the pipeline expands)")
        check_fields(self, "mill")
        self._check_rules()

    def _check_rules(self):
        """The rules across fields, which no field's own range can say (a config file adds
        _check_outputs_within_run)."""
        op = (self.throughput_t_per_h, self.speed_rpm, self.charge_mass_t)
        if any(v is not None for v in op) and not all(v is not None for v in op):
            raise ValueError("mill: the operating point needs throughput_t_per_h, speed_rpm and charge_mass_t, "
                             f"all three or none (got {op})")
        if self.operation == "continuous" and self.throughput_t_per_h is None:
            raise ValueError("mill: operation 'continuous' needs the operating point "
                             "(throughput_t_per_h, speed_rpm, charge_mass_t)")
        if self.pebble_port_mm is not None:
            if self.operation != "continuous":
                raise ValueError("mill: pebble_port_mm is a grate of continuous operation (operation: continuous)")
            if not self.pebble_port_mm > self.grate_size_mm:
                raise ValueError(f"mill: pebble_port_mm {self.pebble_port_mm} must exceed grate_size_mm "
                                 f"{self.grate_size_mm} (the ports pass what the grate holds back)")
        outputs = self.output_revolutions
        if any(b <= a for a, b in zip(outputs, outputs[1:])):
            raise ValueError(f"mill: output_revolutions must increase, each once (got {list(outputs)})")
        if not self.feed_size_min_mm <= self.feed_size_max_mm:
            raise ValueError(f"mill: need feed_size_min_mm <= feed_size_max_mm (got {self.feed_size_min_mm} "
                             f"and {self.feed_size_max_mm})")
        self.crushing_parameters  # parsed once, here: a bad key fails early

    def _check_outputs_within_run(self):
        """A snapshot past the end would silently be the last state: refused from a config
        (the Python API clips, for short benchmark runs). A continuous run lasts until its
        product window is full, at most max_revolutions."""
        end = self.max_revolutions if self.operation == "continuous" else self.residence_revolutions()
        late = [r for r in self.output_revolutions if r > end * (1 + 1e-9)]
        if late:
            raise ValueError(f"mill: output_revolutions {late} lie beyond the run's {end:.6g} revolutions "
                             "(revolutions, or the operating point's residence time)")

    @cached_property
    def crushing_parameters(self) -> CrushingParameters:
        """`crushing_law` parsed; its rho_m is the default unless the law sets it (crushing_parameters_for)."""
        return CrushingParameters.from_dict(self.crushing_law)

    def crushing_parameters_for(self, rho_m: float) -> CrushingParameters:
        """The law's parameters with the kinematics' rock density, unless `crushing_law` sets rho_m."""
        if "rho_m" in self.crushing_law:
            return self.crushing_parameters
        return replace(self.crushing_parameters, rho_m=rho_m)

    def with_dem_power(self, power_per_mass_w_kg: float) -> "MillConfig":
        """This config with the DEM's net power per charge mass (W/kg) given to a crushing law whose
        strikes share it (t10, strike_energy: dem_power) and that sets none itself; else unchanged."""
        p = self.crushing_parameters
        if not p.energy_budget or p.power_per_mass is not None:
            return self
        return replace(self, crushing_law={**self.crushing_law, "power_per_mass": float(power_per_mass_w_kg)})

    @property
    def grate_size_m(self) -> float:
        return self.grate_size_mm * 1e-3

    @property
    def feed_size_min_m(self) -> float:
        return self.feed_size_min_mm * 1e-3

    @property
    def feed_size_max_m(self) -> float:
        return self.feed_size_max_mm * 1e-3

    @property
    def feed(self) -> tuple:
        """(distribution, (s_lo, s_hi) m, its shape...) of the feed, for state.draw_feed."""
        size_range = (self.feed_size_min_m, self.feed_size_max_m)
        if self.feed_distribution == "rosin_rammler":
            return self.feed_distribution, size_range, self.feed_x63_mm * 1e-3, self.feed_spread
        return self.feed_distribution, size_range

    @property
    def pebble_port_m(self) -> float | None:
        """None when the grate has no pebble ports."""
        return None if self.pebble_port_mm is None else self.pebble_port_mm * 1e-3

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
        config._check_outputs_within_run()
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
        A pipeline config (`mill_solver:` defaults updated by `runs.<run>`, a nested
        section such as `crushing_law` key by key (see `run_law`); a run's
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
    defaults, spec = config.get("mill_solver") or {}, runs[run]
    if not isinstance(spec, dict) or not isinstance(defaults, dict):
        raise ValueError(f"runs.{run} and mill_solver must be mappings of keys (got {spec!r} and {defaults!r})")
    values = merged(defaults, spec)
    if isinstance(spec.get("crushing_law"), dict) and isinstance(defaults.get("crushing_law"), dict):
        values["crushing_law"] = run_law(defaults["crushing_law"], spec["crushing_law"])
    for workflow_key in WORKFLOW_RUN_KEYS:
        values.pop(workflow_key, None)
    return values, values.pop("kinematics", None)


def merged(defaults: dict, overrides: dict) -> dict:
    """defaults updated by overrides, nested sections key by key: a run's
    `crushing_law: {fragment_shape: 3}` changes that constant of the default law, not the
    whole law (a run that names another `model` still replaces the law's constants it gives)."""
    out = dict(defaults)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merged(out[key], value)
        else:
            out[key] = value
    return out


def run_law(default_law: dict, law: dict) -> dict:
    """A run's `crushing_law` over the defaults': key by key, except that a run naming another
    `model` drops the default law's own constants (protection_ratio, damage_exponent: those of
    one law only, which the other law refuses); Table 3's shared constants stay."""
    out = merged(default_law, law)
    model = law.get("model", default_law.get("model", DEFAULT_MODEL))
    if model != default_law.get("model", DEFAULT_MODEL):
        own = set(LAWS[model].constants) if model in LAWS else set()
        for name in {n for shape in LAWS.values() for n in shape.constants} - own - set(law):
            out.pop(name, None)
    return out
