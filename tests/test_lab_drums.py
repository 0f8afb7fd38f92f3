"""Lab drums without crushing: colours and sizes ride with their cells, the
mixing index grows with revolutions and with l, segregation fills the core with small
grains, the indices and the bisection are right on known cases, bad input is an error."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from hetmill.cli import main
from hetmill.kinematics.drum import DrumParameters, rolling_drum_fields
from hetmill.kinematics.pipeline import run_kinematics
from hetmill.model.config import MillConfig
from hetmill.model.solver import MillSolver
from hetmill.scenes.lab_drum.output import write_run
from hetmill.scenes.lab_drum.params import scene_config
from hetmill.scenes.lab_drum.run import (
    BracketError,
    LabDrumConfig,
    bisect_log,
    initial_arrays,
    lacey_index,
    revolutions_to_fraction,
    run_lab_drum,
    sample_ids,
)

REPO = Path(__file__).resolve().parents[1]
# Table 1 and Table 2 drums on coarse grids: a few hundred points, seconds per run
SMALL_MIXING = DrumParameters(0.138, 4.5, 0.5, 20.6, 1.8e-3, 1100.0, grid_cells=80)
SMALL_SEGREGATION = DrumParameters(0.32, 5.0, 0.4, 30.0, 1.5e-3, 2500.0, grid_cells=80)
FAST = dict(index_per_revolution=8, sample_bins=6)


@pytest.fixture(scope="module")
def mixing_kin():
    return run_kinematics(rolling_drum_fields(SMALL_MIXING), n_streamlines=6, steps_per_revolution=120)


@pytest.fixture(scope="module")
def segregation_kin():
    return run_kinematics(rolling_drum_fields(SMALL_SEGREGATION), n_streamlines=6, steps_per_revolution=120)


def test_colours_and_sizes_are_conserved_exactly_and_move_with_their_cells(mixing_kin):
    config = LabDrumConfig("mixing", M=4, revolutions=1.0, swap_passes=4, **FAST)
    sizes, colours = initial_arrays(mixing_kin, config)
    assert set(np.unique(colours)) == {0.0, 1.0}
    assert np.array_equal(colours[:, 0], (mixing_kin.point_xy[:, 0] > 0).astype(float))  # right half = 1
    result = run_lab_drum(mixing_kin, config)
    assert result.swaps > 0
    assert np.sum(result.colours == 1) == np.sum(colours == 1)
    assert np.sum(result.colours == 0) == np.sum(colours == 0)
    assert not np.array_equal(result.colours, colours)  # they did move
    assert np.array_equal(result.sizes, sizes)         # monodisperse: nothing else changed
    seg = LabDrumConfig("segregation", M=3, revolutions=0.5, c0_per_s=0.5, output_revolutions=(0.5,), **FAST)
    sizes, _ = initial_arrays(mixing_kin, seg)
    assert abs(np.sum(sizes == 1e-3) - np.sum(sizes == 2e-3)) <= 1  # equal volumes
    after = run_lab_drum(mixing_kin, seg).sizes
    assert np.array_equal(np.sort(after, axis=None), np.sort(sizes, axis=None))


def test_mixing_index_grows_with_revolutions_and_with_l(mixing_kin):
    finals = {}
    for l in (0.1, 10.0):
        runs = [run_lab_drum(mixing_kin, LabDrumConfig("mixing", M=1, seed=seed, mixing_l=l, swap_passes=8, **FAST))
                for seed in (1, 2, 3)]
        for r in runs:
            assert r.index[0] < 0.05               # the two halves start unmixed
            assert r.index[-1] > r.index[len(r.index) // 2] > r.index[0]
        finals[l] = np.array([r.index[-1] for r in runs])
    low, high = finals[0.1], finals[10.0]
    assert high.mean() - low.mean() > 2 * (high.std() + low.std())
    assert high.max() < 0.98    # mixed, not uniform


def test_segregation_fills_the_core_with_small_grains(segregation_kin, tmp_path):
    result = run_lab_drum(segregation_kin, LabDrumConfig("segregation", M=10, c0_per_s=0.2, revolutions=2.0,
                                                         output_revolutions=(1.0, 2.0), **FAST))
    assert result.core_small_fraction[0] == pytest.approx(0.5, abs=0.05)
    assert result.core_small_fraction[-1] > 0.75
    assert result.outer_small_fraction[-1] < 0.4
    assert result.index[-1] > result.index[0] + 0.3
    # the mean-size state drawn like Fig. 9 j-n: smaller in the core
    ring = np.repeat(np.arange(segregation_kin.n_streamlines), segregation_kin.streamline_n_points)
    mean_size = result.states[-1]
    assert mean_size[ring == ring.max()].mean() < mean_size[ring == 0].mean()
    info = write_run(result, segregation_kin, tmp_path)
    assert info["size_counts"][0] == info["size_counts"][1] == segregation_kin.point_xy.shape[0] * 10 // 2
    assert info["core_small_fraction_final"] == result.core_small_fraction[-1]
    assert (tmp_path / "states.png").is_file()


def test_lacey_index_limits():
    samples = np.repeat(np.arange(10), 20)
    segregated = (samples < 5).astype(float)
    assert lacey_index(segregated, 1, samples) == pytest.approx(0.0, abs=1e-12)
    rng = np.random.default_rng(3)
    fractions = (rng.random((200, 400)) < 0.3).mean(axis=1)  # 400 cells per point, random labels
    assert lacey_index(fractions, 400, samples) == pytest.approx(1.0, abs=0.1)
    with pytest.raises(ValueError, match="same label"):
        lacey_index(np.ones(200), 1, samples)
    ids = sample_ids(np.array([[0.01, 0.01], [0.02, 0.01], [-0.01, 0.01]]), 0.3, 10)
    assert ids[0] == ids[1] != ids[2]


def test_bisection_finds_a_known_root_of_a_monotone_function():
    root, evaluations = bisect_log(lambda x: x**2, 0.1, 10.0, 4.0, rel_tol=1e-3, max_evaluations=40)
    assert root == pytest.approx(2.0, rel=2e-3)
    root, _ = bisect_log(lambda x: 1.0 / x, 0.01, 100.0, 0.25, rel_tol=1e-3, max_evaluations=40)
    assert root == pytest.approx(4.0, rel=2e-3)
    assert len(evaluations) < 40
    with pytest.raises(BracketError, match="not between"):
        bisect_log(lambda x: x, 1.0, 2.0, 5.0)
    with pytest.raises(ValueError, match="bracket"):
        bisect_log(lambda x: x, 2.0, 1.0, 1.5)


def test_revolutions_to_ninety_percent_of_the_final_index():
    r = np.linspace(0, 10, 401)
    index = 1 - np.exp(-r)
    t, final = revolutions_to_fraction(r, index, 0.9)
    assert final == pytest.approx(np.mean(index[r >= 9]), rel=1e-12)
    assert t == pytest.approx(-np.log(1 - 0.9 * final), abs=0.01)
    assert np.isnan(revolutions_to_fraction(r, np.zeros_like(r))[0])  # never rises


def test_swap_passes_split_the_step_and_conserve_cells(mixing_kin):
    with pytest.raises(ValueError, match="swap_passes"):
        MillConfig(swap_passes=0)
    sizes = np.where(np.random.default_rng(5).random((mixing_kin.point_xy.shape[0], 4)) < 0.5, 1e-3, 2e-3)
    counts = []
    for passes in (1, 6):
        solver = MillSolver(mixing_kin, MillConfig(M=4, crushing=False, mixing=False, c0_per_s=0.2,
                                                   swap_passes=passes, n_tracers=0, revolutions=0.5))
        state = solver.initial_state(sizes)
        history = solver.new_history(state)
        for _ in range(20):
            solver.step(state, history)
        assert np.array_equal(np.sort(state.sizes, axis=None), np.sort(sizes, axis=None))
        counts.append(history.swaps.sum())
    assert counts[1] > counts[0]  # six matchings per step reach more neighbours than one


def test_bad_input_is_a_clear_error(tmp_path, capsys, mixing_kin):
    for bad, message in [(dict(scene="stirring"), "scene"), (dict(scene="mixing", mixing_l=-1), "mixing_l"),
                         (dict(scene="mixing", swap_passes=0), "swap_passes"),
                         (dict(scene="mixing", scheme="paper"), "pair scheme"),
                         (dict(scene="segregation", sizes_mm=(2, 1)), "sizes_mm"),
                         (dict(scene="mixing", output_revolutions=(2,)), "output_revolutions")]:
        with pytest.raises(ValueError, match=message):
            LabDrumConfig(**bad)
    with pytest.raises(ValueError, match="unknown keys"):
        LabDrumConfig.from_dict({"scene": "mixing", "speed": 3})
    with pytest.raises(ValueError, match="lab_scenes.mixing"):
        scene_config({}, "mixing")
    with pytest.raises(ValueError, match="initial colours"):
        solver = MillSolver(mixing_kin, MillConfig(M=2, crushing=False, segregation=False, n_tracers=0))
        solver.initial_state(np.full((mixing_kin.point_xy.shape[0], 2), 1e-3), np.zeros((3, 2)))
    kin_file = mixing_kin.save(tmp_path / "kin.npz")
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump({"lab_scenes": {"mixing": {"drum": "d", "mixing_l": 0}}}))
    code = main(["lab-drum", str(tmp_path / "bad.yaml"), "--scene", "mixing", "--kinematics", str(kin_file),
                 "--out", str(tmp_path / "out")])
    assert code == 2 and "mixing_l" in capsys.readouterr().err


def test_cli_writes_a_run_and_the_calibration_reports_its_value(tmp_path, mixing_kin, capsys):
    kin_file = mixing_kin.save(tmp_path / "kin.npz")
    config = {"lab_scenes": {"sample_bins": 6, "index_per_revolution": 8,
                             "mixing": {"drum": "d", "M": [1], "revolutions": 0.5, "output_revolutions": [0.5],
                                        "swap_passes": 4,
                                        "calibration": {"target": 0.5, "bracket": [0.01, 100], "rel_tol": 0.3}}}}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(config))
    out = tmp_path / "run"
    assert main(["lab-drum", str(tmp_path / "c.yaml"), "--scene", "mixing", "--kinematics", str(kin_file),
                 "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert sum(summary["colour_counts"]) == mixing_kin.point_xy.shape[0]
    for name in ("index.csv", "states.png", "states.vtp", "states.npz", "run.json"):
        assert (out / name).is_file()
    report_file = tmp_path / "cal.json"
    assert main(["calibrate", "mixing", str(tmp_path / "c.yaml"), "--kinematics", str(kin_file),
                 "--out", str(report_file), "--quiet"]) == 0
    report = json.loads(report_file.read_text())
    values = {run["mixing_l"]: run["lacey_index"] for run in report["runs"]}
    assert values[100.0] > values[0.01]
    if report["found"]:  # the bracket holds the target: the value lies between runs on either side
        assert 0.01 < report["value"] < 100
        assert "calibrated mixing_l=" in capsys.readouterr().out
    else:
        assert "not between" in report["message"]


def test_snakemake_plans_the_lab_drums_without_dem(tmp_path):
    snakemake = Path(sys.executable).with_name("snakemake")
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    config["results_dir"] = str(tmp_path)
    config["dem"]["targets"] = []
    for run in config.get("runs", {}).values():
        run["target"] = "paper"
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(config))
    plan = subprocess.run([str(snakemake), "-n", "--cores", "1", "--configfile", str(tmp_path / "c.yaml")],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert plan.returncode == 0, plan.stderr[-2000:]
    text = plan.stdout
    lab = config["lab_scenes"]
    n_runs = sum(len(lab[s]["M"]) * len(lab[s].get("seeds", lab["seeds"])) for s in ("mixing", "segregation"))
    assert text.count("rule lab_drum_run:") == n_runs
    assert "rule lab_drum_summary:" in text and "rule dem_run:" not in text
    assert "rule lab_drum_calibration:" not in text  # calibrations and sweeps are paper targets
    config["lab_scenes"]["mixing"]["drum"] = "no_such_drum"
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(config))
    bad = subprocess.run([str(snakemake), "-n", "--configfile", str(tmp_path / "bad.yaml")], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "lab_scenes.mixing.drum" in bad.stdout + bad.stderr
    config["lab_scenes"]["mixing"]["swap_passes"] = -2
    config["lab_scenes"]["mixing"]["drum"] = "mixing_drum"
    (tmp_path / "bad2.yaml").write_text(yaml.safe_dump(config))
    bad = subprocess.run([str(snakemake), "-n", "--configfile", str(tmp_path / "bad2.yaml")], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "swap_passes" in bad.stdout + bad.stderr


@pytest.mark.slow
def test_a_second_configfile_reaches_the_lab_drum_run(tmp_path):
    """`snakemake --configfile config/config.yaml my.yaml`: the lab drum runs with my.yaml's
    override (read back from the run's params file and from what the run recorded)."""
    snakemake = Path(sys.executable).with_name("snakemake")
    mine = {"results_dir": str(tmp_path / "results"),
            "lab_drums": {"mixing_drum": {"grid_cells": 60, "n_streamlines": 5, "steps_per_revolution": 100}},
            "lab_scenes": {"mixing": {"M": [1], "seeds": [1], "mixing_l": 7.5, "revolutions": 0.1,
                                      "output_revolutions": [0, 0.1]}}}
    (tmp_path / "my.yaml").write_text(yaml.safe_dump(mine))
    target = str(tmp_path / "results" / "lab_drums" / "summary" / "mixing_M1_l7.5.csv")
    done = subprocess.run([str(snakemake), "--cores", "1", "--configfile", str(REPO / "config" / "config.yaml"),
                           str(tmp_path / "my.yaml"), "--", target], cwd=REPO, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    (run,) = (tmp_path / "results" / "lab_drums").glob("mixing_M1_l7.5_seed1-*")
    params = json.loads((run / "params.json").read_text())["lab_drum"]
    assert params["mixing_l"] == 7.5 and params["revolutions"] == 0.1 and params["M"] == 1
    assert params["sample_bins"] == yaml.safe_load((REPO / "config" / "config.yaml").read_text())["lab_scenes"]["sample_bins"]
    ran = json.loads((run / "run.json").read_text())["lab_drum"]
    assert ran["mixing_l"] == 7.5 and ran["revolutions"] == 0.1


def test_the_api_runs_a_drum_and_its_index_is_index_csv(tmp_path, mixing_kin):
    import pandas as pd

    import hetmill

    config = hetmill.LabDrumConfig(scene="mixing", M=2, revolutions=0.25, output_revolutions=(0.25,), swap_passes=2,
                                   **FAST)
    run = hetmill.run_lab_drum(mixing_kin, config, progress=False)
    info = run.write(tmp_path)
    index = run.index()
    assert list(index.columns) == ["revolution", "lacey_index"]
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "index.csv"), index, rtol=1e-12)
    assert info["lacey_index_final"] == index["lacey_index"].iloc[-1]
    assert json.loads((tmp_path / "run.json").read_text())["lab_drum"]["M"] == 2

