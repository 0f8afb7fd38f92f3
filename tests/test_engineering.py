"""Engineering quantities of a size distribution: √2 sieves, P80, sieve tables, Rosin–Rammler,
specific energy and the operating work index (hetmill.model.engineering)."""
import numpy as np
import pandas as pd
import pytest

from hetmill.model.engineering import (
    operating_work_index,
    p_size_mm,
    percent_passing,
    rosin_rammler_fit,
    sieve_table,
    specific_energy_kwh_t,
    sqrt2_sieves_mm,
)
from hetmill.model.screening import cdf


def test_sqrt2_series_is_descending_by_root_two_through_1_mm():
    sieves = sqrt2_sieves_mm(250.0, 0.5)
    assert sieves[0] == pytest.approx(256.0) and sieves[-1] == pytest.approx(0.5)
    assert np.allclose(sieves[:-1] / sieves[1:], np.sqrt(2))
    for aperture in (128.0, 90.51, 64.0, 45.25, 32.0, 1.0):
        assert np.isclose(sieves, aperture, rtol=1e-3).any()
    with pytest.raises(ValueError, match="sieve series"):
        sqrt2_sieves_mm(1.0, 2.0)


def test_p80_of_distributions_whose_p80_is_known_exactly():
    # 80 % of the mass at 10 mm, 20 % at 100 mm: P80 = P50 = 10 mm; 79 % there: P80 = 100 mm
    two_sizes = np.r_[np.full(80, 0.010), np.full(20, 0.100)]
    assert p_size_mm(two_sizes, 0.8) == pytest.approx(10.0)
    assert p_size_mm(two_sizes, 0.5) == pytest.approx(10.0)
    assert p_size_mm(np.r_[np.full(79, 0.010), np.full(21, 0.100)], 0.8) == pytest.approx(100.0)
    # the same with weights: 40 cells of weight 2 at 10 mm, 20 of weight 1 at 100 mm
    sizes = np.r_[np.full(40, 0.010), np.full(20, 0.100)]
    weights = np.r_[np.full(40, 2.0), np.full(20, 1.0)]
    assert p_size_mm(sizes, 0.8, weights) == pytest.approx(10.0)
    # log-uniform between 10 and 250 mm (the feed): P80 = 10 (250/10)^0.8 mm, from exact quantiles
    n = 100_000
    log_uniform = 0.010 * 25.0 ** ((np.arange(n) + 0.5) / n)
    assert p_size_mm(log_uniform, 0.8) == pytest.approx(10 * 25 ** 0.8, rel=1e-4)


def test_sieve_table_opens_in_pandas_and_matches_the_cdf(tmp_path):
    rng = np.random.default_rng(3)
    feed = np.exp(rng.uniform(np.log(0.01), np.log(0.25), 5000))
    product = rng.uniform(0.0005, 0.05, 3000)
    weights = rng.uniform(0.1, 1.0, 3000)
    sieves = sqrt2_sieves_mm(250.0)
    path = tmp_path / "sieves.csv"
    sieve_table({"feed": (feed, None), "product": (product, weights)}, sieves).to_csv(path, index=False)
    table = pd.read_csv(path)
    assert list(table["size_mm"][:-1]) == pytest.approx(list(sieves))
    assert table["size_mm"].iloc[-1] == 0.0  # the pan
    assert np.all(np.diff(table["size_mm"]) < 0)
    assert table["feed_passing_pct"][:-1].to_numpy() == pytest.approx(100 * cdf(feed, sieves * 1e-3))
    assert table["product_passing_pct"][:-1].to_numpy() == pytest.approx(100 * cdf(product, sieves * 1e-3, weights))
    for stream in ("feed", "product"):
        assert table[f"{stream}_retained_pct"].sum() == pytest.approx(100.0)
        assert np.all(table[f"{stream}_retained_pct"] >= -1e-12)
    # what passes the finest sieve is in the pan
    assert table["product_retained_pct"].iloc[-1] == pytest.approx(table["product_passing_pct"].iloc[-2])


def test_rosin_rammler_fit_recovers_the_parameters():
    sieves = sqrt2_sieves_mm(250.0)
    n = 200_000
    x63, spread = 12.0, 1.3  # mm
    u = (np.arange(n) + 0.5) / n
    sizes = x63 * (-np.log(1 - u)) ** (1 / spread) * 1e-3
    fit = rosin_rammler_fit(sieves, percent_passing(sizes, sieves))
    assert fit["x63_mm"] == pytest.approx(x63, rel=0.01)
    assert fit["n"] == pytest.approx(spread, rel=0.01)
    assert fit["r2"] > 0.999


def test_specific_energy_and_operating_work_index():
    energy = specific_energy_kwh_t(1200.0, 600.0)
    assert energy == pytest.approx(2.0)
    w = operating_work_index(energy, f80_um=100_000.0, p80_um=10_000.0)
    assert w * (10 / np.sqrt(10_000.0) - 10 / np.sqrt(100_000.0)) == pytest.approx(energy)
    assert np.isnan(operating_work_index(energy, f80_um=1000.0, p80_um=2000.0))  # no size reduction
