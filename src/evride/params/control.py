"""Controller parameters: skyhook (paper Eq. 9) and fuzzy (paper §4, Table 4; DESIGN §4)."""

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
        Input d (corner body velocity) is divided by this and clipped to [−1, 1].
    fuzzy_acceleration_scale_m_per_s2 : float
        Input Dd (corner body acceleration) is divided by this and clipped to [−1, 1].
    fuzzy_max_force_N : float
        F = −u·F_max.
    fuzzy_surface_points : int
        Grid points per axis of the compiled control surface.
    fuzzy_mf_input1, fuzzy_mf_input2, fuzzy_mf_output : tuple of float
        Non-optimised breakpoints p1 < … < p5 on [−1, 1] (DESIGN §4).
    """

    skyhook_damping_Ns_per_m: float = 1500.0
    fuzzy_velocity_scale_m_per_s: float = 0.3
    fuzzy_acceleration_scale_m_per_s2: float = 5.0
    fuzzy_max_force_N: float = 1000.0
    fuzzy_surface_points: int = 101
    fuzzy_mf_input1: tuple[float, ...] = DEFAULT_MF_BREAKPOINTS
    fuzzy_mf_input2: tuple[float, ...] = DEFAULT_MF_BREAKPOINTS
    fuzzy_mf_output: tuple[float, ...] = DEFAULT_MF_BREAKPOINTS

    def __post_init__(self) -> None:
        check_positive(self, "skyhook_damping_Ns_per_m", "fuzzy_velocity_scale_m_per_s",
                       "fuzzy_acceleration_scale_m_per_s2", "fuzzy_max_force_N")
        if not isinstance(self.fuzzy_surface_points, int) or not 11 <= self.fuzzy_surface_points <= 2001:
            raise ParameterError(
                f"ControlParams.fuzzy_surface_points={self.fuzzy_surface_points!r} must be an "
                "integer in [11, 2001]"
            )
        for name in ("fuzzy_mf_input1", "fuzzy_mf_input2", "fuzzy_mf_output"):
            p = tuple(getattr(self, name))
            object.__setattr__(self, name, p)
            ok = len(p) == 5 and all(-1.0 < x < 1.0 for x in p) and all(
                p[i] < p[i + 1] for i in range(4)
            )
            if not ok:
                raise ParameterError(
                    f"ControlParams.{name}={list(p)} must be 5 strictly increasing values in (-1, 1)"
                )
