"""Numerical stability under stress: extreme parameters and volumes, M = 1 and
M = 5000, degenerate charges, steps at and above Δt_c, 1000-revolution runs, non-finite
inputs, and the mechanisms that are off never reading their fields (docs/model.md §1).

Property-based tests (hypothesis) on random graphs with unequal volumes extend
tests/test_swaps.py (which has them on Voronoi lattices of equal-ish cells).
"""
from __future__ import annotations

import subprocess
import sys
import textwrap
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hetmill.common import stage_file
from hetmill.common.fields import GRID_ARRAYS, load_fields
from hetmill.common.graph import CellGraph
from hetmill.kinematics.drum import rigid_rotation_fields
from hetmill.model.config import MillConfig
from hetmill.model.mechanisms.swaps import PairScheme, PaperScheme, SwapInputs, make_scheme
from hetmill.model.solver import MillSolver, run_mill
from hetmill.scenes.validation.lattices import structured_lattice, voronoi_lattice
from tests.conftest import synthetic_mill_kinematics

REPO = Path(__file__).resolve().parents[1]
RHO_B = 1500.0
SCHEMES = [("pair", {}), ("pair", {"exact_substeps": True}), ("paper", {})]
SCHEME_IDS = ["pair-bounded", "pair-exact", "paper"]


@pytest.fixture(scope="module")
def small_mill():
    """Two rings of 12 points (24 points, 12 steps per revolution): the long runs."""
    return synthetic_mill_kinematics(steps_per_revolution=12, n_streamlines=2)


def scheme(name, graph, M, options, seed=1, size_range=(1e-4, 1.0)):
    return make_scheme(name, graph, seed, M, size_range, **options)


def log_uniform(rng, shape, lo=1e-3, hi=1e-1):
    return np.exp(rng.uniform(np.log(lo), np.log(hi), shape))


def no_carried(sizes):
    return np.zeros((0,) + sizes.shape)


def random_graph(rng, n, edge_fraction, volume_decades):
    """n points with random centres, a chain plus a random set of edges (not planar),
    face lengths log-uniform over two decades and volumes over `volume_decades`."""
    centres = rng.random((n, 2))
    i, j = np.triu_indices(n, 1)
    keep = rng.random(i.size) < edge_fraction
    keep[np.flatnonzero(j == i + 1)] = True  # a chain through every point: none isolated
    edges = np.column_stack([i[keep], j[keep]])
    separation = centres[edges[:, 1]] - centres[edges[:, 0]]
    normals = separation / np.linalg.norm(separation, axis=1)[:, None]
    lengths = 10.0 ** rng.uniform(-3, -1, len(edges))
    volumes = 10.0 ** rng.uniform(-2 - volume_decades, -2, n)
    return CellGraph(volumes, centres, edges, lengths, normals)


# ------------------------------------------------------------ extreme parameters


@pytest.mark.parametrize("name,options", SCHEMES, ids=SCHEME_IDS)
@pytest.mark.parametrize("grad_scale,c0,D", [(1e9, 1.0, 1e-9), (1e-9, 1.0, 1e6), (1.0, 1e-9, 1e-3),
                                             (1.0, 1e9, 0.0), (1e-12, 1e12, 1e-30)])
def test_extreme_rates_at_the_critical_step_conserve_and_stay_bounded(name, options, grad_scale, c0, D):
    """Swap rates over 30 decades: at Δt = Δt_c of the current state every scheme takes one
    sub-step, clips nothing, moves whole cells and leaves no non-finite size."""
    rng = np.random.default_rng(3)
    graph = voronoi_lattice(50, 0.1, 0.1, 2)
    n, M = graph.n_cells, 9
    sizes = log_uniform(rng, (n, M))
    carried = sizes[None] * 2.0
    before = np.sort(sizes.ravel())
    inputs = SwapInputs(rho_b=np.full(n, RHO_B), grad_pk=rng.normal(size=(n, 2)) * grad_scale, c0=c0,
                        diffusivity=np.full(n, D))
    s = scheme(name, graph, M, options)
    swaps = 0
    for step in range(6):
        dt = s.stable_dt(sizes, inputs) * (1 - 1e-9)
        assert np.isfinite(dt) and dt > 0
        report = s.advance(sizes, carried, dt, inputs, step)
        assert report.clipped_fraction == 0.0 and report.max_substeps == 1
        swaps += report.swaps
    assert swaps > 0
    np.testing.assert_array_equal(np.sort(sizes.ravel()), before)
    np.testing.assert_array_equal(carried[0], 2.0 * sizes)


def test_paper_local_substeps_never_clip_above_the_critical_step():
    rng = np.random.default_rng(3)
    graph = voronoi_lattice(50, 0.1, 0.1, 2)
    n, M = graph.n_cells, 9
    sizes = log_uniform(rng, (n, M))
    inputs = SwapInputs(rho_b=np.full(n, RHO_B), grad_pk=rng.normal(size=(n, 2)), c0=1.0,
                        diffusivity=np.full(n, 1e-9))
    s = scheme("paper", graph, M, {})
    dt = 3.0 * s.stable_dt(sizes, inputs)
    clipped = [s.advance(sizes, no_carried(sizes), dt, inputs, step).clipped_fraction for step in range(6)]
    assert max(clipped) == 0.0, clipped


@pytest.mark.parametrize("c0_per_s,mixing_l,grad_scale", [(1e-9, 10.0, 1.0), (1e9, 10.0, 1.0), (0.05, 1e-9, 1.0),
                                                          (0.05, 1e6, 1.0), (0.05, 10.0, 1e12), (0.05, 10.0, 1e-12)])
def test_mill_with_extreme_c0_l_and_grad_pk_runs_and_conserves(mill_kinematics, c0_per_s, mixing_l, grad_scale):
    """The mill's default swaps (pair, exact sub-steps) take any rate in one draw per pair:
    the run finishes, every cell keeps its size (crushing off) and nothing is non-finite."""
    fields = dict(mill_kinematics.point_fields)
    fields["grad_pk_x"] = fields["grad_pk_x"] * grad_scale
    fields["grad_pk_y"] = fields["grad_pk_y"] * grad_scale
    kin = replace(mill_kinematics, point_fields=fields)
    config = MillConfig(M=8, revolutions=1, output_revolutions=(0, 1), crushing=False, c0_per_s=c0_per_s,
                        mixing_l=mixing_l, n_tracers=4)
    result = run_mill(kin, config, progress=False)
    first, last = result.history.output_sizes[0], result.history.output_sizes[-1]
    np.testing.assert_array_equal(np.sort(last, axis=None), np.sort(first, axis=None))
    assert np.all(np.isfinite(result.state.carried))
    assert result.history.swaps.sum() > 0


def _run_with_timeout(code: str, timeout_s: float):
    """Run `code` in a fresh interpreter; (finished, stdout+stderr)."""
    try:
        done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=REPO, capture_output=True,
                              text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return False, "timed out"
    return True, done.stdout + done.stderr


def test_a_step_far_above_the_critical_step_is_refused_not_looped():
    finished, output = _run_with_timeout("""
        import numpy as np
        from hetmill.scenes.validation.lattices import voronoi_lattice
        from hetmill.model.mechanisms.swaps import SwapInputs, make_scheme
        graph = voronoi_lattice(50, 0.1, 0.1, 2)
        sizes = np.exp(np.random.default_rng(1).uniform(np.log(1e-3), np.log(1e-1), (graph.n_cells, 8)))
        inputs = SwapInputs(rho_b=np.full(graph.n_cells, 1500.0), diffusivity=np.full(graph.n_cells, 1e6))
        for name in ("pair", "paper"):
            try:
                make_scheme(name, graph, 1, 8, (1e-4, 1.0)).advance(sizes, np.zeros((0,) + sizes.shape), 1.0,
                                                                     inputs, 0)
            except ValueError as error:
                print("refused:", name, error)
        """, timeout_s=10)
    assert finished and "refused: pair" in output and "refused: paper" in output, output


def test_a_point_without_neighbours_does_not_crash_the_paper_scheme():
    graph = CellGraph(np.ones(3), np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0]]), np.array([[0, 1]]), np.ones(1),
                      np.array([[1.0, 0.0]]))
    make_scheme("paper", graph, 1, 4, (1e-3, 1e-1))


# ------------------------------------------------------------ volumes, M, charges


@pytest.mark.parametrize("name,options", SCHEMES,
                         ids=SCHEME_IDS)
def test_cells_of_very_different_volumes(name, options):
    """Volumes over six decades: Δt from the median rate makes the small cells sub-step
    (never clip), and cells still move whole."""
    rng = np.random.default_rng(4)
    base = voronoi_lattice(80, 0.1, 0.1, 5)
    volumes = base.volumes * 10.0 ** rng.uniform(-3, 3, base.n_cells)
    graph = CellGraph(volumes, base.centres, base.edges, base.edge_lengths, base.edge_normals)
    n, M = graph.n_cells, 12
    sizes = log_uniform(rng, (n, M))
    carried = np.stack([sizes * 3.0, np.arange(sizes.size, dtype=float).reshape(sizes.shape)])
    identity = np.sort(carried[1].ravel())
    before = np.sort(sizes.ravel())
    inputs = SwapInputs(rho_b=np.full(n, RHO_B), grad_pk=rng.normal(size=(n, 2)), c0=1.0, diffusivity=np.full(n, 1e-5))
    s = scheme(name, graph, M, options)
    dt = s.stable_dt(sizes, inputs, quantile=0.5)
    worst = 0
    for step in range(10):
        report = s.advance(sizes, carried, dt, inputs, step)
        assert report.clipped_fraction == 0.0
        worst = max(worst, report.max_substeps)
    assert worst > 10  # the tiny cells needed many sub-steps (reported even in the exact mode)
    np.testing.assert_array_equal(np.sort(sizes.ravel()), before)
    np.testing.assert_array_equal(carried[0], 3.0 * sizes)
    np.testing.assert_array_equal(np.sort(carried[1].ravel()), identity)  # every cell exactly once


@pytest.mark.parametrize("scheme_name", ["pair", "paper"])
@pytest.mark.parametrize("M", [1, 5000])
def test_mill_at_M_1_and_M_5000(small_mill, scheme_name, M):
    result = run_mill(small_mill, MillConfig(M=M, scheme=scheme_name, revolutions=1, output_revolutions=(0, 1),
                                             n_tracers=2), progress=False)
    sizes = result.state.sizes
    assert sizes.shape == (small_mill.point_xy.shape[0], M)
    assert np.all(np.isfinite(sizes)) and np.all(sizes > 0) and sizes.max() <= 0.250
    assert result.history.breaks.sum() > 0
    if scheme_name == "pair" or M > 1:  # the paper scheme cannot segregate at M = 1 (docs/results.md)
        assert result.history.swaps.sum() > 0


@pytest.mark.parametrize("scheme_name", ["pair", "paper"])
def test_single_size_charge(mill_kinematics, scheme_name):
    """One size everywhere: s̃ = s, the histogram has one occupied bin (with lo = hi);
    swaps change nothing and produce no NaN; crushing then makes only smaller, finite sizes."""
    one = dict(M=10, scheme=scheme_name, revolutions=1, output_revolutions=(0, 1), feed_size_min_mm=50.0,
               feed_size_max_mm=50.0, n_tracers=3)
    swaps_only = run_mill(mill_kinematics, MillConfig(crushing=False, **one), progress=False)
    feed = swaps_only.history.output_sizes[0].flat[0]
    assert feed == pytest.approx(0.05, rel=1e-12)
    assert np.all(swaps_only.state.sizes == feed)
    # the pair scheme still exchanges (identical) cells; the paper scheme sees ∇φ = 0: none
    assert (swaps_only.history.swaps.sum() > 0) == (scheme_name == "pair")
    crushed = run_mill(mill_kinematics, MillConfig(**one), progress=False)
    assert np.all(np.isfinite(crushed.state.sizes)) and np.all(crushed.state.sizes > 0)
    assert crushed.state.sizes.max() == feed and crushed.state.sizes.min() < feed


@pytest.mark.parametrize("name,options", SCHEMES, ids=SCHEME_IDS)
def test_a_fully_segregated_charge_stays_segregated(name, options):
    """∇p_k along +x, large grains already in the right half: segregation alone has
    nothing to do (no swap at all). The same grains well mixed do segregate (large to +x)."""
    graph = structured_lattice(10, 4, 0.1, 0.04)
    n, M = graph.n_cells, 16
    right = graph.centres[:, 0] > 0.05
    inputs = SwapInputs(rho_b=np.full(n, RHO_B), grad_pk=np.tile([50.0, 0.0], (n, 1)), c0=1.0)
    segregated = np.where(right[:, None], 0.02, 0.01) * np.ones((n, M))
    mixed = np.random.default_rng(1).permuted(np.tile(np.repeat([0.01, 0.02], M // 2), (n, 1)), axis=1)
    for sizes, stays in ((segregated, True), (mixed, False)):
        initial = sizes.copy()
        s = scheme(name, graph, M, options, size_range=(0.005, 0.04))
        dt = s.stable_dt(mixed, inputs)  # the segregated state has no rate at all
        swaps = sum(s.advance(sizes, no_carried(sizes), dt, inputs, step).swaps for step in range(40))
        if stays:
            assert swaps == 0
            np.testing.assert_array_equal(sizes, initial)
        else:
            assert swaps > 0 and np.mean(sizes[right]) > np.mean(initial[right]) + 1e-3


# ------------------------------------------------------------ steps at and above Δt_c


def test_paper_scheme_at_and_above_the_critical_step():
    """At Δt = Δt_c no sub-step; above it, exactly ceil(Δt/Δt_c) at the fastest point (and
    no probability clipped just above); with the volume-averaged Δt_m the clipped fraction is reported."""
    rng = np.random.default_rng(6)
    graph = voronoi_lattice(120, 0.1, 0.1, 7)
    n, M = graph.n_cells, 16
    sizes = log_uniform(rng, (n, M))
    inputs = SwapInputs(rho_b=np.full(n, RHO_B), grad_pk=rng.normal(size=(n, 2)) * 30, c0=1.0,
                        diffusivity=np.full(n, 1e-4))
    local = make_scheme("paper", graph, 1, M, (1e-3, 1e-1))
    dt_c = local.critical_dt(sizes, inputs).min()
    for factor in (1.0, 1.5, 37.3):
        report = local.advance(sizes.copy(), no_carried(sizes), factor * dt_c * (1 - 1e-12), inputs, 0)
        assert report.max_substeps == int(np.ceil(factor * (1 - 1e-12)))
        if factor < 2:  # far above Δt_c see test_paper_local_substeps_never_clip_above_the_critical_step
            assert report.clipped_fraction == 0.0
    average = PaperScheme(graph, 1, local.n_bins, (1e-3, 1e-1), timestep="volume_average")
    report = average.advance(sizes.copy(), no_carried(sizes), 50 * average.stable_dt(sizes, inputs), inputs, 0)
    assert report.max_substeps == 1 and 0 < report.clipped_fraction < 1


def test_pair_scheme_far_above_the_critical_step():
    """Bounded mode: the sub-steps are exactly those that keep every probability ≤ p_max.
    Exact mode at Δt = 10⁶ Δt_c: one draw per pair, and pure mixing lands on the
    chain's equilibrium (half the pairs swapped), a probability ≤ 1."""
    rng = np.random.default_rng(8)
    graph = voronoi_lattice(60, 0.1, 0.1, 9)
    n, M = graph.n_cells, 10
    sizes = log_uniform(rng, (n, M))
    inputs = SwapInputs(rho_b=np.full(n, RHO_B), grad_pk=rng.normal(size=(n, 2)), c0=1.0, diffusivity=np.full(n, 1e-4))
    bounded = PairScheme(graph, 2)
    _, _, bound = bounded.edge_rates(sizes, inputs)
    active = bounded.classes[bounded.active_class(0)]
    dt = 7.0 * bounded.p_max / bound[active].max()
    report = bounded.advance(sizes.copy(), no_carried(sizes), dt, inputs, 0)
    assert report.max_substeps == int(np.ceil(bound[active].max() * dt / bounded.p_max)) == 7

    pairs = 20000  # one edge copied: two points of M cells, paired by z
    two = CellGraph(np.ones(2), np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0, 1]]), np.ones(1),
                    np.array([[1.0, 0.0]]))
    labels = np.vstack([np.full(pairs, 1e-3), np.full(pairs, 2e-3)])
    mixing = SwapInputs(rho_b=np.ones(2), diffusivity=np.full(2, 1.0))
    exact = PairScheme(two, 3, exact_substeps=True)
    report = exact.advance(labels, no_carried(labels), 1e6 * exact.stable_dt(labels, mixing), mixing, 0)
    assert report.max_substeps >= 10**6
    assert np.mean(labels[0] == 2e-3) == pytest.approx(0.5, abs=0.015)


def test_mill_with_a_step_above_the_critical_step_substeps(mill_kinematics):
    """Eight steps per revolution (Δt 5× the fixture's): the bounded pair scheme sub-steps,
    clips nothing, and the run conserves every cell."""
    kin = synthetic_mill_kinematics(steps_per_revolution=8, n_streamlines=3)
    result = run_mill(kin, MillConfig(M=8, crushing=False, exact_substeps=False, revolutions=2,
                                      output_revolutions=(0, 2), n_tracers=2, c0_per_s=0.005), progress=False)
    h = result.history
    assert h.max_substeps.max() > 1
    assert h.clipped_fraction.max() == 0.0  # recorded every step (history.csv, summary.json)
    np.testing.assert_array_equal(np.sort(h.output_sizes[-1], axis=None), np.sort(h.output_sizes[0], axis=None))


def test_paper_scheme_in_the_mill_clips_nothing_at_a_coarse_step():
    """The same mill with the paper scheme at a coarse step: local sub-steps (split further
    for cells that arrive during them) keep every probability ≤ p_max, so the history's
    clipped fraction stays 0 (it was 89 % of the decisions in the worst step before)."""
    kin = synthetic_mill_kinematics(steps_per_revolution=8, n_streamlines=3)
    result = run_mill(kin, MillConfig(M=8, crushing=False, scheme="paper", revolutions=2, output_revolutions=(0, 2),
                                      n_tracers=2, c0_per_s=0.005), progress=False)
    assert result.history.max_substeps.max() > 1
    assert result.history.clipped_fraction.max() == 0.0


# ------------------------------------------------------------ long runs


def test_1000_revolutions_stay_bounded_and_conserve_cells():
    """6000 steps (two rings of 6 points), all three mechanisms: the cell count (the mass:
    equal-mass cells) is constant, every tracer is still one cell, sizes stay in
    (0, feed max] and the quenched properties finite; without crushing the multiset of
    sizes is unchanged. One thread: on a loaded machine waking a second thread for
    12 points cost more than the work."""
    mill = synthetic_mill_kinematics(steps_per_revolution=6, n_streamlines=2)
    config = MillConfig(M=4, revolutions=1000, output_revolutions=(0, 1, 1000), frames_per_revolution=1, n_tracers=4)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        result = run_mill(mill, config, progress=False)
        uncrushed = run_mill(mill, replace(config, crushing=False), progress=False)
    finally:
        numba.set_num_threads(threads)
    h, state = result.history, result.state
    assert result.n_steps == 6000 and state.step == 6000
    assert state.sizes.shape == (12, 4)
    assert np.all(np.isfinite(state.sizes)) and np.all(state.sizes > 0) and state.sizes.max() <= 0.25
    assert np.all(np.isfinite(state.carried))
    tracer_ids = np.sort(state.carried[-1][state.carried[-1] >= 0])
    np.testing.assert_array_equal(tracer_ids, np.arange(4))
    assert np.all(h.tracer_point >= 0)
    assert np.all(np.diff(h.frame_mill_d50) <= 0)  # crushing only makes grains smaller
    np.testing.assert_array_equal(np.sort(uncrushed.state.sizes, axis=None),
                                  np.sort(uncrushed.history.output_sizes[0], axis=None))
    assert uncrushed.history.swaps.sum() > 1000


# ------------------------------------------------------------ non-finite inputs


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_density_and_c0_are_named(bad):
    rho = np.ones(3)
    rho[1] = bad
    with pytest.raises(ValueError, match="ρ_b"):
        SwapInputs(rho_b=rho)
    with pytest.raises(ValueError, match="c_o"):
        SwapInputs(rho_b=np.ones(3), grad_pk=np.zeros((3, 2)), c0=bad)


@pytest.mark.parametrize("name,mechanisms", [("fluctuating_velocity", {}), ("grad_pk_x", {}), ("grad_pk_y", {}),
                                             ("shear_rate", {}), ("pressure", {}), ("rho_b", {})])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_point_fields_stop_the_mill_naming_the_field(mill_kinematics, name, mechanisms, bad):
    fields = dict(mill_kinematics.point_fields)
    fields[name] = fields[name].copy()
    fields[name][7] = bad
    with pytest.raises(ValueError, match=f"{name}.*non-finite"):
        MillSolver(replace(mill_kinematics, point_fields=fields), MillConfig(M=4))


@pytest.mark.parametrize("key,value", [("c0_per_s", np.nan), ("c0_per_s", 0.0), ("mixing_l", np.inf),
                                       ("mixing_l", -1.0)])
def test_non_finite_or_non_positive_swap_constants_are_named(key, value):
    with pytest.raises(ValueError, match=key):
        MillConfig(**{key: value})


@pytest.mark.parametrize("name", [n for n in GRID_ARRAYS if n not in ("rho_b", "velocity_x", "velocity_y")])
def test_coarse_grained_fields_with_non_finite_values_inside_the_mask_are_rejected(tmp_path, name):
    """Any grid array of a fields.npz that is NaN inside the mask (a blown-up DEM, an
    empty kernel) stops the kinematics at load, naming the array and the file."""
    good = rigid_rotation_fields(radius=0.5, omega=1.0, cells=20)
    bad = getattr(good, name).copy()
    inside = np.argwhere(good.mask)[len(np.argwhere(good.mask)) // 2]
    bad[tuple(inside)] = np.nan
    arrays = {k: getattr(good, k) for k in ("x", "y", "mask", *GRID_ARRAYS)}
    arrays[name] = bad
    scalars = {k: getattr(good, k) for k in ("rho_m", "mean_diameter", "mill_radius", "omega", "slab_thickness",
                                            "charge_mass")}
    path = tmp_path / "fields.npz"
    stage_file.write_npz(path, {**arrays, **scalars}, "fields", "")
    with pytest.raises(ValueError, match=f"{path}.*'{name}'.*not finite"):
        load_fields(path)
    outside = getattr(good, name).copy()
    outside[~good.mask] = np.nan  # outside the charge nothing is read
    arrays[name] = outside
    stage_file.write_npz(path, {**arrays, **scalars}, "fields", "")
    load_fields(path)


# ------------------------------------------------------------ what a scene does not need (docs/model.md §1)


class ReadGuardedFields(dict):
    """Point fields whose forbidden entries raise on any read."""

    def __init__(self, values, forbidden):
        super().__init__(values)
        self.forbidden = set(forbidden)

    def __getitem__(self, key):
        if key in self.forbidden:
            raise AssertionError(f"the solver read {key!r}")
        return super().__getitem__(key)

    def get(self, key, default=None):
        if key in self.forbidden:
            raise AssertionError(f"the solver read {key!r}")
        return super().get(key, default)


@pytest.mark.parametrize("scheme_name", ["pair", "paper"])
@pytest.mark.parametrize("off,unread", [("mixing", ("shear_rate", "pressure")),
                                        ("segregation", ("grad_pk_x", "grad_pk_y")),
                                        ("crushing", ("fluctuating_velocity",))])
def test_a_mechanism_switched_off_never_reads_its_fields(mill_kinematics, scheme_name, off, unread):
    """The fields only an off mechanism needs are NaN-poisoned and read-guarded: the run
    succeeds and equals the run with the real arrays, bit for bit."""
    config = MillConfig(M=8, scheme=scheme_name, revolutions=1, output_revolutions=(0, 1), n_tracers=3,
                        **{off: False})
    real = run_mill(mill_kinematics, config, progress=False)
    poisoned = {k: (np.full_like(v, np.nan) if k in unread else v) for k, v in mill_kinematics.point_fields.items()}
    guarded = run_mill(replace(mill_kinematics, point_fields=ReadGuardedFields(poisoned, unread)), config,
                       progress=False)
    np.testing.assert_array_equal(guarded.state.sizes, real.state.sizes)
    np.testing.assert_array_equal(guarded.state.carried, real.state.carried)
    np.testing.assert_array_equal(guarded.history.swaps, real.history.swaps)


def test_crushing_alone_builds_no_swap_scheme_and_reads_only_v_prime(mill_kinematics):
    """Segregation and mixing off: no swap scheme exists (no histogram, gradient or swap
    kernel can run) and only ρ_b and v' are read."""
    fields = ReadGuardedFields(mill_kinematics.point_fields,
                               set(mill_kinematics.point_fields) - {"rho_b", "fluctuating_velocity"})
    kin = replace(mill_kinematics, point_fields=fields)
    config = MillConfig(M=8, segregation=False, mixing=False, revolutions=1, output_revolutions=(0, 1), n_tracers=3)
    assert [m.name for m in MillSolver(kin, config).mechanisms] == ["crushing"]
    result = run_mill(kin, config, progress=False)
    assert result.history.swaps.sum() == 0 and result.history.max_substeps.sum() == 0


# ------------------------------------------------------------ properties on random graphs


@settings(max_examples=20, deadline=None)
@given(n=st.integers(2, 20), M=st.integers(1, 8), seed=st.integers(0, 10**6),
       edge_fraction=st.floats(0.05, 1.0), volume_decades=st.floats(0.0, 6.0),
       which=st.sampled_from(range(len(SCHEMES))), dt_factor=st.floats(0.1, 20.0))
def test_swaps_conserve_on_random_graphs_of_unequal_volumes(n, M, seed, edge_fraction, volume_decades, which,
                                                             dt_factor):
    """Any graph (not planar, volumes over up to six decades), any M, either scheme and
    mode, Δt up to 20 Δt_c: each size keeps its number of cells and every carried array
    travels with its cell; nothing is clipped (the paper scheme: up to Δt_c)."""
    rng = np.random.default_rng(seed)
    graph = random_graph(rng, n, edge_fraction, volume_decades)
    name, options = SCHEMES[which]
    sizes = log_uniform(rng, (n, M))
    carried = np.stack([sizes * 5.0, np.arange(sizes.size, dtype=float).reshape(sizes.shape)])
    before = np.sort(sizes.ravel())
    inputs = SwapInputs(rho_b=np.full(n, RHO_B) * rng.uniform(0.5, 2.0, n), grad_pk=rng.normal(size=(n, 2)),
                        c0=rng.uniform(0.01, 10), diffusivity=rng.uniform(0, 1e-5, n))
    s = scheme(name, graph, M, options, seed=seed)
    for step in range(4):
        dt = s.stable_dt(sizes, inputs)
        report = s.advance(sizes, carried, dt_factor * (dt if np.isfinite(dt) else 1.0), inputs, step)
        if name == "pair" or dt_factor <= 1:
            assert report.clipped_fraction == 0.0
    np.testing.assert_array_equal(np.sort(sizes.ravel()), before)
    np.testing.assert_array_equal(carried[0], 5.0 * sizes)
    np.testing.assert_array_equal(np.sort(carried[1].ravel()), np.arange(sizes.size))


def _relabelled(graph, inputs):
    """Cells k -> n-1-k: edge (i, j) becomes (n-1-j, n-1-i), its normal reversed."""
    n = graph.n_cells
    graph_r = CellGraph(graph.volumes[::-1], graph.centres[::-1], (n - 1 - graph.edges)[:, ::-1],
                        graph.edge_lengths, -graph.edge_normals)
    inputs_r = SwapInputs(rho_b=inputs.rho_b[::-1], grad_pk=inputs.grad_pk[::-1], c0=inputs.c0,
                          diffusivity=inputs.diffusivity[::-1])
    return graph_r, inputs_r


@settings(max_examples=30, deadline=None)
@given(n=st.integers(2, 25), M=st.integers(1, 12), seed=st.integers(0, 10**6), edge_fraction=st.floats(0.05, 1.0))
def test_swap_rates_do_not_depend_on_the_labelling_of_random_graphs(n, M, seed, edge_fraction):
    """Swap symmetry: relabelling the cells of a random graph (edge i→j becomes j'→i',
    normal reversed) reverses the pair scheme's segregation coefficient, keeps its mixing
    rate and bound, and permutes the paper scheme's Δt_c of every point."""
    rng = np.random.default_rng(seed)
    graph = random_graph(rng, n, edge_fraction, volume_decades=3.0)
    sizes = log_uniform(rng, (n, M))
    inputs = SwapInputs(rho_b=rng.uniform(1000, 2000, n), grad_pk=rng.normal(size=(n, 2)), c0=1.0,
                        diffusivity=rng.uniform(0, 1e-4, n))
    graph_r, inputs_r = _relabelled(graph, inputs)
    sizes_r = np.ascontiguousarray(sizes[::-1])
    seg, mix, bound = PairScheme(graph, 1).edge_rates(sizes, inputs)
    seg_r, mix_r, bound_r = PairScheme(graph_r, 1).edge_rates(sizes_r, inputs_r)
    np.testing.assert_allclose(seg_r, -seg, rtol=1e-11, atol=1e-300)
    np.testing.assert_allclose(mix_r, mix, rtol=1e-11)
    np.testing.assert_allclose(bound_r, bound, rtol=1e-11)
    size_range = (1e-3, 1e-1)
    dt_c = make_scheme("paper", graph, 1, M, size_range).critical_dt(sizes, inputs)
    dt_c_r = make_scheme("paper", graph_r, 1, M, size_range).critical_dt(sizes_r, inputs_r)
    np.testing.assert_allclose(dt_c_r[::-1], dt_c, rtol=1e-9)
