"""Unit tests of the fuzzy controller (evride.control.fuzzy, evride.control.stability)."""

from __future__ import annotations

import numpy as np
import pytest

from evride.control import FUZZY, ControllerBatch, fuzzy
from evride.control.stability import (
    corner_effective_mass_kg,
    corner_mobility_matrix,
    loop_gain,
    max_acceleration_slope,
    table_slopes,
)
from evride.errors import ParameterError
from evride.params import ControlParams, SuspensionParams

P0 = np.array([-0.75, -0.5, 0.0, 0.5, 0.75])
BP0 = np.stack([P0] * 3)


def _brute_force_u(d: float, dd: float, bp: np.ndarray, n: int = 1_000_001) -> float:
    """Independent reference: Mamdani by definition, centroid by a 10⁶-point trapezoid rule."""

    def mf(x: np.ndarray, p: np.ndarray) -> np.ndarray:
        # the five sets written out from their corner points (docs/design.md §4)
        corners = [(-1.0, -1.0, p[0], p[1]), (p[0], p[1], p[1], p[2]), (p[1], p[2], p[2], p[3]),
                   (p[2], p[3], p[3], p[4]), (p[3], p[4], 1.0, 1.0)]
        out = []
        for a, b, c, e in corners:
            up = np.ones_like(x) if b == a else (x - a) / (b - a)
            down = np.ones_like(x) if e == c else (e - x) / (e - c)
            out.append(np.clip(np.minimum(up, down), 0.0, 1.0))
        return np.array(out)

    md = mf(np.array([np.clip(d, -1, 1)]), bp[0])[:, 0]
    mdd = mf(np.array([np.clip(dd, -1, 1)]), bp[1])[:, 0]
    alpha = np.zeros(5)
    for i in range(5):
        for j in range(5):
            k = fuzzy.SET_NAMES.index(fuzzy.RULE_TABLE[i][j])
            alpha[k] = max(alpha[k], min(md[i], mdd[j]))
    y = np.linspace(-1.0, 1.0, n)
    mu = np.max(np.minimum(mf(y, bp[2]), alpha[:, None]), axis=0)
    dy = y[1] - y[0]
    w = np.full(n, dy)
    w[[0, -1]] *= 0.5
    return float(np.sum(w * mu * y) / np.sum(w * mu))


# --- rules and membership functions ----------------------------------------------------------
def test_rules_are_table_4_verbatim():
    expected = ["PB PS ZE ZE NS", "NB NS NS NS NS", "NS ZE ZE ZE PS", "ZE ZE PS PS PB",
                "PS ZE ZE NS NB"]
    assert [" ".join(row) for row in fuzzy.RULE_TABLE] == expected
    names = np.array(fuzzy.SET_NAMES)
    assert [" ".join(names[row]) for row in fuzzy.RULES] == expected
    assert not fuzzy.RULES.flags.writeable


def test_table_4_is_not_point_symmetric():
    # Observation: rows NB, ZE, PB satisfy rule(−i, −j) = −rule(i, j) but rows NS/PS do not
    # (NS is NS across, PS is ZE ZE PS PS PB), so u(−d, −Dd) = −u(d, Dd) does NOT hold.
    neg = 4 - fuzzy.RULES[::-1, ::-1]
    assert np.array_equal(neg[[0, 2, 4]], fuzzy.RULES[[0, 2, 4]])
    assert not np.array_equal(neg[1], fuzzy.RULES[1])
    # (NS, PS) → NS but its reflection (PS, NS) → ZE
    assert float(fuzzy.mamdani(-0.5, 0.5, BP0)) == pytest.approx(-1.25 / 3.0, abs=1e-14)
    assert float(fuzzy.mamdani(0.5, -0.5, BP0)) == pytest.approx(0.0, abs=1e-14)
    # the point-symmetric rows do give an odd surface where only they fire (|d| >= 0.75)
    dd = np.linspace(-1, 1, 41)
    assert np.allclose(fuzzy.mamdani(-0.9, -dd, BP0), -fuzzy.mamdani(0.9, dd, BP0), atol=1e-14)


def test_memberships_default_values_and_partition():
    mu = fuzzy.memberships(np.array([-1.0, -0.75, -0.625, 0.0, 0.25, 0.8, 2.0, -3.0]), P0)
    assert np.allclose(mu[0], [1, 0, 0, 0, 0])
    assert np.allclose(mu[1], [1, 0, 0, 0, 0])
    assert np.allclose(mu[2], [0.5, 0.5, 0, 0, 0])
    assert np.allclose(mu[3], [0, 0, 1, 0, 0])
    assert np.allclose(mu[4], [0, 0, 0.5, 0.5, 0])
    assert np.allclose(mu[5], [0, 0, 0, 0, 1])
    assert np.allclose(mu[6], [0, 0, 0, 0, 1])  # clipped to 1
    assert np.allclose(mu[7], [1, 0, 0, 0, 0])  # clipped to −1
    rng = np.random.default_rng(0)
    p = fuzzy.decode_genes(rng.uniform(0, 1, 15))[0, 1]
    mu = fuzzy.memberships(rng.uniform(-1.2, 1.2, 1000), p)
    assert np.allclose(mu.sum(axis=-1), 1.0)
    assert np.all((mu >= 0) & (mu <= 1))


@pytest.mark.parametrize("bad, match", [
    (np.zeros((2, 5)), r"must be \(3, 5\)"),
    (np.stack([P0, P0, [-0.75, -0.5, 0.6, 0.5, 0.75]]), r"output .* strictly increasing"),
    (np.stack([P0, [-1.0, -0.5, 0.0, 0.5, 0.75], P0]), r"input2 .* in \(-1, 1\)"),
    (np.stack([P0, P0, [np.nan] * 5]), "finite"),
])
def test_bad_breakpoints_raise(bad, match):
    with pytest.raises(ParameterError, match=match):
        fuzzy.mamdani(0.0, 0.0, bad)


def test_mamdani_rejects_non_finite_inputs():
    with pytest.raises(ParameterError, match="finite"):
        fuzzy.mamdani(np.array([0.0, np.nan]), 0.0, BP0)


# --- inference ---------------------------------------------------------------------------------
def test_exact_centroid_matches_brute_force_quadrature():
    rng = np.random.default_rng(1)
    cases = [(BP0, d, dd) for d, dd in rng.uniform(-1.1, 1.1, (4, 2))]
    genes = rng.uniform(0, 1, (8, 15))
    cases += [(bp, *rng.uniform(-1, 1, 2)) for bp in fuzzy.decode_genes(genes)]
    for bp, d, dd in cases:
        u = float(fuzzy.mamdani(d, dd, bp))
        assert abs(u - _brute_force_u(d, dd, bp)) < 1e-6


def test_mamdani_vectorised_shapes_and_range():
    d = np.linspace(-1.5, 1.5, 7)[:, None]
    dd = np.linspace(-1.5, 1.5, 5)[None, :]
    u = fuzzy.mamdani(d, dd, BP0)
    assert u.shape == (7, 5)
    assert np.all(np.abs(u) <= 1.0)
    assert float(fuzzy.mamdani(0.3, -0.2, BP0)) == pytest.approx(u.dtype.type(
        fuzzy.mamdani(np.array([0.3]), np.array([-0.2]), BP0)[0]))
    # inputs beyond ±1 are clipped
    assert fuzzy.mamdani(3.0, -7.0, BP0) == fuzzy.mamdani(1.0, -1.0, BP0)


def test_no_rule_fired_gives_zero():
    assert fuzzy._centroid(np.zeros(5), P0) == 0.0


def test_origin_and_single_rule_values():
    assert float(fuzzy.mamdani(0.0, 0.0, BP0)) == pytest.approx(0.0, abs=1e-15)
    # (d, Dd) = (ZE, PB) fires only "ZE AND PB → PS": the centroid of the PS triangle (0, .5, .75)
    assert float(fuzzy.mamdani(0.0, 1.0, BP0)) == pytest.approx(1.25 / 3.0, abs=1e-14)
    # (PB, PB) → NB: centroid of the trapezoid (−1, −1, −0.75, −0.5)
    a, b = np.array([-1.0, -0.75]), np.array([-0.75, -0.5])
    area = 0.25 + 0.125
    moment = 0.25 * a.mean() + 0.125 * (b[0] + (b[1] - b[0]) / 3.0)
    assert float(fuzzy.mamdani(1.0, 1.0, BP0)) == pytest.approx(moment / area, abs=1e-14)


def test_default_controller_damps_along_zero_acceleration():
    d = np.linspace(-1.2, 1.2, 481)
    u = fuzzy.mamdani(d, 0.0, BP0)
    assert np.all(u * d >= -1e-15)
    assert np.any(u * d > 0.1)  # not trivially zero
    ctrl = fuzzy.FuzzyController()
    v = d * ctrl.control.fuzzy_velocity_scale_m_per_s
    force = ctrl.force(v, 0.0)
    assert np.all(force * v <= 1e-12)
    assert np.allclose(force, -u * ctrl.control.fuzzy_max_force_N)


# --- genes -------------------------------------------------------------------------------------
def test_gene_names_and_bounds():
    lo, hi = fuzzy.gene_bounds()
    assert lo.shape == hi.shape == (15,)
    assert np.all(lo < hi)
    assert len(fuzzy.GENE_NAMES) == len(set(fuzzy.GENE_NAMES)) == 15
    assert fuzzy.GENE_NAMES[0] == "input1_g1" and fuzzy.GENE_NAMES[-1] == "output_g5"


def test_default_genes_decode_to_default_partition():
    bp = fuzzy.decode_genes(fuzzy.default_genes())
    assert bp.shape == (1, 3, 5)
    assert np.max(np.abs(bp[0] - BP0)) < 1e-12
    assert np.allclose(fuzzy.default_genes(ControlParams()), fuzzy.default_genes(), atol=1e-12)
    custom = ControlParams(fuzzy_mf_output=(-0.8, -0.4, 0.1, 0.45, 0.7))
    bp = fuzzy.decode_genes(fuzzy.default_genes(custom))[0]
    assert np.allclose(bp[2], custom.fuzzy_mf_output, atol=1e-12)


def test_every_gene_vector_in_box_decodes_to_ordered_partition():
    rng = np.random.default_rng(2)
    genes = np.vstack([rng.uniform(0, 1, (20000, 15)),
                       rng.integers(0, 2, (2000, 15)).astype(float)])  # box corners too
    bp = fuzzy.decode_genes(genes)
    gaps = np.diff(np.concatenate([np.full((*bp.shape[:2], 1), -1.0), bp,
                                   np.ones((*bp.shape[:2], 1))], axis=-1), axis=-1)
    assert np.all(gaps >= fuzzy.MIN_GAP - 1e-12)
    assert np.all((bp > -1) & (bp < 1))
    assert np.allclose(gaps.sum(axis=-1), 2.0)


def test_encode_decode_round_trip():
    rng = np.random.default_rng(3)
    genes = rng.uniform(0.02, 0.98, (500, 15))
    bp = fuzzy.decode_genes(genes)
    assert np.max(np.abs(fuzzy.encode_breakpoints(bp) - genes)) < 1e-9
    assert np.max(np.abs(fuzzy.decode_genes(fuzzy.encode_breakpoints(bp)) - bp)) < 1e-12
    # on the boundary the partition still round-trips
    edge = fuzzy.decode_genes(np.ones(15))
    assert np.allclose(fuzzy.decode_genes(fuzzy.encode_breakpoints(edge)), edge, atol=1e-12)


def test_genes_errors():
    with pytest.raises(ParameterError, match=r"input1_g3 of candidate 0 = 1.5 is outside"):
        fuzzy.decode_genes(np.r_[0.5, 0.5, 1.5, np.full(12, 0.5)])
    with pytest.raises(ParameterError, match=r"must be \(15,\) or \(P, 15\)"):
        fuzzy.decode_genes(np.zeros(14))
    narrow = np.stack([P0, P0, [-0.75, -0.5, 0.0, 0.1, 0.75]])
    with pytest.raises(ParameterError, match=r"output .* gap of 0.1 .* >= 0.2"):
        fuzzy.encode_breakpoints(narrow)


def test_decode_genes_no_longer_rounds():
    # The tables follow the breakpoints exactly: grid_points is accepted and ignored.
    rng = np.random.default_rng(4)
    genes = rng.uniform(0, 1, (50, 15))
    assert np.array_equal(fuzzy.decode_genes(genes, 561), fuzzy.decode_genes(genes))
    assert np.array_equal(fuzzy.FuzzyController.from_genes(genes[0]).breakpoints,
                          fuzzy.decode_genes(genes[0])[0])


# --- uniform-grid surfaces (plots), batches ------------------------------------------------------
def test_control_surface_layout():
    rng = np.random.default_rng(5)
    bps = fuzzy.decode_genes(rng.uniform(0, 1, (3, 15)))
    n = 41
    s = fuzzy.control_surfaces(bps, n)
    grid = np.linspace(-1, 1, n)
    assert s.shape == (3, n, n) and s.dtype == np.float64
    for p in range(3):
        direct = fuzzy.mamdani(grid[:, None], grid[None, :], bps[p])
        assert np.allclose(s[p], direct, atol=1e-14)  # surfaces[p, i, j] = u(grid[i], grid[j])
    ctrl = fuzzy.FuzzyController(bps[1])
    assert np.array_equal(ctrl.surface(n), s[1])
    assert ctrl.surface().shape == (101, 101)


def test_fuzzy_batch_and_default_batch():
    control = ControlParams(fuzzy_surface_points=17)
    rng = np.random.default_rng(8)
    genes = rng.uniform(0, 1, (4, 15))
    batch = fuzzy.fuzzy_batch(genes, control)
    assert batch.kind == FUZZY and batch.size == 4
    assert batch.surfaces.shape == (4, fuzzy.TABLE_ROWS, 2 * 17 * 17)
    # per-candidate scales, shape (P,)
    assert np.array_equal(batch.max_force_N, np.full(4, control.fuzzy_max_force_N))
    assert np.array_equal(batch.velocity_scale_m_per_s,
                          np.full(4, control.fuzzy_velocity_scale_m_per_s))
    assert np.array_equal(batch.acceleration_scale_m_per_s2,
                          np.full(4, control.fuzzy_acceleration_scale_m_per_s2))
    assert np.array_equal(batch.genes, genes)
    ctrl = fuzzy.FuzzyController.from_genes(genes[2], control)
    assert np.array_equal(batch.surfaces[2], ctrl.tables())
    assert np.array_equal(batch.select(2).surfaces[0], ctrl.tables())
    default = fuzzy.default_fuzzy_batch(control)
    assert default.size == 1
    assert np.allclose(default.genes, fuzzy.default_genes(), atol=1e-12)
    # one non-optimised controller: the GA's reference genes, bit for bit
    ref = fuzzy.fuzzy_batch(fuzzy.default_genes(control), control)
    assert np.array_equal(default.surfaces, ref.surfaces)
    assert np.array_equal(default.genes, ref.genes)
    # the genes round trip moves the breakpoints by round-off only
    assert np.allclose(default.surfaces[0], fuzzy.FuzzyController(control=control).tables(),
                       rtol=0.0, atol=1e-12)
    assert np.allclose(fuzzy.default_fuzzy_batch(ControlParams()).surfaces,
                       fuzzy.control_tables(BP0, 33), rtol=0.0, atol=1e-12)  # default m = 33
    # a partition the genes cannot represent (gap < MIN_GAP) is built from the breakpoints
    tight = ControlParams(fuzzy_surface_points=17,
                          fuzzy_mf_input1=(-0.75, -0.5, 0.0, 0.1, 0.75))
    odd = fuzzy.default_fuzzy_batch(tight)
    assert odd.genes is None
    assert np.array_equal(odd.surfaces[0], fuzzy.FuzzyController(control=tight).tables())
    with pytest.raises(ParameterError, match="ControlParams"):
        fuzzy.fuzzy_batch(genes, {"fuzzy_max_force_N": 1.0})


def test_table_layout_checks():
    good = fuzzy.control_tables(BP0, 5)
    assert ControllerBatch(FUZZY, np.zeros(1), good).surfaces.shape == (1, 37, 50)
    for bad in (np.zeros((1, 41, 41)), np.zeros((1, 37, 2 * 36)), np.zeros((1, 37, 18)),
                np.zeros((37,))):
        with pytest.raises(ParameterError, match="must be"):
            fuzzy.table_points(bad)
    with pytest.raises(ParameterError, match="3-D with P = 1"):
        ControllerBatch(FUZZY, np.zeros(1), np.zeros((2, 37, 50)))
    assert ControllerBatch.passive(3).surfaces.shape == (3, 1, 1)  # other kinds: placeholder


def test_tabulate_and_scale_tables():
    rng = np.random.default_rng(26)
    bp = fuzzy.decode_genes(rng.uniform(0, 1, 15))[0]
    x, y = rng.uniform(-1.0, 1.0, (2, 2000))
    lin = fuzzy.tabulate(lambda d, dd: 0.2 - dd + 0.3 * d, bp, 9)
    assert lin.shape == (37, 2 * 81)
    assert np.allclose(fuzzy.interpolate_surface(lin, x, y), 0.2 - y + 0.3 * x, atol=1e-14)
    const = fuzzy.tabulate(lambda d, dd: 0.5, bp, 5)
    assert np.allclose(fuzzy.interpolate_surface(const, x, y), 0.5, atol=1e-15)
    tables = fuzzy.control_tables(bp, 9)
    small = fuzzy.scale_tables(tables, 1e-4)
    assert np.array_equal(small[:, 0], tables[:, 0])  # breakpoints untouched
    base = fuzzy.interpolate_surface(tables[0], x, y)
    assert np.allclose(fuzzy.interpolate_surface(small[0], x, y), 1e-4 * base, rtol=1e-14,
                       atol=1e-20)
    with pytest.raises(ParameterError, match=r"must be \(3, 5\)"):
        fuzzy.tabulate(lambda d, dd: d, np.stack([BP0, BP0]), 5)


def test_fuzzy_surface_points_means_table_nodes():
    assert ControlParams().fuzzy_surface_points == 33
    for bad in (32, 3, 131, 561, True, 33.0):
        with pytest.raises(ParameterError, match="odd integer in"):
            ControlParams(fuzzy_surface_points=bad)


# --- stability -----------------------------------------------------------------------------------
def test_corner_mobility_matrix():
    s = SuspensionParams()
    m_eff = corner_effective_mass_kg(s)
    a, b, half = 1.25, 1.38, 0.75
    expected_front = 1.0 / (1 / 1376 + a**2 / 2344 + half**2 / 484)
    expected_rear = 1.0 / (1 / 1376 + b**2 / 2344 + half**2 / 484)
    assert np.allclose(m_eff, [expected_front] * 2 + [expected_rear] * 2)
    assert m_eff[0] == pytest.approx(391.3, abs=0.1)
    lam = np.linalg.eigvalsh(corner_mobility_matrix(s))
    # the roll mode (+, −, +, −) is an eigenvector with eigenvalue 4·(w/2)²/I_x
    assert lam[-1] == pytest.approx(4 * half**2 / 484, rel=1e-12)
    assert lam[0] == pytest.approx(0.0, abs=1e-12)  # four corners, three body DOF


def test_default_loop_gain_below_half():
    control, susp = ControlParams(), SuspensionParams()
    g_full = loop_gain(fuzzy.default_breakpoints(), control, susp)
    g_corner = loop_gain(fuzzy.default_breakpoints(), control, susp, coupling="corner")
    assert 0.0 < g_corner < g_full <= 0.5
    # g scales as F_max / a_s
    weak = ControlParams(
        fuzzy_acceleration_scale_m_per_s2=2 * control.fuzzy_acceleration_scale_m_per_s2)
    assert loop_gain(fuzzy.default_breakpoints(), weak, susp) == pytest.approx(g_full / 2)
    with pytest.raises(ParameterError, match="coupling='both' is not allowed"):
        loop_gain(fuzzy.default_breakpoints(), control, susp, coupling="both")


# --- segment-pair tables (the kernel's lookup) ---------------------------------------------------
M = 33


def _segment_nodes(bp: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """x positions of the table nodes of every segment: shape (6, m)."""
    edges = np.concatenate(([-1.0], bp, [1.0]))
    t = np.linspace(0.0, 1.0, m)
    return edges[:-1, None] + t[None, :] * np.diff(edges)[:, None], t


def test_control_tables_layout_and_exact_nodes():
    rng = np.random.default_rng(20)
    bps = fuzzy.decode_genes(rng.uniform(0, 1, (3, 15)))
    m = 9
    tables = fuzzy.control_tables(bps, m)
    assert tables.shape == (3, fuzzy.TABLE_ROWS, 2 * m * m) and tables.dtype == np.float64
    assert fuzzy.table_points(tables) == fuzzy.table_points(tables[0]) == m
    for p in range(3):
        row0 = tables[p, 0]
        assert np.array_equal(row0[:10], bps[p, :2].ravel())
        assert row0[10] == m - 1
        edges = np.concatenate(([-1.0], bps[p, 0], [1.0]))
        assert np.array_equal(row0[11:17], edges[:-1])
        assert np.allclose(row0[17:23], (m - 1) / np.diff(edges), rtol=1e-15)
        assert not np.any(row0[35:])
        xs, _ = _segment_nodes(bps[p, 0], m)
        ys, _ = _segment_nodes(bps[p, 1], m)
        for i in range(6):
            for j in range(6):
                nd = tables[p, 1 + 6 * i + j].reshape(m, m, 2)
                direct = fuzzy.mamdani(xs[i][:, None], ys[j][None, :], bps[p])
                assert np.all(nd[..., 1] > 0)
                assert np.allclose(nd[..., 0] / nd[..., 1], direct, atol=1e-14, rtol=0)
                # the lookup reproduces the node values (to the rounding of x → node index)
                got = fuzzy.interpolate_surface(tables[p], np.repeat(xs[i], m), np.tile(ys[j], m))
                assert np.allclose(got, direct.ravel(), atol=1e-12, rtol=0)


def test_control_tables_validation():
    with pytest.raises(ParameterError, match="odd integer >= 5"):
        fuzzy.control_tables(BP0, 32)
    with pytest.raises(ParameterError, match="odd integer >= 5"):
        fuzzy.control_tables(BP0, 3)
    with pytest.raises(ParameterError, match=r"must be \(\[P,\] 37, 2\*m\*m\)"):
        fuzzy.interpolate_surface(np.zeros((37, 100)), 0.0, 0.0)
    with pytest.raises(ParameterError, match="one candidate"):
        fuzzy.interpolate_surface(fuzzy.control_tables(BP0, 5), 0.0, 0.0)


def test_table_lookup_reproduces_kinks_on_triangle_edges():
    # N = a pyramid (kinks on both diagonals and, through min, nowhere else) plus a linear
    # function, D = 2: linear interpolation on the kink-aligned triangles is exact. The wrong
    # split in any quadrant would be off by up to h/2 = 1/(2(m − 1)).
    m = 7
    tables = fuzzy.control_tables(BP0, m)[0].copy()
    t = np.linspace(0.0, 1.0, m)
    tx, ty = t[:, None], t[None, :]

    def f(tx, ty, r):
        pyramid = np.minimum(np.minimum(tx, 1.0 - tx), np.minimum(ty, 1.0 - ty))
        return pyramid + 0.1 * r + 0.3 * tx - 0.2 * ty

    for r in range(36):
        nd = tables[1 + r].reshape(m, m, 2)
        nd[..., 0] = 2.0 * f(tx, ty, r)
        nd[..., 1] = 2.0
    rng = np.random.default_rng(21)
    x, y = rng.uniform(-1.0, 1.0, (2, 20000))
    edges = np.concatenate(([-1.0], P0, [1.0]))
    i = np.clip(np.searchsorted(edges, x, side="left") - 1, 0, 5)
    j = np.clip(np.searchsorted(edges, y, side="left") - 1, 0, 5)
    sx = (x - edges[i]) / np.diff(edges)[i]
    sy = (y - edges[j]) / np.diff(edges)[j]
    expected = f(sx, sy, 6 * i + j)
    assert np.allclose(fuzzy.interpolate_surface(tables, x, y), expected, atol=1e-13, rtol=0)


def test_table_lookup_clipping_and_nan():
    rng = np.random.default_rng(22)
    bp = fuzzy.decode_genes(rng.uniform(0, 1, 15))[0]
    table = fuzzy.control_tables(bp, M)[0]
    for x, y in ((5.0, -5.0), (-1.5, 0.3), (0.2, 7.0), (np.inf, -np.inf), (1.0 + 1e-9, 2.0)):
        cx, cy = np.clip(x, -1, 1), np.clip(y, -1, 1)
        assert fuzzy.table_lookup(table, x, y) == fuzzy.table_lookup(table, cx, cy)
    for cx, cy in ((-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)):  # nodes
        assert fuzzy.table_lookup(table, cx, cy) == pytest.approx(
            float(fuzzy.mamdani(cx, cy, bp)), abs=1e-14)
    assert np.isnan(fuzzy.surface_lookup(table, np.nan, 0.0))
    assert np.isnan(fuzzy.surface_lookup(table, 0.0, np.nan))
    assert fuzzy.table_lookup is fuzzy.surface_lookup


def test_table_lookup_continuous_across_segment_and_cell_edges():
    rng = np.random.default_rng(23)
    bps = np.concatenate([BP0[None], fuzzy.decode_genes(rng.uniform(0, 1, (4, 15)))])
    tables = fuzzy.control_tables(bps, M)
    eps = 1e-12
    for p in range(bps.shape[0]):
        other = rng.uniform(-1, 1, 200)
        # segment edges (the breakpoints) and the cell edges of one segment of each input
        lines_x = np.concatenate([bps[p, 0], _segment_nodes(bps[p, 0], M)[0][2, 1:-1]])
        lines_y = np.concatenate([bps[p, 1], _segment_nodes(bps[p, 1], M)[0][3, 1:-1]])
        for c in lines_x:
            lo = fuzzy.interpolate_surface(tables[p], c - eps, other)
            hi = fuzzy.interpolate_surface(tables[p], c + eps, other)
            at = fuzzy.interpolate_surface(tables[p], c, other)
            assert np.max(np.abs(hi - lo)) < 1e-9 and np.max(np.abs(at - lo)) < 1e-9
        for c in lines_y:
            lo = fuzzy.interpolate_surface(tables[p], other, c - eps)
            hi = fuzzy.interpolate_surface(tables[p], other, c + eps)
            assert np.max(np.abs(hi - lo)) < 1e-9


def test_table_lookup_matches_vectorised_and_batch_independent():
    rng = np.random.default_rng(24)
    bps = fuzzy.decode_genes(rng.uniform(0, 1, (5, 15)))
    tables = fuzzy.control_tables(bps, M)
    single = fuzzy.control_tables(bps[3], M)[0]
    assert np.array_equal(tables[3], single)  # a candidate's table does not depend on the batch
    x, y = rng.uniform(-1.2, 1.2, (2, 50))
    vec = fuzzy.interpolate_surface(tables[3], x, y)
    assert np.array_equal(vec, [fuzzy.table_lookup(tables[3], a, b) for a, b in zip(x, y, strict=True)])


def test_slope_bound_is_tight_upper_bound_of_the_interpolant():
    rng = np.random.default_rng(25)
    bps = np.concatenate([BP0[None], fuzzy.decode_genes(rng.uniform(0, 1, (2, 15)))])
    tables = fuzzy.control_tables(bps, M)
    bound = table_slopes(tables)
    assert np.array_equal(bound, max_acceleration_slope(bps, M))
    x = np.linspace(-1, 1, 2001)[:, None]
    y = np.linspace(-1, 1, 4001)[None, :]
    for p in range(bps.shape[0]):
        u = fuzzy.interpolate_surface(tables[p], x, y)
        fd = np.abs(np.diff(u, axis=1)).max() / (y[0, 1] - y[0, 0])
        # rigorous, and tight: measured 1.02–1.08 × the finite-difference slope
        assert fd <= bound[p] <= 1.1 * fd
    assert bound[0] == pytest.approx(8.53, abs=0.01)
    with pytest.raises(ParameterError, match="must be"):
        table_slopes(tables[0])
