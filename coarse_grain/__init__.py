"""LIGGGHTS dumps -> time-averaged continuum fields of the mill cross-section.

    frames = iter_frames("particles.dump", columns=REQUIRED_COLUMNS)   # hetmill.common.dump
    fields = coarse_grain(frames, MillSlab(...), CoarseGrainParams(...))
    save_fields(fields, "fields.npz")                                   # hetmill.common.fields

The file contract is in docs/coarse_grain.md and hetmill/common/fields.py;
definitions in fields.py.
"""
import hetmill.common  # noqa: F401  (chooses Numba's threading layer before the kernels load)

from .fields import REQUIRED_COLUMNS, CoarseGrainParams, MillSlab, coarse_grain

__all__ = ["REQUIRED_COLUMNS", "CoarseGrainParams", "MillSlab", "coarse_grain"]
