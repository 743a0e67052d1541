"""Full-car active suspension: model, exact discretisation, batched closed-loop kernel.

The public entry points (docs/architecture.md) are :func:`prepare_ride`,
:func:`run_ride_batch`, :func:`run_ride_single`, :func:`compile_kernels` and
:func:`controller_from_name`; :class:`FullCarModel` gives the matrices of paper Eq. 5.
"""

from __future__ import annotations

from .fullcar import CORNERS, FullCarModel
from .ride import (
    METRIC_KEYS,
    RIDE_METRIC_KEYS,
    RideMetrics,
    RideSeries,
    RideSetup,
    compile_kernels,
    controller_from_name,
    prepare_ride,
    run_ride_batch,
    run_ride_single,
)

__all__ = [
    "CORNERS",
    "METRIC_KEYS",
    "RIDE_METRIC_KEYS",
    "FullCarModel",
    "RideMetrics",
    "RideSeries",
    "RideSetup",
    "compile_kernels",
    "controller_from_name",
    "prepare_ride",
    "run_ride_batch",
    "run_ride_single",
]
