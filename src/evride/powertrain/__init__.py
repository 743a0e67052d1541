"""The energy half of the study (paper §2, Table 1, Eqs. 1–4).

Backward-facing longitudinal model (:mod:`.longitudinal`), motor envelope and loss map
(:mod:`.motor`), ADVISOR RINT battery (:mod:`.battery`), capacity fade (:mod:`.aging`), and
the chain cycle → traction power → battery → fade (:mod:`.drive`).

>>> from evride import cycles, powertrain
>>> from evride.params import get_parameter_set
>>> res = powertrain.simulate_drive(cycles.load("udds"), get_parameter_set("paper"))
>>> 80 < res.metrics["wh_per_km"] < 250
True
"""

from __future__ import annotations

from .aging import FadeInputs, capacity_fade, project_fade
from .battery import BATTERY_FLAGS, BatteryTrace, PackTables, pack_tables, simulate_battery
from .drive import (
    DRIVE_METRIC_KEYS,
    METRIC_KEYS,
    DriveResult,
    LimitEvents,
    TractionTrace,
    simulate_drive,
    traction_power,
)
from .longitudinal import RoadLoad, road_load, wheel_to_motor
from .motor import MotorModel

__all__ = [
    "BATTERY_FLAGS",
    "DRIVE_METRIC_KEYS",
    "METRIC_KEYS",
    "BatteryTrace",
    "DriveResult",
    "FadeInputs",
    "LimitEvents",
    "MotorModel",
    "PackTables",
    "RoadLoad",
    "TractionTrace",
    "capacity_fade",
    "pack_tables",
    "project_fade",
    "road_load",
    "simulate_battery",
    "simulate_drive",
    "traction_power",
    "wheel_to_motor",
]
