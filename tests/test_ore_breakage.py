"""Breakage from ore tests (the `t10` crushing law, docs/crushing.md), the Rosin–Rammler feed and
the energy–size laws (docs/engineering.md)."""
import numba
import numpy as np
import pytest

from hetmill.model.config import MillConfig
from hetmill.model.engineering import bond_energy_kwh_t, bond_p80_um, morrell_energy_kwh_t
from hetmill.model.mechanisms.crushing import CrushingParameters, KineticCrushing, abrasion_constants
from hetmill.model.mechanisms.crushing.kernel import IMPACT_FACTOR, STRENGTH
from hetmill.model.mechanisms.crushing.kernel_ore import ore_constants, ore_step
from hetmill.model.mechanisms.crushing.ore import KWH_PER_T, ORES, TN, progeny_cdf, t10_impact, tn_from_t10
from hetmill.model.rng import step_key
from hetmill.model.solver import MillSolver, run_mill
from hetmill.model.state import MillState

SPEED_RPM = 60 / (2 * np.pi)  # the synthetic mill's 1 rad/s


def one_step(p, sizes, speed, speed_scale, dt, strength, seed=3, step=0):
    """One ore_step on the given cells (every point has the given v' and a_v v'^b_v), every ξ = 1."""
    n = sizes.shape[0]
    carried = np.zeros((2,) + sizes.shape)
    carried[STRENGTH] = strength
    carried[IMPACT_FACTOR] = 1.0
    breaks, abrasions = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    constants = ore_constants(p, *abrasion_constants(p))
    ore_step(sizes, carried, np.full(n, speed), np.full(n, speed_scale), np.full(n, speed / p.free_path_ratio), dt,
             step_key(seed, step, 4), step_key(seed, step, 22), constants, breaks, abrasions)
    return carried, int(breaks.sum()), int(abrasions.sum())


@pytest.mark.parametrize("energy_kwh_t", [0.05, 0.4, 2.5])
def test_a_break_draws_the_t10_progeny_of_the_strikes_specific_energy(energy_kwh_t):
    """Equal cells (χ = 1), ξ = 1, no striker factor, no abrasion, every cell struck and too
    weak to survive: every cell breaks, and the fraction of cells below s/n is t_n of
    t10 = A (1 − e^(−b E)) at E = ½ (a_v v'^b_v)², within 5 binomial standard errors."""
    p = CrushingParameters.from_dict({"model": "t10", "media_exponent": 0.0, "abrasion_rate_factor": 0.0,
                                      "min_breakable_size": 1e-6})
    s = 0.05
    sizes = np.full((400, 250), s)
    speed_scale = np.sqrt(2.0 * energy_kwh_t * KWH_PER_T)
    _, breaks, abrasions = one_step(p, sizes, 1.0, speed_scale, dt=1e3, strength=1e-9)
    assert breaks == sizes.size and abrasions == 0
    t10 = float(t10_impact(energy_kwh_t, p.drop_weight_A, p.drop_weight_b))
    assert t10 == pytest.approx(87.9 * (1 - np.exp(-0.31 * energy_kwh_t)))
    expected = tn_from_t10(t10, p.tn_exponent) / 100.0
    for n, fraction in zip(TN[1:], expected[1:]):
        drawn = np.mean(sizes < s / n)
        assert drawn == pytest.approx(fraction, abs=5 * np.sqrt(fraction * (1 - fraction) / sizes.size) + 1e-12), n
    assert np.mean(sizes < s / 10) == pytest.approx(t10 / 100, abs=5 * np.sqrt(t10 / 100 / sizes.size))
    # and the curve between the points is the one drawn from (its inverse CDF is exact)
    for y in (0.7, 0.3, 0.07, 1 / 200):
        cdf = float(progeny_cdf(y, t10, p.tn_exponent))
        assert np.mean(sizes < y * s) == pytest.approx(cdf, abs=5 * np.sqrt(cdf * (1 - cdf) / sizes.size) + 1e-9)


def test_tn_family_is_ordered_and_passes_through_t10():
    t = tn_from_t10(np.array([1.0, 10.0, 30.0, 50.0]), 0.55)
    assert np.allclose(t[:, 3], [1.0, 10.0, 30.0, 50.0]) and np.all(t[:, 0] == 100.0)
    assert np.all(np.diff(t, axis=1) < 0)  # t2 > t4 > t10 > t25 > t50 > t75
    assert np.all(np.diff(t[:, 1:], axis=0) > 0)  # each t_n (n > 1) grows with t10


def test_abrasion_makes_fines_of_the_tumble_product_and_keeps_every_cell():
    """Strong cells (no impact breaks): a cell is abraded with probability 1 − exp(−k_a v' Δt/s),
    and then takes a size below s/2 from the tumble product's curve (t10 = 10 t_a). Every cell
    keeps its (equal) mass: the cell count and the unabraded sizes are unchanged."""
    p = CrushingParameters.from_dict({"model": "t10", "abrasion_rate_factor": 2000.0})
    k_a, t10_a, t2_a = abrasion_constants(p)
    assert t10_a == pytest.approx(10 * ORES["smc_example"].abrasion_ta / 100)
    s, v, dt = 0.04, 1.5, 0.5
    sizes = np.full((500, 200), s)
    _, breaks, abraded = one_step(p, sizes, v, 1.0, dt, strength=1e12)
    assert breaks == 0 and sizes.shape == (500, 200)
    fine = sizes < s
    assert abraded == fine.sum() and np.all(sizes[~fine] == s) and np.all(sizes[fine] < s / 2)
    probability = -np.expm1(-k_a * v / s * dt)
    assert 0.05 < probability < 0.95
    assert fine.mean() == pytest.approx(probability, abs=5 * np.sqrt(probability * (1 - probability) / sizes.size))
    # the fines follow P(y)/P(1/2) of the tumble product
    y = sizes[fine] / s
    for q in (0.25, 0.1, 0.02):
        expected = float(progeny_cdf(q, 100 * t10_a, p.tn_exponent)) / t2_a
        assert np.mean(y < q) == pytest.approx(expected, abs=5 * np.sqrt(expected * (1 - expected) / y.size))


def test_a_larger_striker_breaks_what_its_own_strike_cannot():
    """Two sizes in each point; the strike alone cannot break the small cells (2 ρ E < σ_c); with
    media_exponent 1 a large striker (D/s = 20) multiplies the energy and breaks them."""
    sizes = np.full((300, 40), 0.1)
    sizes[:, ::2] = 0.005
    base = {"model": "t10", "abrasion_rate_factor": 0.0, "protection_ratio": 1e6}
    strength = 2500.0 * 1.0 * 5.0  # ρ_m v_c² × 5: no strike of χ ≤ 1 without a striker breaks it
    for exponent, expect_breaks in ((0.0, False), (1.0, True)):
        cells = sizes.copy()
        p = CrushingParameters.from_dict({**base, "media_exponent": exponent})
        one_step(p, cells, 1.0, 1.0, dt=1e3, strength=strength)
        small_broken = np.mean(cells[:, ::2] < 0.005)
        assert (small_broken > 0.2) if expect_breaks else small_broken == 0.0
        assert np.all(cells[:, 1::2] == 0.1)  # the coarse cells' strikers are never larger


def test_t10_law_in_the_mill_only_shrinks_cells_and_continuous_mass_balance_closes(mill_kinematics):
    """Crushing alone (no swaps): every step keeps every cell and no cell grows; then continuous
    operation with the Rosin–Rammler feed: feed = product exactly, cell by cell."""
    law = {"model": "t10", "abrasion_rate_factor": 50.0, "min_breakable_size": 1e-4, "power_per_mass": 20.0}
    solver = MillSolver(mill_kinematics, MillConfig(M=8, revolutions=1.0, output_revolutions=(0.0, 1.0),
                                                    segregation=False, mixing=False, crushing_law=law))
    state = solver.initial_state()
    history = solver.new_history(state)
    before = state.sizes.copy()
    for _ in range(solver.n_steps):
        solver.step(state, history)
        assert state.sizes.shape == before.shape and np.all(np.isfinite(state.sizes)) and np.all(state.sizes > 0)
        assert np.all(state.sizes <= before)
        before = state.sizes.copy()
    assert history.breaks.sum() > 0  # impact breaks and abrasions
    options = dict(M=8, operation="continuous", throughput_t_per_h=190.0, speed_rpm=SPEED_RPM, charge_mass_t=1.0,
                   grate_size_mm=300.0, output_revolutions=(0, 1), frames_per_revolution=1, n_tracers=3,
                   max_revolutions=6, product_window_residence_times=1, crushing_law=law,
                   feed_distribution="rosin_rammler", feed_size_min_mm=1.0, feed_x63_mm=60.0, feed_spread=1.2)
    result = run_mill(mill_kinematics, MillConfig.from_dict(options), progress=False)
    op = result.operation
    assert np.array_equal(op.fed, op.discharged) and op.fed.sum() > 0
    record = op.record(result.n_steps, result.state.sizes.size)
    assert record["mass_balance_error_t"] == 0.0


def test_same_result_on_one_and_two_threads():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("Numba has a single thread here")
    p = CrushingParameters.from_dict({"model": "t10", "abrasion_rate_factor": 500.0, "power_per_mass": 20.0})
    rng = np.random.default_rng(5)
    start = np.exp(rng.uniform(np.log(0.005), np.log(0.2), size=(257, 12)))
    law = KineticCrushing(p, seed=9)
    results = []
    previous = numba.get_num_threads()
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            sizes = start.copy()
            carried = np.zeros((law.n_rows,) + sizes.shape)
            law.initial_properties(sizes, carried)
            speed = rng.uniform(0.1, 2.5, size=sizes.shape[0]) if threads == 1 else results[0][2]
            for step in range(5):
                law.crush(sizes, carried, speed, 0.05, step)
            results.append((sizes, carried, speed))
    finally:
        numba.set_num_threads(previous)
    assert not np.array_equal(results[0][0], start)
    assert np.array_equal(results[0][0], results[1][0]) and np.array_equal(results[0][1], results[1][1])


def test_strike_power_is_the_mean_of_rate_times_energy_and_the_budget_scales_the_rates():
    """strike_power: the mean over every cell of v'/(n s) · ½ χ (ξ a_v v'^b_v)² (0 below s_min), χ
    from the point's Sauter mean, computed here with numpy; the law's rates then take
    min(1, budget / that)."""
    from hetmill.model.mechanisms.crushing.kernel import cushion

    rng = np.random.default_rng(8)
    sizes = np.exp(rng.uniform(np.log(1e-4), np.log(0.25), size=(257, 12)))  # s_min 1 mm
    speed = rng.uniform(0.0, 2.5, size=257)
    for budget in (1e-3, 1e9):
        p = CrushingParameters.from_dict({"model": "t10", "power_per_mass": budget})
        law = KineticCrushing(p, seed=2)
        carried = np.zeros((law.n_rows,) + sizes.shape)
        law.initial_properties(sizes, carried)
        xi = carried[IMPACT_FACTOR].copy()
        law.crush(sizes.copy(), carried, speed, 0.01, step=1)
        sauter = sizes.shape[1] / (1 / sizes).sum(axis=1)
        chi = np.vectorize(cushion)(sizes, sauter[:, None], p.protection_ratio)
        energy = 0.5 * chi * (xi * p.impact_speed_coefficient * speed[:, None] ** p.impact_speed_exponent) ** 2
        struck = sizes >= p.min_breakable_size  # finer cells take no strikes
        expected = np.mean(np.where(struck, speed[:, None] / (p.free_path_ratio * sizes) * energy, 0.0))
        assert law.strike_power_w_kg == pytest.approx(expected, rel=1e-10)
        assert law.strike_rate_factor == pytest.approx(min(1.0, budget / expected), rel=1e-12)
    with pytest.raises(ValueError, match="power_per_mass"):
        KineticCrushing(CrushingParameters.from_dict({"model": "t10"}), seed=2)
    kinematic = KineticCrushing(CrushingParameters.from_dict({"model": "t10", "strike_energy": "kinematic"}), seed=2)
    assert kinematic.strike_rate_factor == 1.0


@pytest.mark.parametrize("media_exponent", [0.0, 1.0])
def test_breaks_follow_the_scaled_rate_and_a_nip_by_media_is_as_rare_as_it_is_hard(media_exponent):
    """Every strike breaks (σ_c tiny, no cushion cut-off): the expected number of breaks in a step
    is Σ over the cells of the mean over the point's strikers D of 1 − exp(−f v'/(n s) dt / m(D)),
    m(D) = (D/s)^e_m for D > s (else 1) under the budget, f = min(1, budget / strike power):
    within 5 binomial standard errors. With the kinematic rates no striker thins the strikes."""
    sizes = np.full((400, 20), 0.1)
    sizes[:, ::2] = 0.01
    v, dt = 1.0, 2e-3
    for strike_energy, budget in (("dem_power", 5.0), ("kinematic", None)):
        values = {"model": "t10", "abrasion_rate_factor": 0.0, "protection_ratio": 1e6,
                  "media_exponent": media_exponent, "strike_energy": strike_energy, "power_per_mass": budget}
        p = CrushingParameters.from_dict(values)
        law = KineticCrushing(p, seed=4)
        carried = np.zeros((law.n_rows,) + sizes.shape)
        carried[IMPACT_FACTOR] = 1.0
        carried[STRENGTH] = 1e-9
        cells = sizes.copy()
        breaks = law.crush(cells, carried, np.full(sizes.shape[0], v), dt, step=1)
        if strike_energy == "dem_power":
            assert law.strike_rate_factor < 0.2
        rate = law.strike_rate_factor * v / (p.free_path_ratio * sizes[0])  # per cell of one point, 1/s
        media = np.maximum(1.0, sizes[0][None, :] / sizes[0][:, None]) ** media_exponent  # [struck, striker]
        thinning = media if strike_energy == "dem_power" else np.ones_like(media)
        probability = (-np.expm1(-rate[:, None] * dt / thinning)).mean(axis=1)
        expected = sizes.shape[0] * probability.sum()
        spread = np.sqrt(sizes.shape[0] * (probability * (1 - probability)).sum())
        assert abs(breaks - expected) < 5 * spread, (strike_energy, breaks, expected, spread)


def test_presets_and_ore_keys_are_validated_at_the_door():
    p = CrushingParameters.from_dict({"model": "t10", "ore": "smc_example"})
    ore = ORES["smc_example"]
    assert (p.drop_weight_A, p.drop_weight_b, p.abrasion_ta, p.smc_mia) == (87.9, 0.31, 0.21, 25.2)
    assert ore.source
    # a key given explicitly wins over the preset
    assert CrushingParameters.from_dict({"model": "t10", "drop_weight_b": 1.2}).drop_weight_b == 1.2
    for bad, named in (({"ore": "granite"}, "ore"), ({"drop_weight_A": 120.0}, "drop_weight_A"),
                       ({"drop_weight_b": -1.0}, "drop_weight_b"), ({"abrasion_ta": 0.0}, "abrasion_ta"),
                       ({"media_exponent": 4.0}, "media_exponent")):
        with pytest.raises(ValueError, match=named):
            MillConfig.from_dict({"crushing_law": {"model": "t10", **bad}})
    with pytest.raises(ValueError, match="drop_weight_A"):  # an ore key given to a Table 3 law
        MillConfig.from_dict({"crushing_law": {"model": "coordination", "drop_weight_A": 60.0}})



def test_every_preset_states_its_values_in_its_source_and_the_set_spans_hard_to_soft():
    """Each preset's numbers are those its source string quotes (a transcription check, with
    A×b = A b to the report's rounding where the report prints A×b); each fills the t10 law's
    keys; the set runs from hard (A×b < 30) to soft (A×b > 90)."""
    hardness = []
    for name, ore in ORES.items():
        p = CrushingParameters.from_dict({"model": "t10", "ore": name})
        assert (p.drop_weight_A, p.drop_weight_b, p.abrasion_ta, p.smc_mia, p.bond_wi) == (
            ore.drop_weight_A, ore.drop_weight_b, ore.abrasion_ta, ore.smc_mia, ore.bond_wi)
        for label, value in (("A", ore.drop_weight_A), ("b", ore.drop_weight_b), ("t_a", ore.abrasion_ta),
                             ("M_ia", ore.smc_mia)):
            assert f"{label} = {value:g}" in ore.source, (name, label)
        if "A x b = " in ore.source:
            stated = float(ore.source.split("A x b = ")[1].split(",")[0])
            assert stated == pytest.approx(ore.drop_weight_A * ore.drop_weight_b, abs=0.06), name
        hardness.append(ore.drop_weight_A * ore.drop_weight_b)
    assert min(hardness) < 30 and max(hardness) > 90 and len(ORES) >= 3

def test_rosin_rammler_feed_is_the_truncated_distribution_and_validated():
    lo, hi, x63, n = 1e-3, 0.25, 0.1, 1.0
    state = MillState.feed(np.array([0, 300, 700]), 500, (lo, hi), 1, seed=4, distribution=("rosin_rammler", x63, n))
    s = state.sizes.ravel()
    assert s.min() >= lo and s.max() <= hi

    def truncated(x):
        F = lambda v: 1 - np.exp(-(v / x63) ** n)  # noqa: E731
        return (F(x) - F(lo)) / (F(hi) - F(lo))
    for x in (0.002, 0.01, 0.05, 0.15):
        expected = truncated(x)
        assert np.mean(s < x) == pytest.approx(expected, abs=5 * np.sqrt(expected * (1 - expected) / s.size))
    config = MillConfig.from_dict({"feed_distribution": "rosin_rammler", "feed_size_min_mm": 1.0, "feed_x63_mm": 100.0})
    assert config.feed == ("rosin_rammler", (1e-3, 0.25), 0.1, 1.0)
    assert MillConfig().feed == ("log_uniform", (0.01, 0.25))
    for bad, named in (({"feed_distribution": "gaussian"}, "feed_distribution"), ({"feed_spread": 0.0}, "feed_spread"),
                       ({"feed_x63_mm": -5.0}, "feed_x63_mm")):
        with pytest.raises(ValueError, match=named):
            MillConfig.from_dict(bad)


def test_bond_and_morrell_against_hand_computed_values():
    # Bond: 10 × 15 × (1/√750 − 1/√150000) = 150 × (0.0365148 − 0.0025820) = 5.08992 kWh/t
    assert bond_energy_kwh_t(15.0, 150000.0, 750.0) == pytest.approx(5.08992, rel=1e-5)
    assert bond_p80_um(5.08992, 15.0, 150000.0) == pytest.approx(750.0, rel=1e-4)
    # no energy: no size reduction
    assert bond_p80_um(0.0, 15.0, 150000.0) == pytest.approx(150000.0)
    # Morrell: 750^−0.29575 = 0.141156, 150000^−0.445 = 0.0049732; 25.2 × 4 × 0.136183 = 13.7273 kWh/t
    assert morrell_energy_kwh_t(25.2, 150000.0, 750.0) == pytest.approx(13.7273, rel=2e-4)
    assert morrell_energy_kwh_t(25.2, 150000.0, 750.0, k=0.95) == pytest.approx(0.95 * 13.7273, rel=2e-4)
    assert morrell_energy_kwh_t(25.2, 1000.0, 1000.0) == 0.0


def test_group_plot_draws_p80_against_energy_beside_the_ores_lines(tmp_path):
    import pandas as pd

    from hetmill.cli import main

    tables = []
    for q, energy, p80 in ((8.55, 20.0, 0.8), (34.2, 5.0, 6.0)):
        path = tmp_path / f"run{q}" / "engineering.csv"
        path.parent.mkdir()
        pd.DataFrame([{"run": f"run{q}", "throughput_t_per_h": q, "f80_mm": 150.0, "p80_mm": p80,
                       "specific_energy_kwh_t": energy}]).to_csv(path, index=False)
        tables.append(str(path))
    table, plot = tmp_path / "comparison.csv", tmp_path / "comparison.png"
    assert main(["mill-compare", *tables, "--title", "plant", "--ore", "smc_example", "--mia", "25.2",
                 "--table", str(table), "--plot", str(plot)]) == 0
    assert plot.stat().st_size > 0
    assert list(pd.read_csv(table)["throughput_t_per_h"]) == [8.55, 34.2]
