"""LIGGGHTS DEM of a rotating mill slab: parameters, STL shell, input file, runner, snapshot."""
from .parameters import MillParameters, critical_speed_rpm
from .prepare import prepare_run_folder, run_folder_name
from .runner import LiggghtsError, run_liggghts

__all__ = ["MillParameters", "critical_speed_rpm", "prepare_run_folder", "run_folder_name",
           "LiggghtsError", "run_liggghts"]
