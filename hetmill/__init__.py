"""hetmill: heterarchical stochastic model of crushing, segregation and mixing in rotary mills.

The public Python API (docs/python.md) is that of hetmill.api, loaded on first use so that
importing any part of hetmill stays cheap: load_kinematics, MillConfig, run_mill, MillRun,
LabDrumConfig, run_lab_drum, LabDrumRun.
"""
from hetmill import common  # noqa: F401  (chooses Numba's threading layer before any kernel loads)

# each public name and the module of hetmill.api that defines it
_API = {"load_kinematics": "kinematics", "MillConfig": "mill", "MillRun": "mill", "run_mill": "mill",
        "LabDrumConfig": "lab_drum", "LabDrumRun": "lab_drum", "run_lab_drum": "lab_drum"}
__all__ = sorted(_API)


def __getattr__(name: str):
    if name in _API:
        import importlib

        return getattr(importlib.import_module(f"hetmill.api.{_API[name]}"), name)
    raise AttributeError(f"module 'hetmill' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
