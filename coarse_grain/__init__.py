"""LIGGGHTS dumps -> time-averaged continuum fields of the mill cross-section.

    frames = iter_frames("particles.dump", columns=REQUIRED_COLUMNS)
    fields = coarse_grain(frames, MillSlab(...), CoarseGrainParams(...))
    save_fields(fields, "fields.npz");  load_fields("fields.npz")

The file contract is in docs/coarse_grain.md; definitions in fields.py.
"""
import os

# Numba's TBB threading layer (picked when Debian's libtbb is present) left
# finished processes spinning at exit on this machine; the workqueue layer was
# also the fastest measured (docs/mill.md). An explicit user setting wins.
os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")

from .dump import Frame, iter_frames, write_dump
from .fields import (CONTRACT_KEYS, REQUIRED_COLUMNS, UNITS, CoarseGrainParams, Fields, MillSlab,
                     coarse_grain, load_fields, save_fields)

__all__ = ["Frame", "iter_frames", "write_dump", "CONTRACT_KEYS", "REQUIRED_COLUMNS", "UNITS",
           "CoarseGrainParams", "Fields", "MillSlab", "coarse_grain", "load_fields", "save_fields"]
