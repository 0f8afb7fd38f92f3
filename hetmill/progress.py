"""A dependency-free progress line for long work (stderr, one line, redrawn)."""
from __future__ import annotations

import sys
import time


class Progress:
    """`with Progress(total, "label") as bar: bar.update(k)` prints `label  k/total  pct  eta`."""

    def __init__(self, total: float, label: str, stream=None, min_interval_s: float = 0.5):
        self.total = float(total)
        self.label = label
        self.stream = stream or sys.stderr
        self.min_interval_s = min_interval_s
        self._start = time.perf_counter()
        self._last_draw = -1.0
        self.done = 0.0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._draw(force=True)
        self.stream.write("\n")
        self.stream.flush()

    def update(self, done: float):
        self.done = float(done)
        self._draw()

    def _draw(self, force: bool = False):
        now = time.perf_counter()
        if not force and now - self._last_draw < self.min_interval_s:
            return
        self._last_draw = now
        elapsed = now - self._start
        fraction = self.done / self.total if self.total > 0 else 1.0
        eta = elapsed * (1 - fraction) / fraction if fraction > 0 else float("nan")
        self.stream.write(f"\r{self.label}  {self.done:.6g}/{self.total:.6g}  "
                          f"{100 * fraction:5.1f}%  elapsed {elapsed:6.1f} s  eta {eta:6.1f} s")
        self.stream.flush()
