"""The mill stage on a small synthetic kinematics (tests/conftest.py): ring buffers,
operating point, conservation, mechanisms, determinism, checkpoints, grate, CLI."""
import re

import numba
import numpy as np
import pytest
import yaml

from hetmill.cli import main
from hetmill.common import stage_file
from hetmill.common.graph import CellGraph
from hetmill.model.config import MillConfig, resolve_run
from hetmill.model.mechanisms.swaps import PairScheme, SwapInputs
from hetmill.model.screening import cdf, d50, pass_probability
from hetmill.model.solver import MillSolver, run_mill
from hetmill.model.state import CHECKPOINT_KIND, MillState

FAST = dict(M=16, output_revolutions=(0, 1, 3), revolutions=3, frames_per_revolution=2)


def test_advection_is_an_offset_along_the_rings():
    state = MillState.feed(np.array([0, 3, 7]), 2, (0.01, 0.1), 1, seed=1)
    sizes = state.sizes.copy()
    assert np.array_equal(state.point_of_slot(), np.arange(7))
    state.advect()
    assert np.array_equal(state.point_of_slot(), [1, 2, 0, 4, 5, 6, 3])
    assert np.array_equal(state.slot_of_point()[state.point_of_slot()], np.arange(7))
    assert np.array_equal(state.sizes, sizes)  # nothing copied or moved
    for _ in range(11):  # 12 = lcm(3, 4) steps bring every ring back
        state.advect()
    assert np.array_equal(state.point_of_slot(), np.arange(7))


def test_revolutions_from_the_operating_point():
    paper = MillConfig(throughput_t_per_h=600, speed_rpm=13.5, charge_mass_t=10.5)
    assert paper.residence_revolutions() == pytest.approx(14.18, abs=0.01)
    assert MillConfig(revolutions=13).residence_revolutions() == 13
    with pytest.raises(ValueError, match="operating point"):
        MillConfig(throughput_t_per_h=600, speed_rpm=13.5)


@pytest.mark.parametrize("scheme", ["pair", "paper"])
def test_every_step_moves_whole_cells_and_conserves_every_size(mill_kinematics, scheme):
    """Without crushing, the multiset of sizes is the same after every step and a
    property tied to each cell stays with it: swaps move the whole cell."""
    config = MillConfig(crushing=False, scheme=scheme, **FAST)
    solver = MillSolver(mill_kinematics, config)
    state = solver.initial_state()
    state.carried[0] = state.sizes * 7.0  # a property tied to each cell
    history = solver.new_history(state)
    before = np.sort(state.sizes, axis=None)
    for _ in range(60):
        solver.step(state, history)
        assert np.array_equal(np.sort(state.sizes, axis=None), before)
    assert history.swaps.sum() > 0
    assert np.array_equal(state.carried[0], state.sizes * 7.0)


def test_crushing_conserves_cells_and_only_makes_smaller_sizes(mill_kinematics):
    result = run_mill(mill_kinematics, MillConfig(**FAST), progress=False)
    first, last = result.history.output_sizes[0], result.history.output_sizes[-1]
    assert last.shape == first.shape and np.all(last > 0)
    assert np.sort(last, axis=None).sum() < np.sort(first, axis=None).sum()
    assert result.history.breaks.sum() > 0


def test_crushing_alone_stalls_and_the_rim_is_finer(mill_kinematics):
    result = run_mill(mill_kinematics, MillConfig(segregation=False, mixing=False, **FAST), progress=False)
    h = result.history
    one, three = (d50(h.output_sizes[k]) for k in (1, 2))
    assert d50(h.output_sizes[0]) > 1.1 * one
    assert abs(three - one) / one < 0.02
    start = mill_kinematics.streamline_start
    outer, inner = d50(h.output_sizes[-1][:start[1]]), d50(h.output_sizes[-1][start[-2]:])
    assert outer < inner


def test_tracers_change_streamline_only_with_segregation_or_mixing(mill_kinematics):
    ring = np.repeat(np.arange(mill_kinematics.n_streamlines), mill_kinematics.streamline_n_points)
    alone = run_mill(mill_kinematics, MillConfig(segregation=False, mixing=False, **FAST), progress=False)
    assert np.all(np.diff(ring[alone.history.tracer_point], axis=0) == 0)
    assert np.all(alone.history.tracer_point >= 0)
    mixed = run_mill(mill_kinematics, MillConfig(segregation=False, **FAST), progress=False)
    assert np.count_nonzero(np.diff(ring[mixed.history.tracer_point], axis=0)) > 0


def test_same_seed_same_result_with_one_and_two_threads(mill_kinematics):
    runs = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        runs.append(run_mill(mill_kinematics, MillConfig(seed=5, **FAST), progress=False))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert np.array_equal(runs[0].state.sizes, runs[1].state.sizes)
    assert np.array_equal(runs[0].state.carried, runs[1].state.carried)
    other = run_mill(mill_kinematics, MillConfig(seed=6, **FAST), progress=False)
    assert not np.array_equal(other.state.sizes, runs[0].state.sizes)


def test_checkpoint_resume_gives_the_uninterrupted_result(mill_kinematics, tmp_path):
    config = MillConfig(seed=3, **FAST)
    whole = run_mill(mill_kinematics, config, checkpoint=tmp_path / "a.npz", progress=False)
    cut = tmp_path / "b.npz"
    interrupted = run_mill(mill_kinematics, config, checkpoint=cut, stop_after_step=int(1.5 * 40), progress=False)
    assert interrupted.state.step == 60
    resumed = run_mill(mill_kinematics, config, checkpoint=cut, progress=False)
    assert np.array_equal(resumed.state.sizes, whole.state.sizes)
    assert np.array_equal(resumed.state.carried, whole.state.carried)
    assert np.array_equal(resumed.state.offsets, whole.state.offsets)
    assert np.array_equal(resumed.history.output_sizes, whole.history.output_sizes)
    assert np.array_equal(resumed.history.tracer_point, whole.history.tracer_point)
    with pytest.raises(ValueError, match="another run"):
        run_mill(mill_kinematics, MillConfig(seed=4, **FAST), checkpoint=cut, progress=False)


def test_a_checkpoint_keeps_the_rows_recorded_so_far_and_one_with_every_row_resumes_alike(mill_kinematics, tmp_path):
    """A checkpoint holds the history up to its step only (a long continuous run's arrays are
    sized for its whole length); a checkpoint holding every row, as they once did, resumes too."""
    config = MillConfig(seed=3, **FAST)
    whole = run_mill(mill_kinematics, config, progress=False)
    cut = tmp_path / "cut.npz"
    run_mill(mill_kinematics, config, checkpoint=cut, stop_after_step=60, progress=False)
    arrays, record = stage_file.read_npz(cut, CHECKPOINT_KIND)
    step = int(arrays["step"])
    assert arrays["history_breaks"].shape[0] == step + 1 < whole.history.breaks.shape[0]
    assert arrays["history_frame_d50"].shape[0] == np.count_nonzero(whole.history.frame_steps <= step) < \
        whole.history.frame_d50.shape[0]
    assert arrays["history_output_sizes"].shape[0] == np.count_nonzero(whole.history.output_steps <= step)
    for name, value in whole.history.__dict__.items():  # every row (resuming reads those up to the step)
        saved = arrays[f"history_{name}"]
        arrays[f"history_{name}"] = np.concatenate([saved, np.zeros_like(value[saved.shape[0]:])])
    every_row = stage_file.write_npz(tmp_path / "every_row.npz", arrays, CHECKPOINT_KIND, record["inputs_hash"],
                                     compressed=False)
    for checkpoint in (cut, every_row):
        resumed = run_mill(mill_kinematics, config, checkpoint=checkpoint, progress=False)
        assert np.array_equal(resumed.state.sizes, whole.state.sizes)
        for name, value in whole.history.__dict__.items():
            if name != "wall_s":
                assert np.array_equal(getattr(resumed.history, name), value), name


def test_exact_substeps_are_the_limit_of_many_substeps():
    """Two points, one edge, M cells paired by z: the closed form and the
    sub-stepped chain give the same swapped fraction."""
    graph = CellGraph(volumes=np.ones(2), centres=np.array([[0.0, 0.0], [1.0, 0.0]]), edges=np.array([[0, 1]]),
                      edge_lengths=np.ones(1), edge_normals=np.array([[1.0, 0.0]]))
    inputs = SwapInputs(rho_b=np.ones(2), grad_pk=np.array([[0.4, 0.0], [0.4, 0.0]]), c0=1.0,
                        diffusivity=np.full(2, 0.3))
    M = 20000
    fractions = []
    for exact in (True, False):
        sizes = np.empty((2, M))
        sizes[0], sizes[1] = 0.002, 0.001  # large grains on the low side: they drift across
        scheme = PairScheme(graph, seed=2, exact_substeps=exact, p_max=0.02)
        report = scheme.advance(sizes, np.zeros((0, 2, M)), 1.0, inputs, step=0)
        fractions.append(np.mean(sizes[0] == 0.001))
    assert report.max_substeps > 10
    assert fractions[0] == pytest.approx(fractions[1], abs=0.02)
    face_harmonic = 2 / (1 / 0.002 + 1 / 0.001)  # s̃ at the face: harmonic mean of both points'
    forward, back = 0.4 * face_harmonic * (1000 - 500) + 0.3, 0.3  # r_A, r_B per Δt = 1 s
    assert fractions[0] == pytest.approx(forward / (forward + back) * (1 - np.exp(-(forward + back))), abs=0.015)


def test_grate_and_size_distribution_utilities():
    assert pass_probability([0.0, 0.025, 0.05, 0.2], 0.05) == pytest.approx([1.0, 0.25, 0.0, 0.0])
    sizes = np.array([1.0, 2.0, 3.0, 4.0])
    assert d50(sizes) == 2.0
    assert d50(sizes, weights=np.array([0.0, 0.0, 1.0, 1.0])) == 3.0
    assert cdf(sizes, np.array([0.5, 2.0, 10.0])) == pytest.approx([0.0, 0.5, 1.0])
    with pytest.raises(ValueError, match="grate"):
        pass_probability(sizes, 0.0)


def test_cli_runs_a_config_and_prints_the_d50s(mill_kinematics, tmp_path, capsys):
    kin_file = mill_kinematics.save(tmp_path / "kinematics.npz")
    config = {"mill_solver": {"M": 8, "revolutions": 1.0, "output_revolutions": [0, 0.5, 1], "n_tracers": 3},
              "runs": {"quick": {"source": "test", "seed": 2}, "other": {"mixing": False}}}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(config))
    assert MillConfig.from_yaml(tmp_path / "config.yaml", "quick").seed == 2
    out = tmp_path / "out"
    assert main(["mill", str(tmp_path / "config.yaml"), "--run", "quick", "--kinematics", str(kin_file),
                 "--out", str(out), "--quiet"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert re.fullmatch(r"d50_mm=[0-9.]+ product_d50_mm=[0-9.]+", last)
    for name in ("psd.csv", "psd_cdf.png", "d50_field.vtp", "d50_field.png", "tracers.csv", "d50.gif",
                 "summary.json", "checkpoint.npz", "run.json", "segregation_map.png"):
        assert (out / name).is_file(), name
    assert main(["mill", str(tmp_path / "config.yaml"), "--kinematics", str(kin_file), "--out", str(out)]) == 2
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump({"M": 4, "speed": 3}))
    assert main(["mill", str(tmp_path / "bad.yaml"), "--kinematics", str(kin_file), "--out", str(out)]) == 2
    assert "unknown keys" in capsys.readouterr().err


def test_snakemake_checks_the_runs_when_the_dag_is_built(tmp_path):
    """A bad key in a run fails the DAG build naming the run; a good run is
    planned after the DEM, fields and kinematics of its mill."""
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    snakemake = Path(sys.executable).with_name("snakemake")
    config = yaml.safe_load((repo / "config" / "config.yaml").read_text())
    config["results_dir"] = str(tmp_path / "results")
    config["runs"] = {"bad_run": {"source": "ag_mill", "speed": 3}}
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(config))
    bad = subprocess.run([str(snakemake), "-n", "--configfile", str(tmp_path / "bad.yaml")], cwd=repo,
                         capture_output=True, text=True)
    assert bad.returncode != 0 and "runs.bad_run" in bad.stdout + bad.stderr
    config["runs"] = {"good_run": {"source": "ag_mill", "M": 10}}
    (tmp_path / "good.yaml").write_text(yaml.safe_dump(config))
    good = subprocess.run([str(snakemake), "-n", "--configfile", str(tmp_path / "good.yaml")], cwd=repo,
                          capture_output=True, text=True)
    assert good.returncode == 0, good.stderr
    plan = good.stdout
    assert "rule mill_run:" in plan and "good_run-" in plan
    assert "rule kinematics_fields:" in plan


def test_cli_params_file_is_the_resolved_run_of_a_config(mill_kinematics, tmp_path, capsys):
    """What workflow/rules/mill.smk writes (params.json, read with --params) runs the same as the config file."""
    import json

    kin_file = mill_kinematics.save(tmp_path / "kinematics.npz")
    config = {"mill_solver": {"M": 6, "revolutions": 0.5, "output_revolutions": [0, 0.5], "n_tracers": 2},
              "runs": {"quick": {"source": "test", "seed": 3, "mixing": False}}}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(config))
    common = ["--kinematics", str(kin_file), "--quiet", "--no-animation"]
    assert main(["mill", str(tmp_path / "config.yaml"), "--run", "quick", "--out", str(tmp_path / "a"), *common]) == 0
    from_file = capsys.readouterr().out.strip().splitlines()[-1]
    resolved, _ = resolve_run(config, "quick")
    params = tmp_path / "params.json"
    params.write_text(json.dumps({"mill": resolved, "kinematics": "k", "code": "c"}))
    assert main(["mill", "--params", str(params), "--out", str(tmp_path / "b"), *common]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == from_file
    assert json.loads((tmp_path / "b" / "run.json").read_text())["mill"]["seed"] == 3
    params.write_text("{M: 6")
    assert main(["mill", "--params", str(params), "--out", str(tmp_path / "c"), *common]) == 2
    assert f"params file {params} is not JSON" in capsys.readouterr().err
    params.write_text(json.dumps({"mill": {"M": 6, "speed": 1}}))
    assert main(["mill", "--params", str(params), "--out", str(tmp_path / "c"), *common]) == 2
    assert "unknown keys ['speed']" in capsys.readouterr().err
    params.write_text(json.dumps({"lab_drum": {}}))
    assert main(["mill", "--params", str(params), "--out", str(tmp_path / "c"), *common]) == 2
    assert "no 'mill' object" in capsys.readouterr().err
