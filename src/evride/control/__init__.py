"""Suspension controllers: passive, skyhook (paper Eq. 9) and fuzzy (paper §4, Table 4)."""

from __future__ import annotations

from .base import CONTROLLER_NAMES, FUZZY, PASSIVE, SKYHOOK, ControllerBatch

__all__ = ["CONTROLLER_NAMES", "FUZZY", "PASSIVE", "SKYHOOK", "ControllerBatch"]
