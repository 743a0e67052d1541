"""Validation of the compiled fuzzy surface against direct inference, and of the loop gain.

Tolerance policy: the kernel contract is a uniform grid with bilinear interpolation. The
Table 4 centroid surface has steep kinks along the input breakpoints and along the diagonal
lines where min(mu_i(d), mu_j(Dd)) switches argument; bilinear cells cannot follow the diagonal
ones, so the error is first order in the grid step. Measured at the default 561 points
(input breakpoints on grid lines): default partition max |Δu| 0.0037; 20 random gene vectors
median 0.005, max 0.019 (narrow gene-box partitions). The bounds below are those measurements
plus a margin, not the 0.005 target, which a uniform grid of this size meets only for the
default partition.
"""

from __future__ import annotations

import numpy as np

from evride.control import fuzzy
from evride.control.stability import loop_gain
from evride.params import ControlParams, SuspensionParams

N = ControlParams().fuzzy_surface_points


def _max_error(bp: np.ndarray, n: int, x: np.ndarray, y: np.ndarray) -> float:
    surface = fuzzy.control_surfaces(bp, n)[0]
    return float(np.abs(fuzzy.interpolate_surface(surface, x, y) - fuzzy.mamdani(x, y, bp)).max())


def test_default_surface_within_half_percent_of_fmax():
    rng = np.random.default_rng(10)
    x, y = rng.uniform(-1, 1, (2, 40000))
    bp = fuzzy.default_breakpoints()
    assert _max_error(bp, N, x, y) <= 0.005
    # 101 points are not enough: the kinks at ±0.75 fall inside cells
    assert _max_error(bp, 101, x, y) > 0.02


def test_random_gene_surfaces_match_direct_inference():
    rng = np.random.default_rng(11)
    x, y = rng.uniform(-1, 1, (2, 20000))
    bps = fuzzy.decode_genes(rng.uniform(0, 1, (20, 15)), N)
    surfaces = fuzzy.control_surfaces(bps, N)
    errors = np.array([
        np.abs(fuzzy.interpolate_surface(surfaces[p], x, y) - fuzzy.mamdani(x, y, bps[p])).max()
        for p in range(bps.shape[0])
    ])
    assert np.median(errors) <= 0.008
    assert errors.max() <= 0.03


def test_loop_gain_over_gene_box_below_one():
    control, susp = ControlParams(), SuspensionParams()
    rng = np.random.default_rng(12)
    genes = np.vstack([rng.uniform(0, 1, (24, 15)), rng.integers(0, 2, (8, 15)).astype(float)])
    g = loop_gain(fuzzy.decode_genes(genes, N), control, susp)
    assert g.shape == (32,)
    assert np.all(g < 1.0)
    assert np.all(g > loop_gain(fuzzy.default_breakpoints(), control, susp) * 0.5)


# --- segment-pair tables (the kernel's lookup after the switch) -----------------------------
M_TABLE = 33


def _table_errors(bps: np.ndarray, m: int, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    tables = fuzzy.control_tables(bps, m)
    return np.array([
        np.abs(fuzzy.interpolate_table(tables[p], x, y) - fuzzy.mamdani(x, y, bps[p])).max()
        for p in range(bps.shape[0])
    ])


def test_tables_default_partition_accuracy():
    # measured max |Δu| over 100,000 points: 0.0002 (m = 33)
    rng = np.random.default_rng(30)
    x, y = rng.uniform(-1, 1, (2, 100_000))
    err = _table_errors(fuzzy.default_breakpoints()[None], M_TABLE, x, y)[0]
    assert err <= 0.0005


def test_tables_accuracy_over_the_gene_box():
    # 50 random gene vectors and 16 box corners, 50,000 points each; measured max |Δu|
    # 0.0007 (random) and 0.0009 (corners) at m = 33; 0.0032 at m = 17 (second order: the error
    # ratio of m = 17 to m = 33 is >= 2.8 for every one of them). The requirement is 0.005.
    rng = np.random.default_rng(31)
    x, y = rng.uniform(-1, 1, (2, 50_000))
    genes = np.vstack([rng.uniform(0, 1, (50, 15)), rng.integers(0, 2, (16, 15)).astype(float)])
    errors = _table_errors(fuzzy.decode_genes(genes), M_TABLE, x, y)
    assert errors.max() <= 0.002
    coarse = _table_errors(fuzzy.decode_genes(genes[:4]), 17, x[:20_000], y[:20_000])
    assert np.all(coarse > 2.5 * errors[:4])  # halving the step divides the error by ~4
