"""Algebraic loop of the fuzzy controller's acceleration input (docs/design.md §4 "stability").

Input 2 of each corner controller is the corner body acceleration Dd, and the actuator force
reaches that acceleration instantly through the body. With F = −u·F_max and
u = S(d/v_s, Dd/a_s), a small change δa of the corner accelerations changes the commanded forces
by δF = −(F_max/a_s)·diag(∂S/∂y)·δa, and the forces change the accelerations by δa = A·δF, where
A (4 × 4) is the corner mobility matrix of the rigid body:

    A_ij = 1/m_s + x_i·x_j/I_y + y_i·y_j/I_x,
    x = (a, a, −b, −b),  y = (w_f/2, −w_f/2, w_r/2, −w_r/2)

(corner order FL, FR, RL, RR; forces on the wheels do not enter the body accelerations). Where
S falls with Dd (Table 4 rows NB and PB) the loop is positive; with the 10 ms actuator lag a
one-step discrete loop grows when its gain exceeds 1. The gain is bounded by

    g = F_max·max|∂S/∂y|/a_s · λ,

with λ = λ_max(A) ("full": the worst pattern over the four corners, here the roll mode, in
which Table 4's point-symmetric rows NB/PB give all four corners the same slope) or
λ = max_i A_ii = 1/m_eff ("corner": one corner alone, 1/m_eff = 1/m_s + x_i²/I_y + y_i²/I_x).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..errors import ParameterError
from ..params.control import ControlParams
from ..params.suspension import SuspensionParams
from .fuzzy import (
    _R0_SCALE,
    _R0_STEPS,
    N_SEGMENTS,
    control_tables,
    table_points,
    validate_breakpoints,
)

__all__ = ["corner_effective_mass_kg", "corner_mobility_matrix", "loop_gain",
           "max_acceleration_slope", "table_slopes"]


def corner_mobility_matrix(suspension: SuspensionParams) -> np.ndarray:
    """Corner body acceleration per unit corner force, A (4, 4) in 1/kg (FL, FR, RL, RR).

    Parameters
    ----------
    suspension : SuspensionParams
        Sprung mass, pitch and roll inertia, a, b and the tracks.

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        Symmetric positive semi-definite; A[i, j] = ∂(z̈_s,i)/∂F_j.
    """
    if not isinstance(suspension, SuspensionParams):
        raise ParameterError(
            f"suspension must be a SuspensionParams, got {type(suspension).__name__}")
    s = suspension
    a, b = s.cg_to_front_axle_m, s.cg_to_rear_axle_m
    x = np.array([a, a, -b, -b])  # pitch lever, nose-up positive (docs/design.md §3)
    y = 0.5 * np.array([s.track_front_m, -s.track_front_m, s.track_rear_m, -s.track_rear_m])
    return (1.0 / s.sprung_mass_kg + np.outer(x, x) / s.pitch_inertia_kg_m2
            + np.outer(y, y) / s.roll_inertia_kg_m2)


def corner_effective_mass_kg(suspension: SuspensionParams) -> np.ndarray:
    """Effective body mass m_eff (4,) seen by a vertical force at each corner alone (kg).

    With the paper's values: ≈ 391 kg front, 370 kg rear.
    """
    return 1.0 / np.diag(corner_mobility_matrix(suspension))


@nb.njit(cache=True)
def _triangle_slope(n0: float, d0: float, n1: float, d1: float, n2: float, d2: float,
                    nv: float, dv: float) -> float:
    # On a triangle N and D are linear, so ∂(N/D)/∂v = L/D² with L = N_v·D − N·D_v linear
    # too: |L| is largest and D smallest at vertices, which bounds |∂u/∂v| from above.
    big = max(abs(nv * d0 - n0 * dv), max(abs(nv * d1 - n1 * dv), abs(nv * d2 - n2 * dv)))
    small = min(d0, min(d1, d2))
    return big / (small * small)


@nb.njit(cache=True)
def _table_slopes(tables: np.ndarray) -> np.ndarray:
    n_cand = tables.shape[0]
    out = np.zeros(n_cand)
    for p in range(n_cand):
        t = tables[p]
        steps = int(t[0, _R0_STEPS])
        m2 = 2 * (steps + 1)
        half = steps >> 1
        best = 0.0
        for i in range(N_SEGMENTS):
            for j in range(N_SEGMENTS):
                r = 1 + N_SEGMENTS * i + j
                scale = t[0, _R0_SCALE[1] + j]  # d(node coordinate)/d(Dd), segment j
                for a in range(steps):
                    for b in range(steps):
                        k = a * m2 + 2 * b
                        k1 = k + m2
                        n00, d00, n01, d01 = t[r, k], t[r, k + 1], t[r, k + 2], t[r, k + 3]
                        n10, d10, n11, d11 = t[r, k1], t[r, k1 + 1], t[r, k1 + 2], t[r, k1 + 3]
                        # the two triangles of the cell, split as in surface_lookup
                        if (a < half) == (b < half):
                            s1 = _triangle_slope(n00, d00, n10, d10, n11, d11,
                                                 n11 - n10, d11 - d10)
                            s2 = _triangle_slope(n00, d00, n01, d01, n11, d11,
                                                 n01 - n00, d01 - d00)
                        else:
                            s1 = _triangle_slope(n00, d00, n10, d10, n01, d01,
                                                 n01 - n00, d01 - d00)
                            s2 = _triangle_slope(n11, d11, n10, d10, n01, d01,
                                                 n11 - n10, d11 - d10)
                        best = max(best, max(s1, s2) * scale)
        out[p] = best
    return out


def table_slopes(tables: np.ndarray) -> np.ndarray:
    """Upper bound of max |∂u/∂Dd| (P,) of the interpolant the kernel evaluates.

    Parameters
    ----------
    tables : numpy.ndarray, shape (P, 37, 2·m·m)
        Tables from :func:`evride.control.fuzzy.control_tables` (``ControllerBatch.surfaces``).

    Returns
    -------
    numpy.ndarray, shape (P,)
    """
    if np.ndim(tables) != 3:
        raise ParameterError(f"tables of shape {np.shape(tables)} must be (P, 37, 2*m*m)")
    table_points(tables)
    return _table_slopes(np.ascontiguousarray(tables, dtype=np.float64))


def max_acceleration_slope(breakpoints: np.ndarray, n_points: int) -> np.ndarray:
    """max |∂S/∂y| (P,) of the compiled controllers the kernel interpolates.

    Parameters
    ----------
    breakpoints : array_like, shape (P, 3, 5) or (3, 5)
    n_points : int
        Table nodes per axis m (:func:`evride.control.fuzzy.control_tables`).

    Returns
    -------
    numpy.ndarray, shape (P,)

    Notes
    -----
    On each triangle of the lookup N and D are linear and ∂(N/D)/∂y = L/D² with L linear, so
    max|L|/min D² over the triangle's vertices is a rigorous bound of the slope there; it
    exceeds the interpolant's true maximum by < 4 % at m = 33 (the variation of D across a
    cell). Values at m = 33: default partition 8.53 (direct inference ≈ 8.5, a spike at
    (±0.75, ±0.75) where Table 4 puts PB next to NB); up to ≈ 27 over the gene box (box
    corners with the narrowest input-2 sets). The former bilinear 561-point surface gave
    7.87 and 22.4: it smoothed the spikes.
    """
    bp = validate_breakpoints(breakpoints)
    return _table_slopes(control_tables(bp, n_points))


def loop_gain(breakpoints: np.ndarray, control: ControlParams, suspension: SuspensionParams,
              *, coupling: str = "full", n_points: int | None = None) -> float | np.ndarray:
    """Gain of the acceleration feedback loop; below 1 the loop cannot run away.

    Parameters
    ----------
    breakpoints : array_like, shape (3, 5) or (P, 3, 5)
        Fuzzy breakpoints (input 1, input 2, output).
    control : ControlParams
        a_s (``fuzzy_acceleration_scale_m_per_s2``), F_max and the surface size.
    suspension : SuspensionParams
        Body mass, inertias and geometry.
    coupling : {"full", "corner"}
        ``"full"``: λ_max of the corner mobility matrix (all four controllers together, a
        rigorous bound); ``"corner"``: the worst single corner, 1/m_eff (design.md §4's m_corner).
    n_points : int, optional
        Table nodes per axis m (default ``control.fuzzy_surface_points``).

    Returns
    -------
    float or numpy.ndarray
        g = F_max·max|∂S/∂y|/(a_s·m_eff); a float for one (3, 5) set, else shape (P,).
    """
    if not isinstance(control, ControlParams):
        raise ParameterError(f"control must be a ControlParams, got {type(control).__name__}")
    mob = corner_mobility_matrix(suspension)
    if coupling == "full":
        lam = float(np.linalg.eigvalsh(mob)[-1])
    elif coupling == "corner":
        lam = float(np.diag(mob).max())
    else:
        raise ParameterError(f"coupling={coupling!r} is not allowed; choose 'full' or 'corner'")
    n = control.fuzzy_surface_points if n_points is None else n_points
    slope = max_acceleration_slope(breakpoints, n)
    g = control.fuzzy_max_force_N * slope * lam / control.fuzzy_acceleration_scale_m_per_s2
    return float(g[0]) if np.ndim(breakpoints) == 2 else g
