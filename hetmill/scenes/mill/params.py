"""A mill run's parameters: `mill_solver:` defaults updated by `runs.<run>` of the pipeline
config, or the `mill` section of its params file."""
from __future__ import annotations

from hetmill.common.provenance import read_params
from hetmill.model.config import MillConfig


def resolve_run(config: dict, run: str | None) -> tuple[dict, str | None]:
    """MillConfig keys of one run: `mill_solver` defaults updated by runs[run]
    (its `source` names the DEM mill, `target` the Snakemake target; `kinematics`
    a file). A file without
    `runs:` is one flat run."""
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
    for workflow_key in ("source", "target", "group", "seeds"):  # used by workflow/rules/mill.smk only
        values.pop(workflow_key, None)
    return values, values.pop("kinematics", None)


def read_run_params(path) -> MillConfig:
    """MillConfig of one resolved run from the `mill` section of a params file (what the
    Snakemake rule writes: the values its DAG was keyed on, `--config` overrides included)."""
    values = read_params(path, "mill")
    values.pop("kinematics", None)
    try:
        return MillConfig.from_dict(values)
    except (TypeError, ValueError) as error:
        raise ValueError(f"params file {path}: {error}") from None


def load_run_config(path, run: str | None = None) -> tuple[MillConfig, str | None]:
    """MillConfig of one run of a YAML file, read strictly (hetmill.common.strict_yaml)."""
    from hetmill.common import strict_yaml

    values, kinematics = resolve_run(strict_yaml.load(path), run)
    try:
        return MillConfig.from_dict(values), kinematics
    except (TypeError, ValueError) as error:
        raise ValueError(f"{path}: {error}") from None
