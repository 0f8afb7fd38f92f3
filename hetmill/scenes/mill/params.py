"""A mill run's parameters from the `mill` section of its params file, and the
`kinematics:` file a YAML run names (the run's keys: hetmill.model.config)."""
from __future__ import annotations

from pathlib import Path

from hetmill.common.provenance import read_params
from hetmill.model.config import MillConfig, resolve_run


def read_run_params(path) -> MillConfig:
    """MillConfig of one resolved run from the `mill` section of a params file (what the
    Snakemake rule writes: the values its DAG was keyed on, `--config` overrides included)."""
    values = read_params(path, "mill")
    values.pop("kinematics", None)
    try:
        return MillConfig.from_dict(values)
    except (TypeError, ValueError) as error:
        raise ValueError(f"params file {path}: {error}") from None


def run_kinematics_file(path: str | Path, run: str | None = None) -> str | None:
    """The `kinematics:` file of one run of a YAML config (None: the run names none)."""
    from hetmill.common import strict_yaml

    return resolve_run(strict_yaml.load(path), run)[1]
