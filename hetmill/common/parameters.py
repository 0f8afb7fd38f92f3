"""Config parameters declared once, as dataclass fields.

`param(default, unit=..., range="[1, 100000]", doc=..., choices=...)` is a
`dataclasses.field` whose metadata holds the parameter's unit, allowed interval
(hetmill.common.ranges notation) or choices and a one-line doc. From that
metadata `check_fields` validates an instance (type from the annotation,
finiteness, choices, range) and `schema_properties` writes the JSON-schema
properties of the same fields, so the config schema and the dataclass cannot
disagree (hetmill.model.schema generates the mill sections of
workflow/schemas/config.schema.yaml from it).

Annotations are one of int, float, bool, str, tuple (of numbers, each in the
range), dict (a mapping; `keys=` names the dataclass whose fields are its keys),
optionally `| None`.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from hetmill.common.ranges import inside, interval

_NUMBER = (int, float, np.integer, np.floating)
# annotation -> (accepted Python types, JSON-schema type); a whole number is a float too
_TYPES = {"int": ((int, np.integer), "integer"), "float": (_NUMBER, "number"), "bool": ((bool,), "boolean"),
          "str": ((str,), "string"), "tuple": ((tuple,), "array"), "dict": ((dict,), "object")}


def param(default=dataclasses.MISSING, *, doc: str, unit: str | None = None, range: str | None = None,
          choices: tuple | Mapping | None = None, keys: type | None = None, default_factory=dataclasses.MISSING):
    """A dataclass field with its unit, range (or choices) and doc in the metadata. choices
    may be a registry (a mapping whose keys are the choices), read when a value is checked,
    so a name registered later is a valid choice."""
    if choices is not None and not isinstance(choices, Mapping):
        choices = tuple(choices)
    metadata = {"doc": doc, "unit": unit, "range": range, "choices": choices, "keys": keys}
    return dataclasses.field(default=default, default_factory=default_factory, metadata=metadata)


def _annotation(f: dataclasses.Field) -> tuple[str, bool]:
    """(base type, None allowed) of a field's annotation."""
    parts = [part.strip() for part in str(f.type).split("|")]
    base = [part for part in parts if part != "None"]
    if len(base) != 1 or base[0] not in _TYPES:
        raise TypeError(f"{f.name}: annotation {f.type!r} is none of {sorted(_TYPES)} (optionally | None)")
    return base[0], "None" in parts


def field_problem(f: dataclasses.Field, value) -> str | None:
    """What is wrong with `value` for field f, naming the key, the value and what is allowed; None if nothing."""
    base, optional = _annotation(f)
    meta = f.metadata
    if value is None and optional:
        return None
    allowed = _TYPES[base][0]
    if isinstance(value, bool) != (base == "bool") or not isinstance(value, allowed):
        return f"{f.name} must be {base}{' or null' if optional else ''} (got {value!r})"
    if base == "float" and not math.isfinite(value):
        return f"{f.name} must be finite (got {value})"
    if meta.get("choices") and value not in meta["choices"]:
        return f"{f.name} must be one of {list(meta['choices'])} (got {value!r})"
    bounds = meta.get("range")
    if base == "tuple":
        if not all(inside(v, bounds or "(-inf, inf)") and math.isfinite(v) for v in value):
            return f"{f.name} must be finite numbers{f', each in {bounds}' if bounds else ''} (got {list(value)})"
    elif bounds is not None and not inside(value, bounds):
        return f"{f.name} must lie in {bounds} (got {value!r})"
    return None


def check_fields(instance, section: str) -> None:
    """Validate every field of a dataclass instance from its metadata; the first problem is a
    ValueError `section: key must ... (got value)`."""
    for f in dataclasses.fields(instance):
        problem = field_problem(f, getattr(instance, f.name))
        if problem:
            raise ValueError(f"{section}: {problem}")


def _bounds(text: str) -> dict:
    low, high, low_open, high_open = interval(text)
    bounds = {}
    if math.isfinite(low):
        bounds["exclusiveMinimum" if low_open else "minimum"] = _plain(low)
    if math.isfinite(high):
        bounds["exclusiveMaximum" if high_open else "maximum"] = _plain(high)
    return bounds


def _plain(number: float):
    """An integral bound as an int (the schema reads `minimum: 1`, not 1.0)."""
    return int(number) if number.is_integer() else number


def schema_property(f: dataclasses.Field) -> dict:
    """The JSON-schema property of one field."""
    base, optional = _annotation(f)
    meta = f.metadata
    bounds = _bounds(meta["range"]) if meta.get("range") else {}
    if meta.get("choices"):
        prop = {"enum": list(meta["choices"])}
    elif base == "tuple":
        prop = {"type": "array", "items": {"type": "number", **bounds}}
    elif base == "dict" and meta.get("keys") is not None:
        prop = {"type": "object", "additionalProperties": False, "properties": schema_properties(meta["keys"])}
    else:
        kind = _TYPES[base][1]
        prop = {"type": [kind, "null"] if optional else kind, **bounds}
    unit = meta.get("unit")
    prop["description"] = f"{meta['doc']} [{unit}]" if unit else meta["doc"]
    return prop


def schema_properties(cls) -> dict:
    """{key: JSON-schema property} of every field of a dataclass declared with `param`."""
    return {f.name: schema_property(f) for f in dataclasses.fields(cls)}
