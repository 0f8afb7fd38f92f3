"""Swap schemes: exact conservation, the expected flux they state, determinism."""
import numba
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hetmill.common.graph import CellGraph
from hetmill.model.mechanisms.swaps import PairScheme, PaperScheme, SwapInputs, make_scheme
from hetmill.scenes.validation.lattices import structured_lattice, voronoi_lattice

RHO_B = 1500.0


def random_state(rng, n_points, M, polydisperse=True):
    if polydisperse:
        return np.exp(rng.uniform(np.log(0.5e-3), np.log(2e-3), (n_points, M)))
    return np.where(rng.random((n_points, M)) < 0.5, 0.5e-3, 1e-3)


def both_mechanisms(graph, rng, D=1e-6):
    n = graph.n_cells
    return SwapInputs(rho_b=np.full(n, RHO_B), grad_pk=rng.normal(size=(n, 2)), c0=1.0,
                      diffusivity=np.full(n, D))


def scheme_for(name, graph, M, seed=3, **options):
    return make_scheme(name, graph, seed, M, (0.5e-3, 2e-3), n_species=0, **options)


# ------------------------------------------------------------------ conservation


@pytest.mark.parametrize("name", ["pair", "paper"])
@pytest.mark.parametrize("lattice", ["structured", "unstructured"])
def test_every_step_conserves_the_cells_of_each_size(name, lattice):
    rng = np.random.default_rng(5)
    graph = structured_lattice(12, 9, 0.012, 0.009) if lattice == "structured" else voronoi_lattice(120, 0.01, 0.01, 4)
    M = 17
    sizes = random_state(rng, graph.n_cells, M)
    carried = np.stack([sizes * 7.0, -sizes])  # arrays that must travel with their cell
    before = np.sort(sizes.ravel())
    scheme = scheme_for(name, graph, M)
    inputs = both_mechanisms(graph, rng)
    dt = 0.5 * scheme.stable_dt(sizes, inputs)
    swaps = 0
    for step in range(30):
        swaps += scheme.advance(sizes, carried, dt, inputs, step).swaps
        np.testing.assert_array_equal(np.sort(sizes.ravel()), before)
    assert swaps > 0
    np.testing.assert_array_equal(carried[0], sizes * 7.0)
    np.testing.assert_array_equal(carried[1], -sizes)


@settings(max_examples=25, deadline=None)
@given(n_points=st.integers(3, 60), M=st.integers(1, 12), seed=st.integers(0, 10**6),
       scheme_name=st.sampled_from(["pair", "paper"]), permute=st.booleans())
@example(n_points=3, M=1, seed=9414, scheme_name="paper", permute=False)  # no rate anywhere: stable_dt() is inf
def test_conservation_on_random_graphs_and_states(n_points, M, seed, scheme_name, permute):
    rng = np.random.default_rng(seed)
    graph = voronoi_lattice(n_points, 1.0, 0.5, seed)
    sizes = random_state(rng, graph.n_cells, M)
    carried = sizes[None] * 3.0
    before = np.sort(sizes.ravel())
    options = {"permute": permute} if scheme_name == "pair" else {}
    scheme = scheme_for(scheme_name, graph, M, seed=seed, **options)
    inputs = both_mechanisms(graph, rng, D=rng.uniform(0, 1e-2))
    dt = scheme.stable_dt(sizes, inputs)
    for step in range(5):
        scheme.advance(sizes, carried, dt * 3.0, inputs, step)  # above Δt_c: sub-steps
    np.testing.assert_array_equal(np.sort(sizes.ravel()), before)
    np.testing.assert_array_equal(carried[0], sizes * 3.0)


def test_pair_swaps_are_symmetric_and_never_exceed_p_max():
    rng = np.random.default_rng(2)
    graph = voronoi_lattice(80, 0.01, 0.01, 2)
    sizes = random_state(rng, graph.n_cells, 30)
    scheme = PairScheme(graph, seed=1)
    inputs = both_mechanisms(graph, rng, D=1e-3)
    seg, mix, bound = scheme.edge_rates(sizes, inputs)
    dt = 10 * scheme.stable_dt(sizes, inputs)
    substeps = np.maximum(1, np.ceil(bound * dt / scheme.p_max))
    assert np.all(bound * dt / substeps <= scheme.p_max + 1e-12)
    # relabel the cells k -> n-1-k: every edge (i, j) becomes (n-1-j, n-1-i) with the
    # normal reversed; the swap probability of a pair must not depend on the labelling
    n = graph.n_cells
    relabelled = CellGraph(graph.volumes[::-1], graph.centres[::-1], (n - 1 - graph.edges)[:, ::-1],
                           graph.edge_lengths, -graph.edge_normals)
    seg_r, mix_r, bound_r = PairScheme(relabelled, 1).edge_rates(sizes[::-1].copy(), both_mechanisms_at(relabelled, inputs))
    np.testing.assert_allclose(seg_r, -seg, rtol=1e-12)
    np.testing.assert_allclose(mix_r, mix, rtol=1e-12)
    np.testing.assert_allclose(bound_r, bound, rtol=1e-12)
    assert np.all(mix > 0)


def both_mechanisms_at(relabelled_graph, inputs):
    """The same per-point inputs, in the reversed cell order of a relabelled graph."""
    return SwapInputs(rho_b=inputs.rho_b[::-1], grad_pk=inputs.grad_pk[::-1], c0=inputs.c0,
                      diffusivity=inputs.diffusivity[::-1])


# ------------------------------------------------------------------ expected flux


def replicated_edge(n_copies, normal, volumes, length=1e-3):
    """n_copies disjoint copies of one face: one step is n_copies independent trials."""
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    centres_i = np.zeros((n_copies, 2)) + np.arange(n_copies)[:, None] * 10.0
    centres_j = centres_i + normal * 1e-3
    centres = np.empty((2 * n_copies, 2))
    centres[0::2], centres[1::2] = centres_i, centres_j
    edges = np.column_stack([np.arange(0, 2 * n_copies, 2), np.arange(1, 2 * n_copies, 2)])
    return CellGraph(np.tile(volumes, n_copies), centres, edges, np.full(n_copies, length),
                     np.tile(normal, (n_copies, 1)))


def bin_index(sizes, edges_of_bins):
    return np.digitize(sizes, edges_of_bins)


def pair_stated_count_flux(state_i, state_j, a, b, permute, bins):
    """E[net number of cells of each bin crossing i→j] in one activation."""
    n_bins = len(bins) + 1
    flux = np.zeros(n_bins)
    M = len(state_i)
    pairs = [(z, zp) for z in range(M) for zp in range(M)] if permute else [(z, z) for z in range(M)]
    weight = 1.0 / M if permute else 1.0
    bi, bj = bin_index(state_i, bins), bin_index(state_j, bins)
    for z, zp in pairs:
        p = b + max(0.0, a * (1.0 / state_j[zp] - 1.0 / state_i[z]))
        flux[bi[z]] += weight * p
        flux[bj[zp]] -= weight * p
    return flux


def paper_stated_count_flux(state_i, state_j, P_i, P_j, bins):
    """First-order E[net cells of each bin crossing i→j]: initiators of i with
    probabilities P_i toward j swap with a uniform partner of j, and vice versa."""
    n_bins = len(bins) + 1
    bi, bj = bin_index(state_i, bins), bin_index(state_j, bins)
    frac_i = np.bincount(bi, minlength=n_bins) / len(state_i)
    frac_j = np.bincount(bj, minlength=n_bins) / len(state_j)
    flux = np.zeros(n_bins)
    for b in range(n_bins):
        flux[b] += np.sum(P_i[bi == b]) * (1 - frac_j[b]) - np.sum(P_i[bi != b]) * frac_j[b]
        flux[b] -= np.sum(P_j[bj == b]) * (1 - frac_i[b]) - np.sum(P_j[bj != b]) * frac_i[b]
    return flux


def measured_count_flux(scheme, state_i, state_j, inputs, dt, n_copies, bins, step=0):
    sizes = np.empty((2 * n_copies, len(state_i)))
    sizes[0::2], sizes[1::2] = state_i, state_j
    carried = np.zeros((0,) + sizes.shape)
    n_bins = len(bins) + 1
    before = np.stack([np.bincount(bin_index(row, bins), minlength=n_bins) for row in sizes[0::2]])
    scheme.advance(sizes, carried, dt, inputs, step)
    after = np.stack([np.bincount(bin_index(row, bins), minlength=n_bins) for row in sizes[0::2]])
    per_trial = (before - after).astype(float)  # cells of each bin that left i for j
    return per_trial.mean(axis=0), per_trial.std(axis=0, ddof=1) / np.sqrt(n_copies)


EDGES = {"structured": dict(normal=[0.0, 1.0], volumes=[1e-6, 1e-6]),
         "unstructured": dict(normal=[0.6, 0.8], volumes=[0.7e-6, 1.3e-6])}


def two_states(kind, M, rng, equal=False):
    if kind == "bidisperse":
        state_i = np.where(np.arange(M) < M // 3, 1e-3, 0.5e-3)
        state_j = state_i.copy() if equal else np.where(np.arange(M) >= M // 3, 1e-3, 0.5e-3)
        bins = np.array([0.75e-3])
    else:
        state_i = np.exp(rng.uniform(np.log(0.5e-3), np.log(2e-3), M))
        state_j = rng.permutation(state_i) if equal else np.exp(rng.uniform(np.log(0.5e-3), np.log(2e-3), M))
        bins = np.array([0.7e-3, 1.0e-3, 1.4e-3])
    return state_i, state_j, bins


def replicated_trial(edge, kind, mechanism, n_copies, seed, M=24):
    """n_copies independent copies of one face between two given states, with
    one mechanism on: the graph, the states, the bins, the inputs and the sizes."""
    rng = np.random.default_rng(seed)
    graph = replicated_edge(n_copies, **EDGES[edge])
    state_i, state_j, bins = two_states(kind, M, rng)
    n = graph.n_cells
    grad_pk = np.tile([0.3, 1.0], (n, 1)) if mechanism == "segregation" else None
    diffusivity = np.full(n, 2e-4) if mechanism == "mixing" else None
    inputs = SwapInputs(rho_b=np.full(n, RHO_B), grad_pk=grad_pk, c0=1e-3, diffusivity=diffusivity)
    sizes = np.empty((n, M))
    sizes[0::2], sizes[1::2] = state_i, state_j
    return graph, state_i, state_j, bins, inputs, sizes


@pytest.mark.parametrize("edge", ["structured", "unstructured"])
@pytest.mark.parametrize("kind", ["bidisperse", "polydisperse"])
@pytest.mark.parametrize("mechanism", ["segregation", "mixing"])
@pytest.mark.parametrize("permute", [False, True])
def test_pair_scheme_expected_flux_is_the_stated_flux(edge, kind, mechanism, permute):
    graph, state_i, state_j, bins, inputs, sizes = replicated_trial(edge, kind, mechanism, 40000, seed=11)
    scheme = PairScheme(graph, seed=17, permute=permute)
    seg, mix, bound = scheme.edge_rates(sizes, inputs)
    dt = 0.3 / bound[0]  # well inside p_max: one sub-step
    stated = pair_stated_count_flux(state_i, state_j, seg[0] * dt, mix[0] * dt, permute, bins)
    mean, error = measured_count_flux(scheme, state_i, state_j, inputs, dt, graph.n_edges, bins)
    assert np.all(np.abs(mean - stated) <= 4.5 * error + 1e-12), (mean, stated, error)
    assert np.abs(stated).max() > 10 * error.max()  # the test can see a wrong flux


@pytest.mark.parametrize("edge", ["structured", "unstructured"])
@pytest.mark.parametrize("kind", ["bidisperse", "polydisperse"])
def test_pair_segregation_flux_equals_continuum_flux_for_equal_states(edge, kind):
    """With both sides holding the same state (random pairing), the stated flux
    is the continuum flux ρ* φ_b û_b·n l Δt, in cells of mass ρ* V̄/M."""
    rng = np.random.default_rng(8)
    M = 30
    graph = replicated_edge(1, **EDGES[edge])
    state_i, state_j, bins = two_states(kind, M, rng, equal=True)
    grad_pk = np.array([0.3, 1.0])
    c0 = 1e-3
    inputs = SwapInputs(rho_b=np.full(2, RHO_B), grad_pk=np.tile(grad_pk, (2, 1)), c0=c0)
    scheme = PairScheme(graph, seed=1, permute=True)
    sizes = np.vstack([state_i, state_j])
    seg, _, _ = scheme.edge_rates(sizes, inputs)
    dt = 1e-3
    stated = pair_stated_count_flux(state_i, state_j, seg[0] * dt, 0.0, True, bins)
    harmonic = M / np.sum(1 / state_i)
    velocity_n = (1 - harmonic / state_i) * (grad_pk @ graph.edge_normals[0]) / (RHO_B * c0)
    mean_volume = graph.volumes.mean()
    continuum = np.bincount(bin_index(state_i, bins), velocity_n, minlength=len(bins) + 1) / M \
        * graph.edge_lengths[0] * dt * M / mean_volume  # count units: ρ* φ_b û l Δt / (ρ* V̄/M)
    np.testing.assert_allclose(stated, continuum, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("edge", ["structured", "unstructured"])
@pytest.mark.parametrize("kind", ["bidisperse", "polydisperse"])
@pytest.mark.parametrize("mechanism", ["segregation", "mixing"])
def test_paper_scheme_expected_flux_is_the_stated_flux(edge, kind, mechanism):
    graph, state_i, state_j, bins, inputs, sizes = replicated_trial(edge, kind, mechanism, 60000, seed=13)
    n_bins = 2 if kind == "bidisperse" else 4
    scheme = PaperScheme(graph, seed=19, n_bins=n_bins, size_range=(0.5e-3, 2e-3 if kind != "bidisperse" else 1e-3))
    fields = scheme.point_fields(sizes, inputs)
    rates = _paper_rates(scheme, sizes, fields)
    dt = 0.004 / rates.max()  # small P: partner collisions (second order) stay below the noise
    P_i, P_j = rates[0] * dt, rates[1] * dt
    binned = np.array(bins)
    stated = paper_stated_count_flux(state_i, state_j, P_i, P_j, binned)
    mean, error = measured_count_flux(scheme, state_i, state_j, inputs, dt, graph.n_edges, binned)
    assert np.all(np.abs(mean - stated) <= 4.5 * error + 1e-12), (mean, stated, error)
    assert np.abs(stated).max() > 10 * error.max()


def _paper_rates(scheme, sizes, fields):
    """⟨f⟩ of every cell of the first two points toward their only face."""
    from hetmill.model.mechanisms.swaps.paper import _cell_face_rates

    face_harmonic, _, _, drift, diffusivity, phi, grad = fields
    position = scheme.bin_positions(sizes)
    rates = np.zeros((2, sizes.shape[1]))
    buffer = np.empty(1)
    for i in range(2):
        for z in range(sizes.shape[1]):
            rates[i, z] = _cell_face_rates(sizes[i, z], position[i, z], phi.shape[1], i, face_harmonic, drift,
                                           diffusivity, phi, grad, scheme.graph.neighbour_start,
                                           scheme._neighbour_normal, scheme._neighbour_l_over_v, buffer)
    return rates


# ------------------------------------------------------------------ determinism, errors


@pytest.mark.parametrize("name", ["pair", "paper"])
def test_same_seed_same_result_whatever_the_thread_count(name):
    rng = np.random.default_rng(1)
    graph = voronoi_lattice(300, 0.02, 0.02, 1)
    initial = random_state(rng, graph.n_cells, 40)
    inputs = both_mechanisms(graph, rng, D=1e-4)
    results = []
    threads_before = numba.get_num_threads()
    try:
        for threads in (1, numba.config.NUMBA_NUM_THREADS):
            numba.set_num_threads(threads)
            sizes = initial.copy()
            scheme = scheme_for(name, graph, 40, seed=9)
            dt = scheme.stable_dt(sizes, inputs)
            for step in range(10):
                scheme.advance(sizes, np.zeros((0,) + sizes.shape), dt, inputs, step)
            results.append(sizes)
    finally:
        numba.set_num_threads(threads_before)
    np.testing.assert_array_equal(results[0], results[1])
    assert not np.array_equal(results[0], initial)


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="∇p_k"):
        SwapInputs(rho_b=np.ones(2), grad_pk=np.array([[0, np.nan], [0, 1]]))
    with pytest.raises(ValueError, match="c_o"):
        SwapInputs(rho_b=np.ones(2), grad_pk=np.zeros((2, 2)), c0=-1.0)
    with pytest.raises(ValueError, match="diffusivity"):
        SwapInputs(rho_b=np.ones(2), diffusivity=np.array([1.0, np.inf]))
    with pytest.raises(ValueError, match="unknown scheme"):
        make_scheme("upwind", structured_lattice(2, 2, 1, 1), 1, 4, (1e-3, 2e-3))
    scheme = PairScheme(structured_lattice(2, 2, 1, 1), 1)
    with pytest.raises(ValueError, match="M"):
        scheme.advance(np.zeros((4, 0)), np.zeros((0, 4, 0)), 1.0, SwapInputs(rho_b=np.ones(4)), 0)


# ------------------------------------------------------------------ thinning bounds, lattices


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10**6), M=st.integers(1, 40), polydisperse=st.booleans(),
       segregation=st.booleans(), mixing=st.booleans())
def test_paper_rate_bound_covers_every_cell(seed, M, polydisperse, segregation, mixing):
    """The paper scheme skips the rates of cells whose draw is above the point's
    bound × Δt: that is exact only if no cell's Σ_k ⟨f_k⟩ exceeds the bound."""
    from hetmill.model.mechanisms.swaps.paper import _cell_face_rates

    rng = np.random.default_rng(seed)
    graph = voronoi_lattice(40, 0.01, 0.01, seed)
    sizes = random_state(rng, graph.n_cells, M, polydisperse)
    n = graph.n_cells
    inputs = SwapInputs(rho_b=np.full(n, RHO_B), grad_pk=rng.normal(size=(n, 2)) if segregation else None,
                        diffusivity=rng.uniform(0, 1e-6, n) if mixing or not segregation else None)
    scheme = PaperScheme(graph, seed=1, n_bins=max(1, int(round(np.sqrt(M)))), size_range=(0.5e-3, 2e-3))
    fields = scheme.point_fields(sizes, inputs)
    face_harmonic, _, _, drift, diffusivity, phi, grad = fields
    bound = scheme.rate_bounds(fields)
    position = scheme.bin_positions(sizes)
    buffer = np.empty(16)
    for i in range(n):
        worst = max(_cell_face_rates(sizes[i, z], position[i, z], phi.shape[1], i, face_harmonic, drift, diffusivity,
                                     phi, grad, graph.neighbour_start, scheme._neighbour_normal,
                                     scheme._neighbour_l_over_v, buffer) for z in range(M))
        assert worst <= bound[i]


def test_lloyd_relaxation_evens_the_voronoi_volumes_and_keeps_the_square():
    raw = voronoi_lattice(400, 0.02, 0.02, 3)
    relaxed = voronoi_lattice(400, 0.02, 0.02, 3, lloyd_iterations=30)
    for graph in (raw, relaxed):
        assert graph.volumes.sum() == pytest.approx(0.02 * 0.02, rel=1e-12)
        assert np.all((graph.centres > 0) & (graph.centres < 0.02))
    spread = [g.volumes.std() / g.volumes.mean() for g in (raw, relaxed)]
    assert spread[1] < 0.5 * spread[0]
    with pytest.raises(ValueError, match="lloyd_iterations"):
        voronoi_lattice(10, 1.0, 1.0, 1, lloyd_iterations=-1)
