"""The mechanism interface (hetmill.model.mechanisms.base): a mechanism in one file
(tests/exposure_mechanism.py) joins the time loop by one registration line, owns its
carried row, and changes nothing else; a crushing law is one registration line too."""
import numpy as np
import pytest
from exposure_mechanism import Exposure

from hetmill.model.config import MillConfig
from hetmill.model.mechanisms import registry
from hetmill.model.mechanisms.crushing import LAWS, LawShape, register_law
from hetmill.model.solver import MillSolver, run_mill

CONFIG = dict(M=8, revolutions=1.0, output_revolutions=(0, 1), n_tracers=4)


@pytest.fixture
def with_exposure(monkeypatch):
    monkeypatch.setattr(registry, "MECHANISMS", [*registry.MECHANISMS])
    registry.MECHANISMS.append(Exposure)  # the one registration line
    # the solver reads the registry it imported
    monkeypatch.setattr("hetmill.model.solver.MECHANISMS", registry.MECHANISMS)


def test_a_registered_mechanism_runs_every_step_and_its_row_rides_with_the_cells(mill_kinematics, with_exposure):
    config = MillConfig(**CONFIG)
    solver = MillSolver(mill_kinematics, config)
    exposure = solver.mechanisms[-1]
    assert isinstance(exposure, Exposure) and solver.tracer_row == exposure.rows.stop
    result = run_mill(mill_kinematics, config, progress=False)
    row = result.state.carried[exposure.rows.start]
    # every outer point holds M cells at every step, so the exposures sum exactly to
    # steps × outer points × M, however the swaps moved the cells
    assert row.sum() == result.n_steps * exposure.outer_point.sum() * config.M
    # the swaps moved it with the cells: cells of one ring differ in exposure
    ring = np.repeat(np.arange(mill_kinematics.n_streamlines), mill_kinematics.streamline_n_points)
    by_point = result.state.at_points(row)
    assert any(np.unique(by_point[ring == k]).size > 1 for k in range(mill_kinematics.n_streamlines))


def test_a_registered_mechanism_changes_no_other_result(mill_kinematics, with_exposure):
    with_it = run_mill(mill_kinematics, MillConfig(**CONFIG), progress=False)
    registry.MECHANISMS.pop()
    without = run_mill(mill_kinematics, MillConfig(**CONFIG), progress=False)
    assert with_it.history.breaks.sum() > 0 and with_it.history.swaps.sum() > 0
    np.testing.assert_array_equal(with_it.state.sizes, without.state.sizes)
    np.testing.assert_array_equal(with_it.history.tracer_point, without.history.tracer_point)
    law_rows = slice(0, LAWS["coordination"].n_properties)
    np.testing.assert_array_equal(with_it.state.carried[law_rows], without.state.carried[law_rows])


@pytest.fixture
def point_cushioned():
    # the coordination law's switches under a new name, without its r_c constant
    register_law("point_cushioned", LawShape(quenched_xi=True, point_cushion=True, constants=()))
    yield
    del LAWS["point_cushioned"]


def test_a_crushing_law_is_one_registration(mill_kinematics, point_cushioned):
    with pytest.raises(ValueError, match="protection_ratio"):  # not a constant of the new law
        MillConfig(**CONFIG, crushing_law={"model": "point_cushioned", "protection_ratio": 3.0})
    runs = {model: run_mill(mill_kinematics, MillConfig(**CONFIG, crushing_law={"model": model}), progress=False)
            for model in ("point_cushioned", "coordination")}
    assert runs["coordination"].history.breaks.sum() > 0
    np.testing.assert_array_equal(runs["point_cushioned"].state.sizes, runs["coordination"].state.sizes)
    with pytest.raises(ValueError, match="registered already"):
        register_law("coordination", LawShape(quenched_xi=True, point_cushion=True, constants=()))
