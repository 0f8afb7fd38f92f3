"""Range checks of config dataclasses, written as intervals: "[1, 100000]", "(0, 1]",
"[0, inf)". The mill's parameters carry theirs in their field metadata
(hetmill.common.parameters), from which the config schema is generated; the other
dataclasses' bounds are in workflow/schemas/config.schema.yaml too
(tests/test_schema_dataclasses.py fails when the two disagree)."""
from __future__ import annotations

import math
import numbers


def interval(text: str) -> tuple[float, float, bool, bool]:
    """(low, high, low open, high open) of an interval."""
    low, high = (part.strip() for part in text.strip()[1:-1].split(","))
    return float(low), float(high), text.strip()[0] == "(", text.strip()[-1] == ")"


def inside(value, text: str) -> bool:
    """A real number (not a bool, not NaN) within the interval."""
    low, high, low_open, high_open = interval(text)
    return (isinstance(value, numbers.Real) and not isinstance(value, bool) and not math.isnan(value)
            and (low < value if low_open else low <= value) and (value < high if high_open else value <= high))


def out_of_range(values: dict, ranges: dict[str, str]) -> list[str]:
    """One message per value outside its interval (or not a finite number)."""
    return [f"{name} must lie in {bounds} (got {values[name]!r})" for name, bounds in ranges.items()
            if values[name] is not None and not inside(values[name], bounds)]
