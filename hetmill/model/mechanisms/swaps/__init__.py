"""Stochastic swap schemes that realise the segregation and mixing fluxes (docs/model.md §3).

Both schemes move whole heterarchical cells between neighbouring points of a
`CellGraph`: a swap exchanges the size of cell (i, z) with that of a cell of
a neighbour j, together with every array the cell carries (crushing strength,
impact factor, colour). The number of cells of each size is therefore
conserved exactly by every step.

"pair" (gradient-free). One class of an edge colouring (a matching, grown to a
maximal one) is active per step, so every cell meets at most one neighbour. Across an active edge
(i, j), cell (i, z) is paired with cell (j, π(z)) (π the identity, as in
stacked lattices, or a fresh random permutation) and the two swap with
probability [⟨(û(s_iz) − û(s_jz'))·n⟩ l/V̄ + D l/(d V̄)]·Δt/a_e, a_e the
probability that the edge is active (the fraction of classes holding it). In expectation this
is a two-point flux for all sizes at once: no histogram, no gradient.

"paper" (Eq. 14–16). Every cell gets a frequency per face k,
f_k = l_k/V_i [(1 − s̃_k/s) g·n_k − D (∇φ_b·n_k)/φ_b], s̃_k the harmonic mean
size of the cells of both points of the face (a point's own s̃ would freeze
segregation at M = 1, where it is the cell's own size), the per-bin gradients
coming from a log-spaced histogram (N_g = max(round √M, species) bins) and a
least-squares fit over the Voronoi neighbours, interpolated to the cell's own
size. One uniform draw picks face k with probability P_k = ⟨f_k⟩Δt (so
Σ_k P_k ≤ 1), and the cell swaps with a uniformly drawn cell of that
neighbour. Same-size partners are no-ops and are not compensated: applied
from both sides of every face the no-ops cancel (Σ_b φ_b û_b = 0).
Eq. 15 as printed divides by ρ*, which would make the rate φ_b times too small.

Time step: both keep every swap probability at or below `p_max` (1/2) by
local sub-stepping (an edge, or a point, whose bound exceeds p_max repeats its
swap decision n times with Δt/n). The paper's volume-averaged Δt_m (Eq. 19) is
`timestep="volume_average"`: probabilities are then clipped at one and the
clipped fraction is reported.
"""
from __future__ import annotations

from hetmill.model.mechanisms.swaps.common import MAX_SUBSTEPS, StepReport, SwapInputs, SwapScheme
from hetmill.model.mechanisms.swaps.pair import PairScheme
from hetmill.model.mechanisms.swaps.paper import PaperScheme
from hetmill.model.mechanisms.swaps.schemes import SCHEMES, make_scheme
from hetmill.model.mechanisms.swaps.transport import SwapTransport

__all__ = ["MAX_SUBSTEPS", "SCHEMES", "PairScheme", "PaperScheme", "StepReport", "SwapInputs", "SwapScheme",
           "SwapTransport", "make_scheme"]
