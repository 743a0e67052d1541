"""Controller parameters: skyhook (paper Eq. 9) and fuzzy (paper §4, Table 4; docs/design.md §4)."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError
from ._checks import check_positive

DEFAULT_MF_BREAKPOINTS = (-0.75, -0.5, 0.0, 0.5, 0.75)


@dataclass(frozen=True)
class ControlParams:
    """Settings of the skyhook and fuzzy corner controllers. SI units.

    Attributes
    ----------
    skyhook_damping_Ns_per_m : float
        c_sh of Eq. 9 per corner. The paper gives no value.
    fuzzy_velocity_scale_m_per_s : float
        Input d (corner body velocity) is divided by this and clipped to [−1, 1]. Default
        0.25 m/s: corner body velocities of 0.02–0.1 m/s on ISO class A–B roads map to
        d ≈ 0.1–0.4, the rising part of Table 4's Dd = ZE column (u peaks near d = 0.5 and
        falls back to 0 beyond d = 0.75 where row PB gives ZE). Near the origin the default
        controller then acts like a skyhook of about F_max·0.7/v_s ≈ 2800 N·s/m.
    fuzzy_acceleration_scale_m_per_s2 : float
        Input Dd (corner body acceleration) is divided by this and clipped to [−1, 1]. Default
        130 m/s², set by stability, not by the signal range (docs/design.md §4 "stability"): the
        exact-centroid surface of Table 4 has max|∂S/∂Dd| ≈ 8.5 for the default partition
        (up to ≈ 27 at gene-box corners with the narrowest input-2 sets), so the acceleration
        loop gain g = F_max·max|∂S/∂Dd|·λ_max(A)/a_s (:func:`evride.control.stability.loop_gain`,
        λ_max(A) = 1/215 kg, the roll mode) is ≈ 0.31 for the default controller and stays below 1
        over the whole gene box (≈ 0.96 at its worst corners; 120 m/s² gave 1.04 there).
        The price: on class A–B roads (0.3–1.5 m/s²)
        Dd uses only ~1 % of its range; a scale of a few m/s² would give g ≈ 7 and a
        chattering loop.
    fuzzy_max_force_N : float
        F = −u·F_max. Default 1000 N.
    fuzzy_surface_points : int
        Nodes per axis m of the compiled controller's tables
        (:func:`evride.control.fuzzy.control_tables`): one m × m table per pair of input
        segments, interpolated on kink-aligned triangles. Odd, in [5, 129]. Default 33:
        within 0.001 (0.1 % of F_max) of direct inference over the whole input square for
        every gene vector sampled (0.0002 for the default partition); the error falls as
        1/(m − 1)². Memory per candidate 37·2·m²·8 bytes (645 kB at 33).
    fuzzy_mf_input1, fuzzy_mf_input2, fuzzy_mf_output : tuple of float
        Non-optimised breakpoints p1 < … < p5 on [−1, 1] (docs/design.md §4).
    """

    skyhook_damping_Ns_per_m: float = 1500.0
    fuzzy_velocity_scale_m_per_s: float = 0.25
    fuzzy_acceleration_scale_m_per_s2: float = 130.0
    fuzzy_max_force_N: float = 1000.0
    fuzzy_surface_points: int = 33
    fuzzy_mf_input1: tuple[float, ...] = DEFAULT_MF_BREAKPOINTS
    fuzzy_mf_input2: tuple[float, ...] = DEFAULT_MF_BREAKPOINTS
    fuzzy_mf_output: tuple[float, ...] = DEFAULT_MF_BREAKPOINTS

    def __post_init__(self) -> None:
        check_positive(self, "skyhook_damping_Ns_per_m", "fuzzy_velocity_scale_m_per_s",
                       "fuzzy_acceleration_scale_m_per_s2", "fuzzy_max_force_N")
        n = self.fuzzy_surface_points
        if isinstance(n, bool) or not isinstance(n, int) or not 5 <= n <= 129 or n % 2 == 0:
            raise ParameterError(
                f"ControlParams.fuzzy_surface_points={self.fuzzy_surface_points!r} must be an "
                "odd integer in [5, 129]"
            )
        for name in ("fuzzy_mf_input1", "fuzzy_mf_input2", "fuzzy_mf_output"):
            p = tuple(getattr(self, name))
            object.__setattr__(self, name, p)
            ok = len(p) == 5 and all(-1.0 < x < 1.0 for x in p) and all(
                p[i] < p[i + 1] for i in range(4)
            )
            if not ok:
                raise ParameterError(
                    f"ControlParams.{name}={list(p)} must be 5 strictly increasing values "
                    "in (-1, 1)"
                )
