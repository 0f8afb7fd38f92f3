"""The mechanisms of the time loop, in the order each step applies them (operator split,
docs/model.md §2.6): crushing at the points where the cells now sit, then segregation and
mixing as swaps on the same positions. Their carried rows are laid out in the same order.
A new mechanism: one file with a `Mechanism` subclass (hetmill.model.mechanisms.base) and
one line here."""
from __future__ import annotations

from hetmill.model.mechanisms.crushing import KineticCrushing
from hetmill.model.mechanisms.swaps import SwapTransport

MECHANISMS = [
    KineticCrushing,
    SwapTransport,
]
