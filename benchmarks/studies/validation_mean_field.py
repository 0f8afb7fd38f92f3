"""Deterministic limit of the paper scheme's segregation on the validation lattices.

    python -m benchmarks.studies validation_mean_field      # benchmarks/results/validation_mean_field.csv

Integrates the expected count fluxes of the paper scheme (bidisperse, M → ∞:
large-grain fraction φ_i per point, per-cell rates l/V_i [(1 − s̃/s) g·n]⁺,
uniform partners) with explicit Euler steps, and, for comparison, the
volume-consistent finite-volume update of the same fluxes (each side's
fraction changes by the face flux over its own volume). The L1 error against
the exact entropy solution is measured as in the validation runs. This
separates the lattice's bias from the stochastic noise: no random numbers.
"""
from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from benchmarks.common import OUT
from hetmill.scenes.validation.lattices import structured_lattice, voronoi_lattice
from hetmill.scenes.validation.run import HeightProfile, ValidationConfig, exact_fraction

DT = 0.02  # s; the stochastic runs take 0.75-0.9 s steps


def mean_field_l1(graph, update: str, config: ValidationConfig) -> float:
    small, large = (s * 1e-3 for s in config.sizes_mm)
    i, j = graph.edges[:, 0], graph.edges[:, 1]
    normal_y, length, volume = graph.edge_normals[:, 1], graph.edge_lengths, graph.volumes
    weight_i, weight_j = (length / volume[i], length / volume[j]) if update == "count" else (length, length)
    phi = np.full(graph.n_cells, 0.5)
    profile = HeightProfile(graph, config.height_m, config.cells_per_side)
    output_times = np.linspace(0, config.window_s, config.n_output_intervals + 1)
    errors, t, k = [], 0.0, 0
    while k < len(output_times):
        if t >= output_times[k] - 1e-9:
            mean = profile(small + (large - small) * phi)
            exact = profile(small + (large - small) * exact_fraction(config, graph.centres[:, 1], t))
            errors.append(np.mean(np.abs(mean - exact)) * 1e3)
            k += 1
        harmonic = 1.0 / (phi / large + (1 - phi) / small)
        u_large = (1 - harmonic / large) * config.drift_speed
        u_small = (1 - harmonic / small) * config.drift_speed
        up_i, down_j = weight_i * np.maximum(u_large[i] * normal_y, 0), weight_j * np.maximum(-u_large[j] * normal_y, 0)
        small_i, small_j = weight_i * np.maximum(u_small[i] * normal_y, 0), weight_j * np.maximum(-u_small[j] * normal_y, 0)
        pi, pj = phi[i], phi[j]
        flux = pi * up_i * (1 - pj) - (1 - pi) * small_i * pj - (pj * down_j * (1 - pi) - (1 - pj) * small_j * pi)
        change = np.bincount(i, -flux, graph.n_cells) + np.bincount(j, flux, graph.n_cells)
        phi += DT * (change if update == "count" else change / volume)
        t += DT
    return float(np.mean(errors))


def main(argv=None):
    argparse.ArgumentParser(description=__doc__.split("\n\n")[0]).parse_args(argv)
    config = ValidationConfig(mechanism="segregation")
    n, h = config.cells_per_side, config.height_m
    lattices = {"structured": structured_lattice(n, n, h, h)}
    for iterations in (0, 5, 20, 50):
        lattices[f"voronoi, {iterations} Lloyd"] = voronoi_lattice(n * n, h, h, seed=1, lloyd_iterations=iterations)
    rows = []
    for name, graph in lattices.items():
        for update in ("count", "volume"):
            rows.append(dict(lattice=name, update=update, volume_cv=graph.volumes.std() / graph.volumes.mean(),
                             volume_max_over_min=graph.volumes.max() / graph.volumes.min(),
                             l1_error_mm=mean_field_l1(graph, update, config)))
            print(rows[-1])
    pd.DataFrame(rows).to_csv(OUT / "validation_mean_field.csv", index=False, float_format="%.4g")


if __name__ == "__main__":
    main()
