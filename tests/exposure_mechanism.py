"""An example mechanism, the whole of it in one file: every cell counts the steps it has
spent at points outside half the mill radius (its exposure to the impact zone). It owns
one carried row, which rides with its cell through every swap. tests/test_mechanisms.py
registers it with one line and runs a mill with it."""
from __future__ import annotations

import numpy as np

from hetmill.model.mechanisms.base import Mechanism


class Exposure(Mechanism):
    name = "exposure"
    n_rows = 1

    def __init__(self, outer_point: np.ndarray):
        self.outer_point = outer_point  # (N,) bool: the point lies outside half the radius

    @classmethod
    def point_fields(cls, config) -> tuple[str, ...]:
        return ()

    @classmethod
    def build(cls, config, kin, graph) -> "Exposure":
        radius = np.hypot(*kin.point_xy.T)
        return cls(radius > 0.5 * radius.max())

    def initial_properties(self, sizes, rows, seed) -> None:
        rows[0] = 0.0

    def advance(self, state, history) -> None:
        outer_slot = self.outer_point[state.point_of_slot()]
        state.carried[self.rows.start, outer_slot] += 1.0
