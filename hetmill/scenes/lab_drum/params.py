"""A lab drum's parameters: `lab_scenes.<scene>` of the pipeline config without the
workflow's lists, or the `lab_drum` section of its params file."""
from __future__ import annotations

from pathlib import Path

from hetmill.common.provenance import read_params
from hetmill.scenes.lab_drum.run import LabDrumConfig

# keys of config `lab_scenes.<scene>` that are not LabDrumConfig fields (the workflow's lists)
WORKFLOW_KEYS = ("drum", "M", "paper_M", "seeds", "sweep", "sweep_M", "calibration")
SHARED_KEYS = ("sample_bins", "index_per_revolution")


def scene_config(config: dict, scene: str, **overrides) -> LabDrumConfig:
    """LabDrumConfig of `scene` from the pipeline config's `lab_scenes:` section, M the
    first of its list unless overridden; None overrides are ignored."""
    section = config.get("lab_scenes")
    if not section or scene not in section:
        raise ValueError(f"config: no lab_scenes.{scene} section")
    values = {k: v for k, v in section[scene].items() if k not in WORKFLOW_KEYS}
    values.update({k: section[k] for k in SHARED_KEYS if k in section})
    values["M"] = section[scene].get("M", [1])[0]
    values.update({k: v for k, v in overrides.items() if v is not None})
    try:
        return LabDrumConfig.from_dict({"scene": scene, **values})
    except TypeError as error:
        raise ValueError(f"lab_scenes.{scene}: {error}") from None


def load_scene_config(path, scene: str, **overrides) -> tuple[LabDrumConfig, dict]:
    """(LabDrumConfig, the scene's section) from a YAML file."""
    from hetmill.common import strict_yaml

    path = Path(path)
    config = strict_yaml.load(path)
    try:
        return scene_config(config, scene, **overrides), config["lab_scenes"][scene]
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


def read_lab_drum_params(path) -> LabDrumConfig:
    """LabDrumConfig of the `lab_drum` section of a params file (resolved by the rule)."""
    try:
        return LabDrumConfig.from_dict(read_params(path, "lab_drum"))
    except TypeError as error:
        raise ValueError(f"params file {path}: {error}") from None
