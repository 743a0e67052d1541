"""Numerical settings of the closed-loop simulation (docs/design.md §4 time step)."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError
from ._checks import check_range


@dataclass(frozen=True)
class SimulationParams:
    """Time step and output rate. SI units.

    Attributes
    ----------
    dt_s : float
        Suspension/controller step (design.md §4: 2 ms); the linear plant is discretised exactly.
    output_dt_s : float
        Interval of recorded time series in single runs (a multiple of ``dt_s``).
    command_midstep_extrapolation : bool
        Hold the controller command extrapolated to mid-step, u_k + ½(u_k − u_k−1), over each
        step instead of u_k (docs/design.md §4: holding the output is the main error source; the
        extrapolated value is the step average of a linearly varying command). Default on.
    """

    dt_s: float = 0.002
    output_dt_s: float = 0.02
    command_midstep_extrapolation: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.command_midstep_extrapolation, bool):
            raise ParameterError(
                "SimulationParams.command_midstep_extrapolation="
                f"{self.command_midstep_extrapolation!r} must be true or false"
            )
        check_range(self, "dt_s", 1e-5, 0.02)
        check_range(self, "output_dt_s", self.dt_s, 10.0)
        ratio = self.output_dt_s / self.dt_s
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ParameterError(
                f"SimulationParams.output_dt_s={self.output_dt_s} s must be a whole multiple of "
                f"dt_s={self.dt_s} s"
            )
