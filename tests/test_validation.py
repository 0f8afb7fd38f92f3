"""Validation scenes: the exact solutions, the runner and the CLI."""
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from hetmill.scenes.validation.run import ValidationConfig, mixing_exact_fraction, mixing_t95, run_validation, segregation_exact_fraction

H, Q = 0.1, 1.0 / 1500.0


def test_segregation_exact_solution_has_both_shocks_at_q_over_3_and_conserves_mass():
    z = (np.arange(10000) + 0.5) / 10000 * H
    for t in np.linspace(0, 1.5 * H / Q, 7):
        phi = segregation_exact_fraction(z, t, H, Q)
        assert np.mean(phi) == pytest.approx(0.5, abs=2e-4)
        front = Q * t / 3
        assert np.all(phi[z < front - 1e-6] == 0.0) and np.all(phi[z > H - front + 1e-6] == 1.0)
    final = segregation_exact_fraction(z, 1.5 * H / Q, H, Q)
    assert np.all(final[z < H / 2 - 1e-6] == 0) and np.all(final[z > H / 2 + 1e-6] == 1)


def test_segregation_flux_shocks_satisfy_rankine_hugoniot():
    flux = lambda phi: Q * phi * (1 - phi) / (2 - phi)  # noqa: E731  (Eq. 6, bidisperse 1:2)
    assert (flux(0.5) - flux(0.0)) / 0.5 == pytest.approx(Q / 3)
    assert (flux(1.0) - flux(0.5)) / 0.5 == pytest.approx(-Q / 3)


def test_mixing_exact_solution_starts_as_the_step_and_relaxes_with_conserved_mass():
    z = (np.arange(400) + 0.5) / 400 * H
    start = mixing_exact_fraction(z, 0.0, H, 0.01, n_terms=4000)
    away = np.abs(z - H / 2) > 0.01 * H
    np.testing.assert_allclose(start[away], (z[away] > H / 2).astype(float), atol=0.02)
    for t in (0.01, 0.1, 0.3):
        assert np.mean(mixing_exact_fraction(z, t, H, 0.01)) == pytest.approx(0.5, abs=1e-6)
    t95 = mixing_t95(H, 0.01)
    deviation = np.mean(np.abs(mixing_exact_fraction(z, t95, H, 0.01) - 0.5)) / 0.5
    assert deviation == pytest.approx(0.05, abs=1e-3)
    # single-mode decay: L1 deviation ≈ (8/π²) e^{−π² D t/H²} / ... gives t95 ≈ 2.8 H²/(π² D)
    assert 0.25 < t95 < 0.31


@pytest.mark.parametrize("mechanism", ["segregation", "mixing"])
@pytest.mark.parametrize("scheme", ["pair", "paper"])
@pytest.mark.parametrize("lattice", ["structured", "unstructured"])
def test_small_lattice_follows_the_exact_solution(mechanism, scheme, lattice):
    """A 16 × 16 lattice at M = 30: the mean-size profile tracks the exact one
    far better than a profile frozen at its initial state would."""
    config = ValidationConfig(mechanism=mechanism, scheme=scheme, lattice=lattice, M=30, seed=3,
                              cells_per_side=16, D=0.01 * (16 / 100) ** 2, n_output_intervals=10)
    result = run_validation(config, progress=False)
    frozen = np.mean(np.abs(result.mean_size_mm[0][None, :] - result.exact_size_mm))
    assert result.l1_error_mm < 0.35 * frozen, (result.l1_error_mm, frozen)
    assert result.mean_size_mm.shape == (11, 16)
    if lattice == "structured":
        assert abs(result.large_mass_drift) < 1e-12  # equal volumes: a swap moves equal masses


def test_stochastic_noise_shrinks_with_M():
    """Seed-to-seed differences of the profile are pure noise: they fall with M
    (as 1/sqrt(M) for independent cells), so M = 1 is visibly noisier."""
    def seed_difference(M):
        runs = [run_validation(ValidationConfig(M=M, cells_per_side=24, seed=seed, n_output_intervals=10),
                               progress=False).mean_size_mm for seed in (2, 3)]
        return np.mean(np.abs(runs[0] - runs[1]))
    noise = {M: seed_difference(M) for M in (1, 100)}
    assert noise[100] < 0.3 * noise[1], noise


@pytest.mark.parametrize("change, message", [
    (dict(M=0), "M"), (dict(c0=-1.0), "c0"), (dict(cells_per_side=0), "empty"),
    (dict(grad_pk=np.inf), "grad_pk"), (dict(D=-1.0), "D"), (dict(scheme="upwind"), "scheme"),
])
def test_bad_input_gives_a_clear_error(change, message):
    with pytest.raises(ValueError, match=message):
        ValidationConfig(**change)


def test_cli_writes_every_output_and_prints_the_error_last(tmp_path):
    out = tmp_path / "run"
    completed = subprocess.run([sys.executable, "-m", "hetmill", "validate", "segregation", "--M", "10",
                                "--cells-per-side", "16", "--seed", "4", "--out", str(out), "--quiet"],
                               capture_output=True, text=True, check=True)
    last = completed.stdout.strip().splitlines()[-1]
    assert last.startswith("l1_error_mm=")
    value = float(last.split("=")[1])
    error_row = pd.read_csv(out / "error.csv")
    assert error_row["l1_error_mm"].iloc[0] == pytest.approx(value, rel=1e-5)
    profile = pd.read_csv(out / "profile.csv")
    assert list(profile.columns[:3]) == ["t_s", "z_m", "mean_size_mm"]
    assert profile["t_s"].nunique() == 51 and profile["z_m"].min() > 0
    params = json.loads((out / "run.json").read_text())
    for key in ("height_m", "rho_b", "grad_pk", "c0", "D", "sizes_mm", "lattice", "scheme", "M", "seed"):
        assert key in params
    assert (out / "spatiotemporal.png").stat().st_size > 10000


def test_cli_rejects_bad_input_with_a_message(tmp_path):
    completed = subprocess.run([sys.executable, "-m", "hetmill", "validate", "segregation", "--M", "0",
                                "--out", str(tmp_path)], capture_output=True, text=True)
    assert completed.returncode == 2
    assert "M (cells per point)" in completed.stderr and "Traceback" not in completed.stderr
