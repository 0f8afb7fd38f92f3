"""The random streams: every stream the code draws from is a named constant of
hetmill.model.rng, and no two share a value (two decisions on one stream would draw
the same numbers)."""
from __future__ import annotations

from hetmill.model import rng


def test_stream_values_are_distinct():
    streams = {name: value for name, value in vars(rng).items() if name.startswith("STREAM_")}
    assert len(streams) >= 2
    by_value = {}
    for name, value in streams.items():
        by_value.setdefault(value, []).append(name)
    shared = {value: names for value, names in by_value.items() if len(names) > 1}
    assert not shared, f"streams sharing a value: {shared}"
