"""The crushing laws (docs/model.md §4, docs/crushing.md): quenched properties, strike rate, break
rule, cushioning, fragments; the damage, coordination and annealed laws; the config key."""
import numba
import numpy as np
import pytest
from scipy import stats

from hetmill.model.mechanisms.crushing import DAMAGE, IMPACT_FACTOR, LAWS, STRENGTH, CrushingParameters, KineticCrushing, make_law
from hetmill.model.mechanisms.crushing.kernel import damage_increment
from hetmill.model.mechanisms.segregation import point_size_statistics

P = CrushingParameters(model="quenched")


def cells(sizes, strength, impact=1.0):
    sizes = np.array(sizes, dtype=float)
    carried = np.zeros((3,) + sizes.shape)
    carried[STRENGTH] = strength
    carried[IMPACT_FACTOR] = impact
    return sizes, carried


def test_parameters_reject_bad_values():
    with pytest.raises(ValueError, match="free_path_ratio"):
        CrushingParameters(free_path_ratio=0.0)
    with pytest.raises(ValueError, match="unknown keys"):
        CrushingParameters.from_dict({"sigma": 1.0})
    with pytest.raises(ValueError, match="model must be one of"):
        CrushingParameters.from_dict({"model": "tavares"})
    with pytest.raises(ValueError, match=r"\['protection_ratio'\] not used by model 'quenched'"):
        CrushingParameters.from_dict({"model": "quenched", "protection_ratio": 2.0})
    with pytest.raises(ValueError, match=r"protection_ratio must lie in \[1, inf\) \(got 0.5\)"):
        CrushingParameters.from_dict({"model": "coordination", "protection_ratio": 0.5})
    with pytest.raises(ValueError, match="damage_exponent"):
        CrushingParameters.from_dict({"model": "damage", "damage_exponent": -1.0})


def test_initial_strength_follows_the_weibull_size_effect():
    sizes = np.repeat(np.geomspace(0.005, 0.25, 20)[:, None], 5000, axis=1)
    carried = np.zeros((2,) + sizes.shape)
    KineticCrushing(P, seed=3).initial_properties(sizes, carried)
    scale = P.strength_reference * (sizes[:, 0] / P.reference_size) ** (-3 / P.strength_modulus)
    # (σ_c/σ_0)^w_s is Exp(1) for a Weibull(w_s, σ_0): mean 1 at every size
    reduced = np.mean((carried[STRENGTH] / scale[:, None]) ** P.strength_modulus, axis=1)
    assert np.allclose(reduced, 1.0, atol=0.06)
    assert np.mean(carried[IMPACT_FACTOR] ** P.velocity_modulus) == pytest.approx(1.0, abs=0.02)


def test_strike_probability_is_one_minus_exp():
    s, v_prime, dt = 0.05, 0.2, 0.01
    sizes, carried = cells(np.full((200, 500), s), strength=0.0)
    KineticCrushing(P, seed=5).crush(sizes, carried, np.full(200, v_prime), dt, step=1)
    broken = sizes < s
    expected = 1 - np.exp(-v_prime / (P.free_path_ratio * s) * dt)
    assert broken.mean() == pytest.approx(expected, abs=4 * np.sqrt(expected / broken.size))


def test_breaks_only_above_strength():
    v_prime = 50.0  # struck with certainty
    stress = P.rho_m * (P.impact_speed_coefficient * v_prime ** P.impact_speed_exponent) ** 2
    sizes, carried = cells(np.full((2, 1), 0.1), strength=np.array([[0.99 * stress], [1.01 * stress]]))
    law = KineticCrushing(P, seed=1)
    assert law.crush(sizes, carried, np.full(2, v_prime), 1.0, step=1) == 1
    assert sizes[0, 0] < 0.1 and sizes[1, 0] == 0.1
    # the fragment got new quenched properties: a stronger (smaller) cell
    assert carried[STRENGTH, 0, 0] != pytest.approx(0.99 * stress)


def test_cushioning_by_smaller_neighbours():
    v_prime = 50.0
    stress = P.rho_m * (P.impact_speed_coefficient * v_prime ** P.impact_speed_exponent) ** 2
    # cell 0 is big and weak, between neighbours of its size (row 0) or 1 mm fines (row 1)
    sizes, carried = cells([[0.1, 0.1, 0.1], [0.1, 0.0009, 0.0009]], strength=1e12)
    carried[STRENGTH, :, 0] = 0.5 * stress
    KineticCrushing(P, seed=2).crush(sizes, carried, np.full(2, v_prime), 1.0, step=1)
    assert sizes[0, 0] < 0.1          # χ = 1: breaks
    assert sizes[1, 0] == 0.1         # χ = (2·0.9/100.9)² ≈ 3e-4: cushioned


def test_fragment_sizes_are_truncated_weibull():
    sizes, carried = cells(np.full((100, 400), 0.1), strength=0.0)
    KineticCrushing(P, seed=9).crush(sizes, carried, np.full(100, 1e3), 1.0, step=2)
    x = (sizes / 0.1).ravel()
    assert np.all((x > 0) & (x < 1))
    truncated = stats.truncweibull_min(P.fragment_shape, 0.0, 1.0 / P.fragment_scale, scale=P.fragment_scale)
    assert stats.kstest(x, truncated.cdf).pvalue > 1e-3


def test_cells_below_min_size_never_break():
    sizes, carried = cells(np.full((4, 50), 0.5 * P.min_breakable_size), strength=0.0)
    before = sizes.copy()
    assert KineticCrushing(P, seed=1).crush(sizes, carried, np.full(4, 1e3), 1.0, step=1) == 0
    assert np.array_equal(sizes, before)


def feed(n_points=50, M=100, seed=0):
    rng = np.random.default_rng(seed)
    return np.exp(rng.uniform(np.log(0.01), np.log(0.25), (n_points, M)))


def test_rows_each_law_carries():
    assert {name: shape.n_properties for name, shape in LAWS.items()} == {
        "quenched": 2, "damage": 3, "coordination": 2, "annealed": 1, "t10": 2}


@pytest.mark.parametrize("model", ["quenched", "coordination"])
def test_quenched_laws_stop_breaking_on_a_frozen_neighbourhood(model):
    sizes = feed()
    law = make_law({"model": model}, seed=4)
    carried = np.zeros((law.n_properties,) + sizes.shape)
    law.initial_properties(sizes, carried)
    v = np.full(sizes.shape[0], 1.0)
    breaks = [law.crush(sizes, carried, v, 0.05, step) for step in range(1, 301)]
    assert sum(breaks[:20]) > 500   # of 5000 cells
    assert sum(breaks[200:]) == 0


def test_annealed_law_stops_only_where_cushioned():
    """A frozen point of 1.5 mm fines and one 0.1 m cell: the coarse cell is struck every
    step and, alone, breaks at once, but embedded in the fines (s > r_c × Sauter mean)
    it never breaks; the fines, under loads far below their strength, never break either."""
    law = make_law({"model": "annealed", "protection_ratio": 3.0}, seed=2)
    sizes = np.full((2, 50), 0.0015)
    sizes[0, :] = 0.1               # point 0: coarse cells only (χ = 1)
    sizes[1, 0] = 0.1               # point 1: one coarse cell among fines (χ = 0)
    carried = np.zeros((law.n_properties,) + sizes.shape)
    law.initial_properties(sizes, carried)
    carried[STRENGTH, :, 0] = 10.0  # far below any load
    carried[STRENGTH, 1, 1:] = 1e9  # fines: far above any load
    for step in range(1, 201):
        law.crush(sizes, carried, np.full(2, 1.0), 0.05, step)
    assert sizes[0, 0] < 0.1
    assert sizes[1, 0] == 0.1 and np.all(sizes[1, 1:] == 0.0015)


def test_a_given_cushion_size_replaces_the_points_sauter_mean():
    """crush(cushion_size=...): each slot's own Sauter mean given explicitly is the law itself,
    bit for bit; a size below 1/r_c (r_c = 2) of the smallest cell's embeds every cell (χ = 0:
    nothing breaks)."""
    start = feed(40, 32, seed=3)
    runs = []
    for given in (None, "own", "fine"):
        sizes = start.copy()
        law = make_law({"model": "coordination"}, seed=5)
        carried = np.zeros((law.n_properties,) + sizes.shape)
        law.initial_properties(sizes, carried)
        for step in range(1, 30):
            if given is None:
                law.crush(sizes, carried, np.full(40, 1.5), 0.05, step)
            else:
                own = point_size_statistics(sizes)[0]
                law.crush(sizes, carried, np.full(40, 1.5), 0.05, step,
                          own if given == "own" else np.full(40, 0.01 / 2.5))
        runs.append(sizes)
    assert np.array_equal(runs[0], runs[1]) and np.any(runs[0] < start)
    assert np.array_equal(runs[2], start)
    for model in ("quenched", "t10"):  # laws that do not read a point's Sauter mean refuse one
        law = make_law(law_values(model), seed=5)
        carried = np.zeros((law.n_properties,) + start.shape)
        law.initial_properties(start, carried)
        with pytest.raises(ValueError, match="does not use a given cushion_size"):
            law.crush(start.copy(), carried, np.full(40, 1.5), 0.05, 1, np.full(40, 0.01))


def test_annealed_law_draws_the_impact_factor_at_every_impact():
    """Same cells, same load: with ξ drawn per impact the fraction that breaks in one
    step is P(ξ² > σ_c / (ρ_m (a_v v'^b_v)²)) = exp(−(σ_c/σ_1)^(w_v/2))."""
    law = make_law({"model": "annealed", "protection_ratio": 3.0}, seed=3)
    v_prime = 50.0
    unit = P.rho_m * (P.impact_speed_coefficient * v_prime ** P.impact_speed_exponent) ** 2
    sizes = np.full((200, 200), 0.05)
    carried = np.full((1,) + sizes.shape, unit)  # σ_c = load at ξ = 1
    law.crush(sizes, carried, np.full(200, v_prime), 1.0, step=1)
    expected = np.exp(-1.0)
    assert (sizes < 0.05).mean() == pytest.approx(expected, abs=4 * np.sqrt(expected / sizes.size))


def test_damage_increment_is_the_tavares_king_root():
    for gamma in (2.0, 5.0):
        for e in (0.05, 0.3, 0.6):
            d = damage_increment(e, gamma)
            assert 0 < d < 1
            assert d == pytest.approx((2 * gamma * e / (2 * gamma + 5 - 5 * d)) ** (2 * gamma / 5), rel=1e-6)
    assert damage_increment(0.3, 5.0) > damage_increment(0.1, 5.0)


def test_damage_never_decreases_and_repeated_impacts_break_a_cell():
    """Loads at 60 % of strength never break a quenched cell; with damage the same cell
    weakens at every impact (D rises monotonically) and breaks within a few impacts."""
    law = make_law({"model": "damage"}, seed=5)
    v_prime = 50.0  # struck at every step
    stress = P.rho_m * (P.impact_speed_coefficient * v_prime ** P.impact_speed_exponent) ** 2
    sizes = np.full((40, 1), 0.1)  # one cell per point: its own neighbour, χ = 1
    carried = np.zeros((3,) + sizes.shape)
    carried[STRENGTH] = stress / 0.6
    carried[IMPACT_FACTOR] = 1.0
    previous = carried[DAMAGE].copy()
    broken_at = np.full(40, -1)
    for step in range(1, 30):
        law.crush(sizes, carried, np.full(40, v_prime), 1.0, step)
        new = (sizes[:, 0] < 0.1) & (broken_at < 0)
        broken_at[new] = step
        intact = broken_at < 0
        assert np.all(carried[DAMAGE][intact] >= previous[intact])
        assert np.all(carried[DAMAGE][intact] > 0)
        previous = carried[DAMAGE].copy()
    assert np.all(broken_at > 1)                    # the first impact is sub-critical
    assert np.all(broken_at < 10)                   # and damage breaks every cell soon after
    assert np.all(carried[DAMAGE] < 1)              # fragments start undamaged, then take their own


def test_damage_law_never_breaks_unloaded_cells():
    law = make_law({"model": "damage"}, seed=6)
    sizes = np.full((3, 20), 0.05)
    carried = np.zeros((3,) + sizes.shape)
    law.initial_properties(sizes, carried)
    for step in range(1, 50):
        law.crush(sizes, carried, np.zeros(3), 0.05, step)
    assert np.all(sizes == 0.05) and np.all(carried[DAMAGE] == 0)


def law_values(model: str) -> dict:
    """`crushing_law:` of the named law; the t10 law's strikes share 50 W/kg (their rates scaled
    down, so the budget's path is tested too)."""
    return {"model": model, **({"power_per_mass": 50.0} if LAWS[model].appearance == "t10" else {})}


@pytest.mark.parametrize("model", sorted(LAWS))
def test_mass_is_conserved_and_cells_only_shrink(model):
    """Cells have equal masses and a break keeps the cell (its mass) and shrinks it: every
    point keeps M finite cells, and no cell ever grows."""
    sizes = feed(30, 64, seed=2)
    law = make_law(law_values(model), seed=7)
    carried = np.zeros((law.n_properties,) + sizes.shape)
    law.initial_properties(sizes, carried)
    previous = sizes.copy()
    total = 0
    for step in range(1, 40):
        total += law.crush(sizes, carried, np.linspace(0.1, 2.0, 30), 0.02, step)
        assert sizes.shape == (30, 64) and np.all(np.isfinite(sizes)) and np.all(sizes > 0)
        assert np.all(sizes <= previous)
        assert np.count_nonzero(sizes < previous) <= total
        previous = sizes.copy()
    assert total > 0


@pytest.mark.parametrize("model", sorted(LAWS))
def test_same_result_with_one_and_two_threads(model):
    start = feed(300, 64, seed=1)
    results = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        sizes = start.copy()
        law = make_law(law_values(model), seed=11)
        carried = np.zeros((law.n_properties,) + sizes.shape)
        law.initial_properties(sizes, carried)
        for step in range(1, 20):
            law.crush(sizes, carried, np.linspace(0.05, 2.0, 300), 0.02, step)
        results.append((sizes, carried))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert np.array_equal(results[0][0], results[1][0]) and np.array_equal(results[0][1], results[1][1])


@pytest.mark.parametrize("model", sorted(LAWS))
def test_swaps_move_every_carried_property_with_its_cell(model, mill_kinematics):
    """Segregation + mixing on the synthetic mill with this law's carried layout: every
    cell's (size, properties..., tracer) tuple is found unchanged after the swaps (the
    steps run without the crushing mechanism, which would change sizes)."""
    from hetmill.model.config import MillConfig
    from hetmill.model.mechanisms.crushing import KineticCrushing
    from hetmill.model.solver import MillSolver

    config = MillConfig(M=8, seed=3, c0_per_s=0.01, revolutions=1, output_revolutions=(0, 1),
                        n_tracers=4, crushing_law=law_values(model))
    solver = MillSolver(mill_kinematics, config)
    state = solver.initial_state()
    assert solver.tracer_row == LAWS[model].n_properties and state.carried.shape[0] == solver.tracer_row + 1
    solver.mechanisms = [m for m in solver.mechanisms if not isinstance(m, KineticCrushing)]
    rng = np.random.default_rng(0)
    state.carried[:solver.tracer_row] = rng.random((solver.tracer_row,) + state.sizes.shape)
    history = solver.new_history(state)

    def cells_as_rows():
        rows = np.vstack([state.sizes.ravel(), state.carried.reshape(state.carried.shape[0], -1)]).T
        return rows[np.lexsort(rows.T[::-1])]

    before = cells_as_rows()
    for _ in range(20):
        solver.step(state, history)
    assert history.swaps.sum() > 0
    np.testing.assert_array_equal(cells_as_rows(), before)
