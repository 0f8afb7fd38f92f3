"""The config schema (workflow/schemas/config.schema.yaml) and the config dataclasses
agree: every key of a section is a field of its dataclass and back; the types match;
every bound the schema puts on a number is the bound the dataclass enforces (the
value at the bound and one just past it are tried on both); the defaults of
config/config.yaml, the shipped defaults file, are the dataclasses' defaults. The mill
sections are generated from the MillConfig and CrushingParameters field metadata
(hetmill.model.schema): the committed schema must be what the metadata gives."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jsonschema
import pytest
import yaml

from coarse_grain.fields import CoarseGrainParams
from hetmill.common.parameters import param
from hetmill.kinematics.drum import DrumParameters
from hetmill.model.config import MillConfig
from hetmill.model.mechanisms.crushing import CrushingParameters
from hetmill.model.schema import SCHEMA_PATH, generated_block, mill_solver_keys, with_generated_block
from hetmill.scenes.lab_drum.params import SHARED_KEYS, WORKFLOW_KEYS
from hetmill.scenes.lab_drum.run import LabDrumConfig

REPO = Path(__file__).resolve().parents[1]
SCHEMA = yaml.safe_load((REPO / "workflow" / "schemas" / "config.schema.yaml").read_text())
DEFAULTS = yaml.safe_load((REPO / "config" / "config.yaml").read_text())


# A valid drum (the mixing drum of config.yaml, SI) for the probes of the fields it does not set;
# the config's grain_size_mm is the dataclass's grain_size in m (converted at the edge).
_DRUM = DEFAULTS["lab_drums"]["mixing_drum"]
DRUM = {"diameter": _DRUM["diameter"], "speed_rpm": _DRUM["speed_rpm"], "fill_fraction": _DRUM["fill_fraction"],
        "repose_angle_deg": _DRUM["repose_angle_deg"], "grain_size": _DRUM["grain_size_mm"] * 1e-3,
        "particle_density": _DRUM["particle_density"]}
RENAMED = {(DrumParameters, "grain_size_mm"): ("grain_size", 1e-3)}


def _field(cls, key):
    """(dataclass field name, factor from the config value to the field's) of a config key."""
    return RENAMED.get((cls, key), (key, 1.0))


def _resolved(node):
    """A schema node with its `$ref` (mill_solver and each run: $defs/mill_solver_keys) merged in."""
    if "$ref" not in node:
        return node
    target = SCHEMA
    for part in node["$ref"].removeprefix("#/").split("/"):
        target = target[part]
    return {**target, **node, "properties": {**target.get("properties", {}), **node.get("properties", {})}}


def _section(path):
    node = SCHEMA
    for key in path:
        node = _resolved(node["properties"][key] if key != "*" else node["additionalProperties"])
    return node["properties"]


# (name, schema path, dataclass, fixed arguments, keys of the section that are not fields, defaults in config.yaml)
SECTIONS = [
    ("mill_solver", ("mill_solver",), MillConfig, {}, (), DEFAULTS["mill_solver"]),
    ("mill_solver.crushing_law", ("mill_solver", "crushing_law"), CrushingParameters, {}, (),
     DEFAULTS["mill_solver"]["crushing_law"]),
    ("coarse_grain", ("coarse_grain",), CoarseGrainParams, {}, (), DEFAULTS["coarse_grain"]),
    ("lab_scenes.mixing", ("lab_scenes", "mixing"), LabDrumConfig, {"scene": "mixing"}, WORKFLOW_KEYS, None),
    ("lab_scenes.segregation", ("lab_scenes", "segregation"), LabDrumConfig, {"scene": "segregation"},
     WORKFLOW_KEYS, None),
    ("lab_drums.*", ("lab_drums", "*"), DrumParameters, dict(DRUM), ("n_streamlines", "steps_per_revolution"),
     DEFAULTS["lab_drums"]["mixing_drum"]),
]
IDS = [s[0] for s in SECTIONS]
# Fields a section does not set: the scene name comes from the section's name; the
# shared lab-scene keys sit one level up (lab_scenes.sample_bins, scenes.SHARED_KEYS).
# M and seed come from the workflow's lists (lab_scenes.<scene>.M, seeds). stress_includes_kinetic
# is a property of the DEM input script, not a choice of the config.
NOT_IN_SECTION = {LabDrumConfig: {"scene", "M", "seed", *SHARED_KEYS}, CoarseGrainParams: {"stress_includes_kinetic"}}
TYPES = {"integer": {"int"}, "number": {"float"}, "boolean": {"bool"}, "string": {"str"}, "array": {"tuple"},
         "object": {"dict"}, "null": {"None"}}


def fields_of(cls) -> dict:
    return {f.name: f for f in dataclasses.fields(cls)}


def schema_types(prop: dict) -> set:
    if "enum" in prop or "const" in prop:
        return {"str"}
    if "oneOf" in prop:
        return set().union(*(schema_types(p) for p in prop["oneOf"]))
    kinds = prop["type"] if isinstance(prop["type"], list) else [prop["type"]]
    return set().union(*(TYPES[k] for k in kinds))


def annotation_types(field) -> set:
    """The annotation's types; `None` of an optional field (default None: the key is left out) dropped."""
    types = {part.strip() for part in str(field.type).split("|")}
    return types - {"None"} if field.default is None else types


def accepts(cls, fixed, key, value) -> bool:
    name, factor = _field(cls, key)
    try:
        cls(**{**fixed, name: value * factor if factor != 1.0 else value})
    except (ValueError, TypeError):
        return False
    return True


def schema_accepts(prop, value) -> bool:
    try:
        jsonschema.validate(value, prop)
    except jsonschema.ValidationError:
        return False
    return True


@pytest.mark.parametrize("name, path, cls, fixed, workflow_keys, defaults", SECTIONS, ids=IDS)
def test_keys_are_fields_and_fields_are_keys(name, path, cls, fixed, workflow_keys, defaults):
    keys = {_field(cls, k)[0] for k in _section(path)} - set(workflow_keys)
    fields = set(fields_of(cls)) - NOT_IN_SECTION.get(cls, set())
    assert keys - fields == set(), f"{name}: schema keys without a {cls.__name__} field"
    assert fields - keys == set(), f"{name}: {cls.__name__} fields the schema does not know"


@pytest.mark.parametrize("name, path, cls, fixed, workflow_keys, defaults", SECTIONS, ids=IDS)
def test_types_agree(name, path, cls, fixed, workflow_keys, defaults):
    fields = fields_of(cls)
    for key, prop in _section(path).items():
        if key in workflow_keys:
            continue
        field = fields[_field(cls, key)[0]]
        declared = annotation_types(field)
        expected = schema_types(prop) - ({"None"} if field.default is None else set())
        assert declared == expected, f"{name}.{key}: schema {sorted(expected)}, {cls.__name__} {sorted(declared)}"


def bound_probes(prop: dict):
    """(value, the schema accepts it) at and just past each bound of a number or integer key."""
    integer = prop.get("type") == "integer"
    step = (lambda v, s: v + s) if integer else (lambda v, s: v + s * max(abs(v), 1.0) * 1e-9)
    for keyword, outward in (("minimum", -1), ("maximum", 1), ("exclusiveMinimum", -1), ("exclusiveMaximum", 1)):
        if keyword in prop:
            bound = prop[keyword]
            yield bound, not keyword.startswith("exclusive")
            yield step(bound, outward if not keyword.startswith("exclusive") else -outward), \
                keyword.startswith("exclusive")


# Cross-field rules the bound probe must satisfy on the other fields (the dataclass checks them too):
CONTEXT = {
    (MillConfig, "revolutions"): {"output_revolutions": (0.0,)},
    (MillConfig, "feed_size_min_mm"): {"feed_size_max_mm": 1e9},
    (MillConfig, "feed_size_max_mm"): {"feed_size_min_mm": 1e-9},
    (LabDrumConfig, "revolutions"): {"output_revolutions": (0.0,)},
    # the operating point is all three or none
    (MillConfig, "throughput_t_per_h"): {"speed_rpm": 1.0, "charge_mass_t": 1.0},
    (MillConfig, "speed_rpm"): {"throughput_t_per_h": 1.0, "charge_mass_t": 1.0},
    (MillConfig, "charge_mass_t"): {"throughput_t_per_h": 1.0, "speed_rpm": 1.0},
    (DrumParameters, "diameter"): {"grain_size": 1e-12},   # grains below a tenth of the diameter
    # pebble ports: continuous operation only, and larger than the grate aperture
    (MillConfig, "pebble_port_mm"): {"operation": "continuous", "throughput_t_per_h": 1.0, "speed_rpm": 1.0,
                                     "charge_mass_t": 1.0, "grate_size_mm": 1e-12},
}


@pytest.mark.parametrize("name, path, cls, fixed, workflow_keys, defaults", SECTIONS, ids=IDS)
def test_bounds_agree(name, path, cls, fixed, workflow_keys, defaults):
    disagreements = []
    for key, prop in _section(path).items():
        if key in workflow_keys or "type" not in prop or "number" not in str(prop["type"]) and prop["type"] != "integer":
            continue
        context = {**fixed, **CONTEXT.get((cls, key), {})}
        for value, schema_says in bound_probes(prop):
            assert schema_accepts(prop, value) == schema_says
            if accepts(cls, context, key, value) != schema_says:
                disagreements.append(f"{name}.{key} = {value!r}: the schema {'accepts' if schema_says else 'refuses'} "
                                     f"it, {cls.__name__} does not")
    assert not disagreements, "\n".join(disagreements)


@pytest.mark.parametrize("name, path, cls, fixed, workflow_keys, defaults", [s for s in SECTIONS if s[5]],
                         ids=[s[0] for s in SECTIONS if s[5]])
def test_shipped_defaults_are_the_dataclass_defaults(name, path, cls, fixed, workflow_keys, defaults):
    fields = fields_of(cls)
    for key, value in defaults.items():
        if key in workflow_keys:
            continue
        field = fields[_field(cls, key)[0]]
        if field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            continue  # a required field: every config gives it
        default = field.default if field.default is not dataclasses.MISSING else field.default_factory()
        if isinstance(value, dict):
            continue  # a nested section, checked as its own section
        if isinstance(default, tuple):
            value = tuple(value)
        assert value == default or (isinstance(value, float) and math.isclose(value, default)), \
            f"config/config.yaml {name}.{key} = {value!r}, {cls.__name__}.{key} defaults to {default!r}"


def test_the_bound_check_sees_a_disagreement():
    """A schema minimum of 0 on a field the dataclass requires positive is reported."""
    assert schema_accepts({"type": "number", "minimum": 0}, 0)
    assert not accepts(MillConfig, {}, "mixing_l", 0.0)


def test_the_committed_schema_is_the_generated_one():
    text = SCHEMA_PATH.read_text()
    assert with_generated_block(text, generated_block()) == text, \
        f"{SCHEMA_PATH} is stale: run python -m hetmill.model.schema --write"


def test_a_key_added_to_the_metadata_is_in_the_schema_and_checked():
    """A new field declared with param() appears in the generated schema, typed, bounded and
    described, and the dataclass enforces the same range."""
    extended = dataclasses.make_dataclass(
        "ExtendedMillConfig", [("liner_wear_mm", "float", param(3.0, unit="mm", range="[0, 100]", doc="liner wear"))],
        bases=(MillConfig,), frozen=True)
    prop = {"type": "number", "minimum": 0, "maximum": 100, "description": "liner wear [mm]"}
    assert mill_solver_keys(extended)["properties"]["liner_wear_mm"] == prop
    assert "      liner_wear_mm: {type: number, minimum: 0, maximum: 100, description: 'liner wear [mm]'}\n" \
        in generated_block(extended)
    assert "liner_wear_mm" not in generated_block()
    with pytest.raises(ValueError, match=r"mill: liner_wear_mm must lie in \[0, 100\] \(got 101.0\)"):
        extended(liner_wear_mm=101.0)
