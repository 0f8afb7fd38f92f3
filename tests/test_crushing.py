"""The SPEC §4 crushing law: quenched properties, strike rate, break rule, cushioning, fragments."""
import numba
import numpy as np
import pytest
from scipy import stats

from hetmill.mechanisms.crushing import (IMPACT_FACTOR, STRENGTH, CrushingParameters, KineticCrushing)

P = CrushingParameters()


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


def test_quenched_point_stops_breaking_under_a_constant_load():
    rng = np.random.default_rng(0)
    sizes = np.exp(rng.uniform(np.log(0.01), np.log(0.25), (50, 100)))
    carried = np.zeros((2,) + sizes.shape)
    law = KineticCrushing(P, seed=4)
    law.initial_properties(sizes, carried)
    v = np.full(50, 1.0)
    breaks = [law.crush(sizes, carried, v, 0.05, step) for step in range(1, 301)]
    assert sum(breaks[:20]) > 1000
    assert sum(breaks[200:]) == 0


def test_per_impact_option_redraws_the_impact_factor():
    p = CrushingParameters(redraw_impact_factor=True)
    sizes, carried = cells(np.full((10, 10), 0.05), strength=1e12, impact=1.0)
    KineticCrushing(p, seed=1).crush(sizes, carried, np.full(10, 1e3), 1.0, step=1)
    assert np.all(sizes == 0.05) and not np.any(carried[IMPACT_FACTOR] == 1.0)


def test_same_result_with_one_and_two_threads():
    rng = np.random.default_rng(1)
    start = np.exp(rng.uniform(np.log(0.01), np.log(0.25), (300, 64)))
    results = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        sizes = start.copy()
        carried = np.zeros((2,) + sizes.shape)
        law = KineticCrushing(P, seed=11)
        law.initial_properties(sizes, carried)
        for step in range(1, 20):
            law.crush(sizes, carried, np.linspace(0.05, 2.0, 300), 0.02, step)
        results.append((sizes, carried))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert np.array_equal(results[0][0], results[1][0]) and np.array_equal(results[0][1], results[1][1])
