"""Road-input parameters (ISO 8608; paper §2.3; DESIGN §4; MODEL_FACTS §2)."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError
from ._checks import check_choice, check_nonnegative, check_positive, check_range

ISO_CLASSES = ("A", "B", "C", "D", "E", "F", "G", "H")
PSD_LEVELS = ("lower", "geomean", "upper")
STOP_HANDLING = ("zero", "hold")


@dataclass(frozen=True)
class RoadParams:
    """How the road profile is made and turned into wheel inputs. SI units.

    Attributes
    ----------
    iso_class : str
        ISO 8608 class A–H (default A).
    psd_level : str
        Which Gd(n0) of the class: ``"geomean"`` (default), ``"lower"`` or ``"upper"`` limit.
    waviness : float
        w of Gd(n) = Gd(n0)(n/n0)^−w (ISO 8608: 2).
    n_min_cycles_per_m, n_max_cycles_per_m : float
        Spatial-frequency band (0.01–10 cycles/m, ISO 8608:2016 notes).
    spacing_m : float
        Profile sample spacing (≤ 0.05 m to resolve 10 cycles/m).
    profile_csv : str
        Path of a measured profile (distance, left, right in m); empty = generate ISO 8608.
    stop_handling : str
        ``"zero"`` (paper: inputs 0 while v < threshold) or ``"hold"`` (elevation kept).
    stop_speed_threshold_m_per_s : float
        Speed below which the vehicle counts as stopped (paper: 0.1 m/s).
    """

    iso_class: str = "A"
    psd_level: str = "geomean"
    waviness: float = 2.0
    n_min_cycles_per_m: float = 0.01
    n_max_cycles_per_m: float = 10.0
    spacing_m: float = 0.05
    profile_csv: str = ""
    stop_handling: str = "zero"
    stop_speed_threshold_m_per_s: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "iso_class", str(self.iso_class).upper())
        check_choice(self, "iso_class", ISO_CLASSES)
        check_choice(self, "psd_level", PSD_LEVELS)
        check_choice(self, "stop_handling", STOP_HANDLING)
        check_range(self, "waviness", 0.5, 4.0)
        check_positive(self, "n_min_cycles_per_m", "n_max_cycles_per_m", "spacing_m")
        check_nonnegative(self, "stop_speed_threshold_m_per_s")
        if self.n_min_cycles_per_m >= self.n_max_cycles_per_m:
            raise ParameterError(
                f"RoadParams.n_min_cycles_per_m={self.n_min_cycles_per_m} must be below "
                f"n_max_cycles_per_m={self.n_max_cycles_per_m}"
            )
        if self.spacing_m > 0.5 / self.n_max_cycles_per_m:
            raise ParameterError(
                f"RoadParams.spacing_m={self.spacing_m} m is too coarse for n_max_cycles_per_m="
                f"{self.n_max_cycles_per_m}; must be <= {0.5 / self.n_max_cycles_per_m} m"
            )
