"""hetmill from Python (docs/python.md): load a kinematics, run a mill or a lab drum, look at
the results in memory (pandas, xarray) or write the files the `hetmill` command writes.

    import hetmill
    kin = hetmill.load_kinematics("results/kinematics/ag_mill-.../kinematics.npz")
    config = hetmill.MillConfig.from_yaml("config/config.yaml", run="ag_batch")
    run = hetmill.run_mill(kin, config)
    run.psd(); run.d50_field(); run.engineering(); run.write("my_run")

`hetmill mill` and `hetmill lab-drum` (hetmill.cli) call these same functions.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from hetmill.kinematics.pipeline import KinematicsResult
from hetmill.model.config import MillConfig
from hetmill.model.solver import MillResult
from hetmill.model.solver import run_mill as solve_mill
from hetmill.scenes.lab_drum.run import LabDrumConfig, LabDrumResult
from hetmill.scenes.lab_drum.run import run_lab_drum as solve_lab_drum

if TYPE_CHECKING:
    import pandas as pd
    import xarray as xr

__all__ = ["LabDrumConfig", "LabDrumRun", "MillConfig", "MillRun", "load_kinematics", "run_lab_drum", "run_mill"]

Kinematics = KinematicsResult | str | Path


def load_kinematics(path: str | Path) -> KinematicsResult:
    """Read a kinematics.npz (the kinematics stage's output) and check it.

    Parameters
    ----------
    path : str or Path
        A kinematics.npz, e.g. ``results/kinematics/<source>-<hash>/kinematics.npz``.

    Returns
    -------
    KinematicsResult
        Streamlines, equal-mass material points, their Voronoi cells and point fields.

    Raises
    ------
    ValueError
        The file is missing, of another kind, corrupt (checksum), or holds values the
        solver cannot use; the message names the file and what is wrong.
    """
    return KinematicsResult.load(path)


def _kinematics(kinematics: Kinematics) -> tuple[KinematicsResult, str]:
    """(the kinematics, the file it came from: '' for one in memory)."""
    if isinstance(kinematics, KinematicsResult):
        return kinematics, ""
    return load_kinematics(kinematics), str(kinematics)


@dataclass
class MillRun:
    """One finished mill run: the solver's result and what the outputs need besides it.

    Attributes
    ----------
    result : MillResult
        Final state and history (hetmill.model.solver).
    wall_s : float
        Wall time of the run, s (summary.json's wall_s_loop).
    kinematics_path : str
        The kinematics file the run read ('' when given in memory), recorded in run.json.
    """

    result: MillResult
    wall_s: float
    kinematics_path: str = ""

    @property
    def config(self) -> MillConfig:
        return self.result.config

    def psd(self) -> pd.DataFrame:
        """Whole-mill PSD (psd.csv): mass fraction finer than ``size_mm`` at every output
        revolution (``finer_rev_<revolution>``) and for the grate product (``finer_product``)."""
        from hetmill.scenes.mill.output import psd_table

        return psd_table(self.result)

    def d50_field(self) -> xr.Dataset:
        """Size percentiles of every material point (d50_field.nc).

        Returns
        -------
        xarray.Dataset
            ``d10_mm``, ``d50_mm``, ``d80_mm`` over (point, revolution); ``mill_d50_mm``
            (whole mill) over revolution; coordinates ``x``, ``y`` (m), ``streamline`` and
            ``time_s``.
        """
        from hetmill.scenes.mill.output import d50_dataset

        return d50_dataset(self.result)

    def summary(self, power_kw: float | None = None) -> dict:
        """summary.json: d50 of charge and product, inner and outer d50, counts, timings and
        the engineering record; power_kw: the mill's net power (DEM), for E and W_io."""
        from hetmill.scenes.mill.output import summary

        return summary(self.result, self.wall_s, power_kw)

    def engineering(self, power_kw: float | None = None, run: str = "") -> pd.DataFrame:
        """The one-row table of engineering.csv: F80, P80, P50, Rosin–Rammler fit, net power,
        specific energy and work index (these two need power_kw, the mill's net power in kW)."""
        from hetmill.scenes.mill.output import engineering_table

        return engineering_table(self.summary(power_kw), run)

    def write(self, folder: str | Path, *, run: str | None = None, power_kw: float | None = None,
              animation: bool = True) -> dict:
        """Write every output of the run, as `hetmill mill` does (README, "Outputs").

        Parameters
        ----------
        folder : str or Path
            Output folder, made if missing.
        run : str, optional
            The run's name in engineering.csv and the plots (default: the folder's name).
        power_kw : float, optional
            The mill's net power (a DEM run's dem_summary.json), for E and W_io.
        animation : bool
            Write d50.gif (the slowest output).

        Returns
        -------
        dict
            The run's summary, as written to summary.json.
        """
        from hetmill.common.provenance import write_run_json
        from hetmill.scenes.mill.output import write_outputs

        folder = Path(folder)
        info = write_outputs(self.result, folder, self.wall_s, animation=animation, power_kw=power_kw,
                             run=run or folder.name)
        c = self.config
        write_run_json(folder, {"mill": asdict(c) | {"output_revolutions": list(c.output_revolutions)},
                                "kinematics": self.kinematics_path})
        return info


def run_mill(kinematics: Kinematics, config: MillConfig, *, checkpoint: str | Path | None = None,
             progress: bool = True) -> MillRun:
    """Run one mill: crushing, segregation and mixing along the streamlines, then the grate.

    Parameters
    ----------
    kinematics : KinematicsResult, str or Path
        The mill's kinematics, or its kinematics.npz (read with `load_kinematics`).
    config : MillConfig
        The run's parameters (`MillConfig.from_yaml`, or ``MillConfig(M=10, ...)``;
        ``dataclasses.replace(config, key=value)`` swaps one).
    checkpoint : str or Path, optional
        Checkpoint file: written at whole revolutions, resumed from if it exists.
    progress : bool
        Show a progress bar.

    Returns
    -------
    MillRun
        The result, with ``psd()``, ``d50_field()``, ``engineering()`` and ``write(folder)``.
    """
    kin, path = _kinematics(kinematics)
    began = time.perf_counter()
    result = solve_mill(kin, config, checkpoint=None if checkpoint is None else Path(checkpoint), progress=progress)
    return MillRun(result, time.perf_counter() - began, path)


@dataclass
class LabDrumRun:
    """One finished lab-drum run (mixing or segregation, no crushing).

    Attributes
    ----------
    result : LabDrumResult
        Index against revolutions, states and final cells (hetmill.scenes.lab_drum.run).
    kinematics : KinematicsResult
        The drum's kinematics (the states are drawn on its cells).
    kinematics_path : str
        The kinematics file the run read ('' when given in memory).
    """

    result: LabDrumResult
    kinematics: KinematicsResult
    kinematics_path: str = ""

    @property
    def config(self) -> LabDrumConfig:
        return self.result.config

    def index(self) -> pd.DataFrame:
        """index.csv: ``lacey_index`` (mixing) or ``segregation_index`` with the core's and
        the outer half's small-grain fractions, against ``revolution``."""
        from hetmill.scenes.lab_drum.output import index_table

        return index_table(self.result)

    def write(self, folder: str | Path) -> dict:
        """Write the run's files as `hetmill lab-drum` does: index.csv, states.npz/.vtp/.png,
        summary.json and run.json; returns the summary."""
        from hetmill.common.provenance import write_run_json
        from hetmill.scenes.lab_drum.output import write_run

        info = write_run(self.result, self.kinematics, Path(folder), self.kinematics_path)
        write_run_json(folder, {"lab_drum": info["config"], "kinematics": self.kinematics_path})
        return info


def run_lab_drum(kinematics: Kinematics, config: LabDrumConfig, *, progress: bool = True) -> LabDrumRun:
    """Run one lab drum of paper §4: the mixing or the segregation scene.

    Parameters
    ----------
    kinematics : KinematicsResult, str or Path
        The drum's kinematics (``hetmill kinematics drum``), or its kinematics.npz.
    config : LabDrumConfig
        The run (``LabDrumConfig(scene="mixing", M=10)``, or a scene of the pipeline config:
        hetmill.scenes.lab_drum.params.load_scene_config).
    progress : bool
        Show a progress bar.

    Returns
    -------
    LabDrumRun
        The result, with ``index()`` and ``write(folder)``.
    """
    kin, path = _kinematics(kinematics)
    return LabDrumRun(solve_lab_drum(kin, config, progress=progress), kin, path)
