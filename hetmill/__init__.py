"""hetmill: heterarchical stochastic model of crushing, segregation and mixing in rotary mills.

The public Python API (docs/python.md) is that of hetmill.api, loaded on first use so that
importing any part of hetmill stays cheap: load_kinematics, MillConfig, run_mill, MillRun,
LabDrumConfig, run_lab_drum, LabDrumRun.
"""
from hetmill import common  # noqa: F401  (chooses Numba's threading layer before any kernel loads)

__all__ = ["LabDrumConfig", "LabDrumRun", "MillConfig", "MillRun", "load_kinematics", "run_lab_drum", "run_mill"]


def __getattr__(name: str):
    if name in __all__:
        from hetmill import api

        return getattr(api, name)
    raise AttributeError(f"module 'hetmill' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
