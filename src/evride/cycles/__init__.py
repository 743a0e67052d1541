"""Drive cycles: bundled UDDS, NEDC and WLTC class 3b, and user CSV files.

>>> from evride import cycles
>>> c = cycles.load("wltc3")
>>> round(c.stats().distance_km, 2)
23.27
"""

from __future__ import annotations

from .cycle import CycleStats, DriveCycle
from .loader import (
    BUILTIN_CYCLES,
    MAX_ACCELERATION_M_PER_S2,
    MAX_SPEED_KMH,
    MAX_TIME_GAP_S,
    TIME_UNITS,
    builtin_names,
    load,
    load_csv,
)

__all__ = ["BUILTIN_CYCLES", "MAX_ACCELERATION_M_PER_S2", "MAX_SPEED_KMH", "MAX_TIME_GAP_S",
           "TIME_UNITS", "CycleStats", "DriveCycle", "builtin_names", "load", "load_csv"]
