"""Traction motor + inverter: torque envelope and loss map in both quadrants (paper §2.2).

Three efficiency maps are available (``MotorParams.efficiency_map``):

``"pmsm_lossmodel"`` (default)
    The constructed 280 N·m / 10000 rpm PMSM map of docs/model_facts.md §5.3
    (``pmsm_280Nm_10krpm_lossmodel_map.csv``). The *loss* in W is interpolated bilinearly in
    (speed, torque): unlike the efficiency it is smooth and defined at zero torque and zero
    speed, where the efficiency is 0/0.
``"advisor_ac75"``
    ADVISOR ``MC_AC75`` efficiency table (docs/model_facts.md §5.2), interpolated bilinearly in
    (speed, torque); loss = P_mech·(1/η − 1) motoring and |P_mech|·(1 − η) generating.
``"constant"``
    One efficiency η in both quadrants (for bookkeeping checks).

Each table is scaled ADVISOR-style (``mc_trq_scale``, ``mc_spd_scale``) to the motor's
``max_torque_Nm`` and ``max_speed_rpm``: the torque and speed axes are stretched and the loss
scales with the product of the two factors, so the efficiency map keeps its shape. With the
paper's 280 N·m / 10000 rpm the PMSM table is used as is and AC75 is scaled by 280/271.14.

Electrical power at the inverter is P_e = P_mech + loss in both quadrants, with P_mech = T·ω
negative when generating, so |P_e| = |P_mech| − loss when regenerating. At very small
regenerative torque the loss can exceed |P_mech|: P_e is then a (small) net draw. That is
physical (a spinning PMSM has iron and standby losses whatever the torque) and is reported
as is; switching to the friction brakes would not help since the spinning loss stays.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from .._reference import read_reference_csv
from ..params import MotorParams

__all__ = ["RPM_PER_RAD_S", "MotorModel"]

#: conversion factor rad/s → rpm
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)

_PMSM_FILE = "pmsm_280Nm_10krpm_lossmodel_map.csv"
_AC75_FILE = "advisor_MC_AC75_effmap.csv"


@functools.cache
def _pmsm_table() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(speed_rpm (S,), torque_Nm (T,), loss_W (S, T)) of the PMSM loss-model map."""
    header, rows = read_reference_csv(_PMSM_FILE)
    i_s, i_t, i_l = header.index("speed_rpm"), header.index("torque_Nm"), header.index("loss_W")
    data = np.array([[float(r[i_s]), float(r[i_t]), float(r[i_l])] for r in rows])
    speeds = np.unique(data[:, 0])
    torques = np.unique(data[:, 1])
    loss = np.full((speeds.size, torques.size), np.nan)
    loss[np.searchsorted(speeds, data[:, 0]), np.searchsorted(torques, data[:, 1])] = data[:, 2]
    if np.isnan(loss).any():  # pragma: no cover - guards a corrupted package file
        raise ValueError(f"{_PMSM_FILE}: the (speed, torque) grid is incomplete")
    return speeds, torques, loss


@functools.cache
def _ac75_table() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(speed_rpm (S,), torque_Nm (T,), efficiency (S, T)) of ADVISOR MC_AC75."""
    header, rows = read_reference_csv(_AC75_FILE)
    torques = np.array([float(h[2:]) for h in header[1:]])  # columns "T_-271.14" ...
    speeds = np.array([float(r[0]) for r in rows])
    eff = np.array([[float(c) for c in r[1:]] for r in rows])
    return speeds, torques, eff


@dataclass(frozen=True, eq=False)
class MotorModel:
    """Envelope and loss map of the motor + inverter.

    Build it with :meth:`from_params`. All methods are vectorised over numpy arrays of
    speed ω (rad/s, ≥ 0) and torque T (N·m, positive = motoring, negative = generating).

    Attributes
    ----------
    params : MotorParams
        The motor parameters the model was built from.
    """

    params: MotorParams
    _interp: RegularGridInterpolator | None
    _speed_scale: float
    _torque_scale: float
    _table_speed_max_rpm: float
    _table_torque_max_Nm: float

    @classmethod
    def from_params(cls, params: MotorParams) -> MotorModel:
        """Build the envelope and the selected efficiency map."""
        kind = params.efficiency_map
        if kind == "constant":
            return cls(params, None, 1.0, 1.0, math.inf, math.inf)
        if kind == "pmsm_lossmodel":
            speeds, torques, values = _pmsm_table()
        else:  # "advisor_ac75"; MotorParams has already validated the name
            speeds, torques, values = _ac75_table()
        s_max, t_max = float(speeds.max()), float(torques.max())
        interp = RegularGridInterpolator((speeds, torques), values, method="linear")
        return cls(params, interp, params.max_speed_rpm / s_max, params.max_torque_Nm / t_max,
                   s_max, t_max)

    @property
    def max_speed_rad_per_s(self) -> float:
        """Maximum shaft speed (rad/s)."""
        return self.params.max_speed_rpm / RPM_PER_RAD_S

    def max_torque_Nm(self, speed_rad_per_s: np.ndarray | float) -> np.ndarray:
        """Envelope T_max(ω) = min(T_peak, P_max/ω) (N·m), the same in both quadrants."""
        w = np.abs(np.asarray(speed_rad_per_s, dtype=float))
        with np.errstate(divide="ignore"):
            t_power = np.where(w > 0.0, self.params.max_power_W / np.maximum(w, 1e-300), np.inf)
        return np.minimum(self.params.max_torque_Nm, t_power)

    def _table_coords(self, w: np.ndarray, t: np.ndarray) -> np.ndarray:
        # Map to the unscaled table axes; outside the table (over-speed, over-torque) the
        # value at the edge is used: those points are flagged as limit events by the caller.
        rpm = np.clip(w * RPM_PER_RAD_S / self._speed_scale, 0.0, self._table_speed_max_rpm)
        tq = np.clip(t / self._torque_scale, -self._table_torque_max_Nm, self._table_torque_max_Nm)
        return np.stack([rpm, tq], axis=-1)

    def loss_W(self, speed_rad_per_s: np.ndarray | float,
               torque_Nm: np.ndarray | float) -> np.ndarray:
        """Motor + inverter loss (W, ≥ 0) at the operating points.

        Parameters
        ----------
        speed_rad_per_s : array_like
            Shaft speed ω ≥ 0 (rad/s).
        torque_Nm : array_like
            Shaft torque (N·m), positive = motoring, negative = generating.

        Returns
        -------
        numpy.ndarray
            Loss, broadcast shape of the inputs.
        """
        w, t = np.broadcast_arrays(np.asarray(speed_rad_per_s, dtype=float),
                                   np.asarray(torque_Nm, dtype=float))
        p_mech = t * w
        kind = self.params.efficiency_map
        if kind == "constant":
            eta = self.params.constant_efficiency
            return np.where(p_mech >= 0.0, p_mech * (1.0 / eta - 1.0), -p_mech * (1.0 - eta))
        interp = self._interp  # set for every map kind but "constant"
        values = interp(self._table_coords(w, t)) if (interp is not None and w.size) else np.zeros(
            w.shape)
        if kind == "pmsm_lossmodel":
            return values * (self._speed_scale * self._torque_scale)
        return np.where(p_mech >= 0.0, p_mech * (1.0 / values - 1.0), -p_mech * (1.0 - values))

    def electric_power_W(self, speed_rad_per_s: np.ndarray | float,
                         torque_Nm: np.ndarray | float) -> np.ndarray:
        """DC power at the inverter P_e = T·ω + loss (W; negative = returned to the battery)."""
        w = np.asarray(speed_rad_per_s, dtype=float)
        t = np.asarray(torque_Nm, dtype=float)
        return t * w + self.loss_W(w, t)

    def efficiency(self, speed_rad_per_s: np.ndarray | float,
                   torque_Nm: np.ndarray | float) -> np.ndarray:
        """Efficiency in the quadrant of the operating point (NaN where T·ω = 0).

        Motoring T·ω/(T·ω + loss); generating (|T·ω| − loss)/|T·ω| (negative where the loss
        exceeds the recovered power).
        """
        w = np.asarray(speed_rad_per_s, dtype=float)
        t = np.asarray(torque_Nm, dtype=float)
        p = t * w
        loss = self.loss_W(w, t)
        with np.errstate(divide="ignore", invalid="ignore"):
            eff = np.where(p > 0, p / (p + loss), (np.abs(p) - loss) / np.abs(p))
        return np.where(p == 0.0, np.nan, eff)

    def torque_for_electric_power(self, speed_rad_per_s: np.ndarray, target_W: np.ndarray,
                                  torque_lo_Nm: np.ndarray, torque_hi_Nm: np.ndarray,
                                  keep: str = "below", iterations: int = 60) -> np.ndarray:
        """Torque in [lo, hi] at which P_e(ω, T) equals ``target_W`` (bisection).

        The caller chooses the bracket so that P_e(lo) ≤ target < P_e(hi); P_e then crosses
        the target once in the bracket (it is monotonic, or for the PMSM loss model convex, in
        T), and 60 halvings of a ≤ 560 N·m bracket reach round-off.

        Parameters
        ----------
        speed_rad_per_s, target_W, torque_lo_Nm, torque_hi_Nm : numpy.ndarray
            Speed, target electrical power and the bracket, element-wise.
        keep : {"below", "above"}
            Return the bracket end with P_e ≤ target (``"below"``: a discharge limit must
            not be exceeded) or P_e > target (``"above"``: a charge limit, target < 0).
        iterations : int
            Number of halvings.
        """
        w = np.asarray(speed_rad_per_s, dtype=float)
        lo = np.array(torque_lo_Nm, dtype=float, copy=True)
        hi = np.array(torque_hi_Nm, dtype=float, copy=True)
        target = np.asarray(target_W, dtype=float)
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            above = self.electric_power_W(w, mid) > target
            hi = np.where(above, mid, hi)
            lo = np.where(above, lo, mid)
        # return the end on the allowed side of the limit, never across it
        return hi if keep == "above" else lo
