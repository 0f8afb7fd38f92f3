"""Own time and calls of named hetmill functions, by wrapping them for the length of a `with`."""
from __future__ import annotations

import contextlib
import importlib
import sys
import time
from collections import defaultdict


def resolve(module_name: str, name: str):
    """(holder, attribute, function) of module_name's `name` (a function or Class.method);
    a name that does not exist is an error, so a renamed kernel cannot drop out unnoticed."""
    module = importlib.import_module(module_name)
    owner, _, attribute = name.rpartition(".")
    holder = getattr(module, owner) if owner else module
    return holder, attribute, getattr(holder, attribute)


class StageTimer:
    """Own wall and CPU time and calls per label of the wrapped functions (nested calls subtracted)."""

    def __init__(self):
        self.own = defaultdict(float)
        self.own_cpu = defaultdict(float)
        self.calls = defaultdict(int)
        self._child = [[0.0, 0.0]]

    def wrap(self, function, label):
        def timed(*args, **kwargs):
            self._child.append([0.0, 0.0])
            self.calls[label] += 1
            began, began_cpu = time.perf_counter(), time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                elapsed, elapsed_cpu = time.perf_counter() - began, time.process_time() - began_cpu
                children, children_cpu = self._child.pop()
                self.own[label] += elapsed - children
                self.own_cpu[label] += elapsed_cpu - children_cpu
                self._child[-1][0] += elapsed
                self._child[-1][1] += elapsed_cpu
        return timed

    def reset(self):
        self.own.clear()
        self.own_cpu.clear()
        self.calls.clear()
        self._child = [[0.0, 0.0]]

    @contextlib.contextmanager
    def installed(self, labels: dict):
        """Wrap every (module, name) of `labels` wherever a loaded hetmill module refers to it;
        the originals are back after the `with`."""
        replaced = []
        for (module_name, name), label in labels.items():
            holder, attribute, original = resolve(module_name, name)
            timed = self.wrap(original, label)
            holders = [holder]
            if holder is sys.modules[module_name]:  # module functions are also imported by name elsewhere
                holders += [m for m in list(sys.modules.values()) if getattr(m, "__name__", "").startswith("hetmill")
                            and m is not holder and getattr(m, attribute, None) is original]
            for h in holders:
                replaced.append((h, attribute, original))
                setattr(h, attribute, timed)
        try:
            yield self
        finally:
            for h, attribute, original in reversed(replaced):
                setattr(h, attribute, original)
