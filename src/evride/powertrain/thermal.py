"""Lumped thermal model of the pack (docs/thermal.md): one temperature for all cells.

Per interval k of length Δt (the cycle step, 1 s), with the cell temperature T at the start
of the interval (explicit, as the SOC of the RINT pack)::

    Q_gen  = I²·R  (− I·T·dU/dT with ThermalParams.entropic_heat)      heat generated (W)
    Q_amb  = G·(T − T_amb)       G = h·A: key on (driving, charging) or key off (rest)
    Q_cool = clip(Q_gen − Q_amb + C·(T − T_set)/Δt, 0, Q_cool,max)      liquid loop
    C·(T_next − T) = Δt·(Q_gen − Q_amb − Q_cool)

so the loop removes exactly what would carry T above the set-point T_set within the interval,
up to its maximum power; its electric power Q_cool/COP is a load on the battery (added to the
interval's terminal power by :func:`evride.powertrain.simulate_battery`). The energy balance
∑Q_gen·Δt = C·(T_N − T_0) + ∑Q_amb·Δt + ∑Q_cool·Δt holds to round-off by construction.
Explicit Euler is stable and accurate here: G·Δt/C ≤ 6e-4 for the ADVISOR values.

C (J/K) and G (W/K) of the pack come from ADVISOR ``ESS_LI7_temp.m`` per 3-cell module
(:class:`~evride.params.ThermalParams`): C = n_modules·capacity_scale·m_module·c_p (ADVISOR's
mass scaling), G = n_modules·capacity_scale^a / R_th,module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import ParameterError
from ..params import BatteryParams, Parameters, ThermalParams

__all__ = ["PackThermal", "ThermalTrace", "cooling_heat", "pack_thermal", "simulate_thermal"]

KELVIN = 273.15


@dataclass(frozen=True)
class PackThermal:
    """Pack-level thermal constants derived from :class:`~evride.params.ThermalParams`.

    Attributes
    ----------
    heat_capacity_J_per_K : float
        C = m_pack·c_p.
    mass_kg : float
        Pack (cell) mass.
    conductance_on_W_per_K, conductance_off_W_per_K : float
        G = h·A to the ambient, vehicle on / off.
    entropic_V_per_K : float
        Pack dU/dT (n_series × cell value) if the entropic heat is on, else 0.
    cooling : bool
    setpoint_C, cooling_max_power_W, cooling_cop : float
    """

    heat_capacity_J_per_K: float
    mass_kg: float
    conductance_on_W_per_K: float
    conductance_off_W_per_K: float
    entropic_V_per_K: float
    cooling: bool
    setpoint_C: float
    cooling_max_power_W: float
    cooling_cop: float

    @property
    def time_constant_on_s(self) -> float:
        """C/G with the vehicle on (s)."""
        return self.heat_capacity_J_per_K / self.conductance_on_W_per_K

    @property
    def time_constant_off_s(self) -> float:
        """C/G with the vehicle off (s)."""
        return self.heat_capacity_J_per_K / self.conductance_off_W_per_K


def pack_thermal(params: Parameters | tuple[BatteryParams, ThermalParams]) -> PackThermal:
    """Pack heat capacity, conductances and cooling loop of a parameter set.

    Examples
    --------
    >>> from evride.params import get_parameter_set
    >>> th = pack_thermal(get_parameter_set("paper"))
    >>> round(th.mass_kg, 1), round(th.heat_capacity_J_per_K / 1e3, 1)
    (306.5, 243.6)
    """
    bp, tp = (params.battery, params.thermal) if isinstance(params, Parameters) else params
    n_mod = bp.n_series_cells / tp.cells_per_module
    mass = n_mod * bp.capacity_scale * tp.module_mass_kg
    area = n_mod * bp.capacity_scale ** tp.area_scale_exponent
    return PackThermal(
        heat_capacity_J_per_K=mass * tp.specific_heat_J_per_kgK,
        mass_kg=mass,
        conductance_on_W_per_K=area / tp.module_thermal_resistance_on_K_per_W,
        conductance_off_W_per_K=area / tp.module_thermal_resistance_off_K_per_W,
        entropic_V_per_K=(tp.entropic_coefficient_V_per_K * bp.n_series_cells
                          if tp.entropic_heat else 0.0),
        cooling=tp.cooling,
        setpoint_C=tp.cooling_setpoint_C,
        cooling_max_power_W=tp.cooling_max_power_W if tp.cooling else 0.0,
        cooling_cop=tp.cooling_cop,
    )


@njit(cache=True)
def cooling_heat(temp_c, q_gen, q_amb, heat_cap, dt, setpoint_c, q_max):  # pragma: no cover
    """Heat (W) the loop removes in an interval: what would lift T above the set-point."""
    if q_max <= 0.0:
        return 0.0
    q = q_gen - q_amb + heat_cap * (temp_c - setpoint_c) / dt
    if q <= 0.0:
        return 0.0
    return q if q < q_max else q_max


@njit(cache=True)
def _thermal_kernel(heat, dt, amb, cond, cool_on, temp0, heat_cap, setpoint_c,  # pragma: no cover
                    q_max, temp_out, qamb_out, qcool_out):
    n = heat.shape[0]
    t = temp0
    temp_out[0] = t
    for k in range(n):
        q_amb = cond[k] * (t - amb[k])
        q_cool = cooling_heat(t, heat[k], q_amb, heat_cap, dt[k], setpoint_c,
                              q_max if cool_on[k] else 0.0)
        t = t + dt[k] * (heat[k] - q_amb - q_cool) / heat_cap
        qamb_out[k] = q_amb
        qcool_out[k] = q_cool
        temp_out[k + 1] = t


@dataclass(frozen=True, eq=False)
class ThermalTrace:
    """Result of :func:`simulate_thermal` (arrays over N−1 intervals, temperature over N)."""

    temperature_C: np.ndarray
    heat_W: np.ndarray
    heat_to_ambient_W: np.ndarray
    heat_cooled_W: np.ndarray
    dt_s: np.ndarray
    heat_capacity_J_per_K: float


def simulate_thermal(heat_W: np.ndarray, dt_s: np.ndarray, params: Parameters, *,
                     temperature0_C: float | None = None,
                     ambient_C: float | np.ndarray | None = None,
                     key_on: bool | np.ndarray = True) -> ThermalTrace:
    """The thermal model alone, for a given heat input (W per interval).

    The battery couples it with the current in :func:`evride.powertrain.simulate_battery`
    (same step, same cooling rule); this form is for checks (steady state, energy balance)
    and for other heat sources.

    Parameters
    ----------
    heat_W : numpy.ndarray, shape (N−1,)
        Heat generated in the pack per interval.
    dt_s : numpy.ndarray, shape (N−1,)
        Interval durations (s).
    params : Parameters
        ``params.thermal`` and ``params.battery`` (pack size).
    temperature0_C : float, optional
        Initial temperature; default the ambient (or ``initial_temperature_C``).
    ambient_C : float or numpy.ndarray (N−1,), optional
        Ambient; default ``params.thermal.ambient_C``.
    key_on : bool or numpy.ndarray of bool (N−1,)
        Vehicle on (conductance on, cooling loop running) or off.
    """
    q = np.ascontiguousarray(heat_W, dtype=float)
    dt = np.ascontiguousarray(dt_s, dtype=float)
    if q.ndim != 1 or dt.shape != q.shape:
        raise ParameterError(f"simulate_thermal: heat_W of shape {q.shape} and dt_s of shape "
                             f"{dt.shape} must be equal 1-D arrays")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dt)) and np.all(dt > 0)):
        raise ParameterError("simulate_thermal: heat_W must be finite and dt_s finite and > 0")
    tp = params.thermal
    th = pack_thermal(params)
    amb = np.ascontiguousarray(np.broadcast_to(
        tp.ambient_C if ambient_C is None else ambient_C, q.shape), dtype=float)
    on = np.ascontiguousarray(np.broadcast_to(key_on, q.shape), dtype=np.bool_)
    cond = np.where(on, th.conductance_on_W_per_K, th.conductance_off_W_per_K)
    if temperature0_C is None:
        temperature0_C = tp.ambient_C if tp.start_at_ambient else tp.initial_temperature_C
    temp = np.empty(q.size + 1)
    qa = np.empty_like(q)
    qc = np.empty_like(q)
    _thermal_kernel(q, dt, amb, cond, on, float(temperature0_C), th.heat_capacity_J_per_K,
                    th.setpoint_C, th.cooling_max_power_W, temp, qa, qc)
    return ThermalTrace(temperature_C=temp, heat_W=q, heat_to_ambient_W=qa, heat_cooled_W=qc,
                        dt_s=dt, heat_capacity_J_per_K=th.heat_capacity_J_per_K)
