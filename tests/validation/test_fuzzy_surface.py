"""Validation of the compiled fuzzy controller against direct inference, and of the loop gain.

Tolerance policy: the requirement is |Δu| <= 0.005 (0.5 % of F_max) over the whole input square
for every gene vector of the GA box. The kernel's segment-pair tables
(:func:`evride.control.fuzzy.control_tables`) put every kink of the Table 4 centroid surface on
an edge of the interpolation triangles, so the error is second order; the bounds below are the
measured values (stated in each test) plus a margin, tighter than the requirement.
"""

from __future__ import annotations

import numpy as np

from evride.control import fuzzy
from evride.control.stability import loop_gain
from evride.params import ControlParams, SuspensionParams

M_TABLE = ControlParams().fuzzy_surface_points


def test_loop_gain_random_genes_below_one():
    # measured: default 0.33, max over these 24 random gene vectors 0.96
    control, susp = ControlParams(), SuspensionParams()
    rng = np.random.default_rng(12)
    g = loop_gain(fuzzy.decode_genes(rng.uniform(0, 1, (24, 15))), control, susp)
    assert g.shape == (24,)
    assert np.all(g < 1.0)
    assert np.all(g > loop_gain(fuzzy.default_breakpoints(), control, susp) * 0.5)


def test_loop_gain_box_corners_below_one():
    control, susp = ControlParams(), SuspensionParams()
    rng = np.random.default_rng(12)
    rng.uniform(0, 1, (24, 15))
    g = loop_gain(fuzzy.decode_genes(rng.integers(0, 2, (8, 15)).astype(float)), control, susp)
    assert np.all(g < 1.0)


# --- segment-pair tables (the kernel's lookup) ----------------------------------------------
def _table_errors(bps: np.ndarray, m: int, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    tables = fuzzy.control_tables(bps, m)
    return np.array([
        np.abs(fuzzy.interpolate_surface(tables[p], x, y) - fuzzy.mamdani(x, y, bps[p])).max()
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
