"""Cycle → traction power → battery → capacity fade: the energy half of the study.

:func:`traction_power` is the backward-facing powertrain (Eq. 1 + single reduction + motor
map) per cycle interval; it is independent of the suspension and computed once per cycle.
:func:`simulate_drive` adds the auxiliary load (and, for the coupled study, the actuator
power), runs the RINT pack and evaluates the capacity fade, through
:func:`evride.coupling.couple` (the one battery-and-fade chain of every command).

Limits are never silently clipped: every interval where the motor torque envelope, the
battery discharge or charge power, or the motor speed limit acts is recorded in
``TractionTrace.limit_events`` with its time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..cycles import DriveCycle
from ..params import Parameters
from .battery import BatteryTrace
from .longitudinal import RoadLoad, road_load, wheel_to_motor
from .motor import RPM_PER_RAD_S, MotorModel

if TYPE_CHECKING:  # pandas is imported lazily (only to_dataframe needs it)
    import pandas as pd

__all__ = ["DriveResult", "LimitEvents", "TractionTrace", "simulate_drive", "traction_power"]

# A request counts as limited only if it exceeds the limit by more than round-off.
_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class LimitEvents:
    """Intervals in which one limit acted.

    Attributes
    ----------
    count : int
        Number of limited intervals.
    times_s : numpy.ndarray
        Mid times of those intervals (s).
    """

    count: int
    times_s: np.ndarray

    @classmethod
    def from_mask(cls, mask: np.ndarray, t_mid_s: np.ndarray) -> LimitEvents:
        """Events where ``mask`` is true."""
        return cls(int(np.count_nonzero(mask)), t_mid_s[mask])


@dataclass(frozen=True, eq=False)
class TractionTrace:
    """Powertrain quantities per cycle interval (arrays of shape (N−1,)).

    Attributes
    ----------
    dt_s, t_mid_s : numpy.ndarray
        Interval durations and mid times (s).
    speed_mean_m_per_s, acceleration_m_per_s2 : numpy.ndarray
        v̄ and a of each interval.
    wheel_force_N, wheel_power_W : numpy.ndarray
        Tractive force and power F·v̄ demanded by the cycle (Eq. 1), + driving, − braking.
    wheel_torque_Nm, wheel_speed_rad_per_s : numpy.ndarray
        Demanded wheel torque and wheel speed.
    motor_speed_rad_per_s : numpy.ndarray
        Shaft speed ω = ratio·v̄/r_w.
    motor_torque_request_Nm : numpy.ndarray
        Shaft torque that would follow the cycle exactly (η_T applied).
    motor_torque_max_Nm : numpy.ndarray
        Envelope min(T_peak, P_max/ω) at ω.
    motor_torque_Nm : numpy.ndarray
        Shaft torque actually applied (envelope, battery power limits, regen switch).
    motor_power_mech_W, motor_loss_W : numpy.ndarray
        T·ω and the motor + inverter loss (W).
    power_electric_W : numpy.ndarray
        DC power at the inverter, motor_power_mech_W + motor_loss_W (+ drawn, − returned).
    friction_brake_power_W : numpy.ndarray
        Braking power dissipated in the friction brakes (W, ≥ 0).
    traction_shortfall_W : numpy.ndarray
        Driving wheel power demanded but not delivered because of a limit (W, ≥ 0).
    limit_events : dict[str, LimitEvents]
        ``"torque"`` (driving torque above the envelope), ``"power"`` (inverter power above
        the battery's discharge limit), ``"speed"`` (shaft speed above the maximum),
        ``"regen_torque"`` and ``"regen_power"`` (regeneration limited by the envelope or the
        battery's charge limit; the friction brakes take the rest: not a violation).
    road_load : RoadLoad
        The Eq. 1 terms.
    """

    dt_s: np.ndarray
    t_mid_s: np.ndarray
    speed_mean_m_per_s: np.ndarray
    acceleration_m_per_s2: np.ndarray
    wheel_force_N: np.ndarray
    wheel_power_W: np.ndarray
    wheel_torque_Nm: np.ndarray
    wheel_speed_rad_per_s: np.ndarray
    motor_speed_rad_per_s: np.ndarray
    motor_torque_request_Nm: np.ndarray
    motor_torque_max_Nm: np.ndarray
    motor_torque_Nm: np.ndarray
    motor_power_mech_W: np.ndarray
    motor_loss_W: np.ndarray
    power_electric_W: np.ndarray
    friction_brake_power_W: np.ndarray
    traction_shortfall_W: np.ndarray
    limit_events: dict[str, LimitEvents]
    road_load: RoadLoad = field(repr=False)

    def energy_kWh(self, power_W: np.ndarray) -> float:
        """∫power dt of one of the per-interval series (kWh)."""
        return float(np.asarray(power_W) @ self.dt_s / 3.6e6)


def traction_power(cycle: DriveCycle, params: Parameters) -> TractionTrace:
    """Backward-facing powertrain over a drive cycle.

    Per interval: road load (Eq. 1) → wheel torque and speed → motor torque and speed
    through the single reduction (η_T divides when driving, multiplies when braking) →
    limits → motor map → DC power at the inverter.

    Driving torque is clipped to the envelope T_max(ω) and the inverter power to the
    battery's ``max_discharge_power_W`` (both flagged; the undelivered wheel power is
    ``traction_shortfall_W``). Regenerative torque is limited by the envelope and by the
    battery's ``max_charge_power_W``; the friction brakes take the rest. A standing vehicle
    (v̄ = 0) is held by the brakes with the motor off (no torque, no loss).

    Parameters
    ----------
    cycle : DriveCycle
        Speed trace.
    params : Parameters
        ``vehicle``, ``motor`` and the battery power limits are used.

    Returns
    -------
    TractionTrace
    """
    veh = params.vehicle
    bat = params.battery
    motor = MotorModel.from_params(params.motor)
    rl = road_load(cycle, veh)
    t_req, w = wheel_to_motor(rl.wheel_torque_Nm, rl.wheel_speed_rad_per_s, veh)
    t_req = np.where(rl.moving, t_req, 0.0)
    t_env = motor.max_torque_Nm(w)
    driving = t_req > 0.0
    braking = t_req < 0.0

    over_speed = w > motor.max_speed_rad_per_s * (1.0 + _TOL)
    over_torque = driving & (t_req > t_env * (1.0 + _TOL))
    torque = np.where(driving, np.minimum(t_req, t_env), 0.0)

    # Inverter power above the battery's discharge limit: reduce the torque until P_e fits.
    p_e = np.where(driving, motor.electric_power_W(w, torque), 0.0)
    over_power = driving & (p_e > bat.max_discharge_power_W)
    if over_power.any():
        torque[over_power] = motor.torque_for_electric_power(
            w[over_power], np.full(int(over_power.sum()), bat.max_discharge_power_W),
            np.zeros(int(over_power.sum())), torque[over_power])

    regen_torque_lim = np.zeros_like(driving)
    regen_power_lim = np.zeros_like(driving)
    if params.motor.regenerative_braking:
        regen_torque_lim = braking & (t_req < -t_env * (1.0 + _TOL))
        t_brake = np.maximum(t_req, -t_env)
        torque = np.where(braking, t_brake, torque)
        p_e = motor.electric_power_W(w, torque)
        regen_power_lim = braking & (p_e < -bat.max_charge_power_W)
        if regen_power_lim.any():
            n = int(regen_power_lim.sum())
            torque[regen_power_lim] = motor.torque_for_electric_power(
                w[regen_power_lim], np.full(n, -bat.max_charge_power_W),
                torque[regen_power_lim], np.zeros(n), keep="above")

    moving = rl.moving
    p_mech = torque * w
    loss = np.where(moving, motor.loss_W(w, torque), 0.0)
    p_elec = p_mech + loss

    # Wheel-side force actually delivered by the motor, and the remainder.
    ratio, eta_t, r_w = veh.gear_ratio, veh.driveline_efficiency, veh.wheel_radius_m
    f_motor = np.where(torque >= 0.0, torque * ratio * eta_t / r_w, torque * ratio / (eta_t * r_w))
    # Only a limited torque leaves a remainder; elsewhere it is exactly zero (not round-off).
    f_rest = np.where(torque == t_req, 0.0, rl.force_N - f_motor)
    friction = np.where(braking, -f_rest * rl.speed_mean_m_per_s, 0.0)
    shortfall = np.where(driving, f_rest * rl.speed_mean_m_per_s, 0.0)
    t_mid = rl.t_mid_s
    events = {
        "torque": LimitEvents.from_mask(over_torque, t_mid),
        "power": LimitEvents.from_mask(over_power, t_mid),
        "speed": LimitEvents.from_mask(over_speed, t_mid),
        "regen_torque": LimitEvents.from_mask(regen_torque_lim, t_mid),
        "regen_power": LimitEvents.from_mask(regen_power_lim, t_mid),
    }
    return TractionTrace(
        dt_s=rl.dt_s,
        t_mid_s=t_mid,
        speed_mean_m_per_s=rl.speed_mean_m_per_s,
        acceleration_m_per_s2=rl.acceleration_m_per_s2,
        wheel_force_N=rl.force_N,
        wheel_power_W=rl.power_W,
        wheel_torque_Nm=rl.wheel_torque_Nm,
        wheel_speed_rad_per_s=rl.wheel_speed_rad_per_s,
        motor_speed_rad_per_s=w,
        motor_torque_request_Nm=t_req,
        motor_torque_max_Nm=t_env,
        motor_torque_Nm=torque,
        motor_power_mech_W=p_mech,
        motor_loss_W=loss,
        power_electric_W=p_elec,
        friction_brake_power_W=np.maximum(friction, 0.0),
        traction_shortfall_W=np.maximum(shortfall, 0.0),
        limit_events=events,
        road_load=rl,
    )


#: metric keys of :attr:`DriveResult.metrics` (DESIGN §6 plus limit counts)
METRIC_KEYS = (
    "distance_km", "duration_s", "max_speed_kmh", "mean_speed_kmh", "idle_time_s", "n_stops",
    "battery_energy_out_kwh", "battery_energy_in_kwh", "net_battery_energy_kwh", "wh_per_km",
    "soc_init", "soc_end", "soc_min", "ah_throughput", "q_loss_pct",
    "wheel_energy_out_kwh", "wheel_energy_in_kwh", "friction_brake_energy_kwh",
    "motor_loss_energy_kwh", "limit_events_torque", "limit_events_power",
    "limit_events_speed", "limit_events_regen", "limit_events_battery",
)


@dataclass(frozen=True, eq=False)
class DriveResult:
    """Outcome of :func:`simulate_drive`.

    Attributes
    ----------
    cycle : DriveCycle
    params : Parameters
    traction : TractionTrace
        Powertrain per interval (independent of the candidates).
    battery : BatteryTrace
        Pack trace with a leading candidate axis P.
    q_loss_pct : numpy.ndarray, shape (P,)
        Capacity fade of this one cycle from a new battery (%): a relative stress index.
    """

    cycle: DriveCycle
    params: Parameters
    traction: TractionTrace
    battery: BatteryTrace
    q_loss_pct: np.ndarray

    @property
    def n_candidates(self) -> int:
        """Number of battery candidates P."""
        return self.battery.n_candidates

    def metrics_arrays(self) -> dict[str, np.ndarray]:
        """Metrics as arrays of shape (P,) (cycle quantities repeated per candidate)."""
        st = self.cycle.stats()
        bt = self.battery
        tr = self.traction
        n = bt.n_candidates
        dist = st.distance_km
        net = bt.net_energy_kWh
        ev = tr.limit_events
        out: dict[str, np.ndarray] = {
            "distance_km": np.full(n, dist),
            "duration_s": np.full(n, st.duration_s),
            "max_speed_kmh": np.full(n, st.max_speed_kmh),
            "mean_speed_kmh": np.full(n, st.mean_speed_kmh),
            "idle_time_s": np.full(n, st.idle_time_s),
            "n_stops": np.full(n, st.n_stops),
            "battery_energy_out_kwh": bt.energy_out_kWh,
            "battery_energy_in_kwh": bt.energy_in_kWh,
            "net_battery_energy_kwh": net,
            "wh_per_km": net * 1000.0 / dist if dist > 0 else np.full(n, math.nan),
            "soc_init": bt.soc_init,
            "soc_end": bt.soc_end,
            "soc_min": bt.soc_min,
            "ah_throughput": bt.ah_throughput,
            "q_loss_pct": self.q_loss_pct,
            "wheel_energy_out_kwh": np.full(n, tr.energy_kWh(np.maximum(tr.wheel_power_W, 0.0))),
            "wheel_energy_in_kwh": np.full(n, tr.energy_kWh(np.maximum(-tr.wheel_power_W, 0.0))),
            "friction_brake_energy_kwh": np.full(n, tr.energy_kWh(tr.friction_brake_power_W)),
            "motor_loss_energy_kwh": np.full(n, tr.energy_kWh(tr.motor_loss_W)),
            "limit_events_torque": np.full(n, ev["torque"].count),
            "limit_events_power": np.full(n, ev["power"].count),
            "limit_events_speed": np.full(n, ev["speed"].count),
            "limit_events_regen": np.full(n, ev["regen_torque"].count + ev["regen_power"].count),
            "limit_events_battery": bt.limited(),
        }
        return out

    @property
    def metrics(self) -> dict[str, Any]:
        """Metrics with the DESIGN §6 keys (and limit-event counts).

        Plain Python numbers for a single candidate (P = 1), (P,) arrays otherwise; keys in
        :data:`METRIC_KEYS`. ``wh_per_km`` is the net battery energy per distance; the
        ``limit_events_*`` values count limited intervals.
        """
        arrays = self.metrics_arrays()
        if self.n_candidates > 1:
            return arrays
        out: dict[str, Any] = {}
        for key, val in arrays.items():
            v = val[0]
            out[key] = int(v) if np.issubdtype(val.dtype, np.integer) else float(v)
        return out

    def to_dataframe(self, p: int = 0) -> pd.DataFrame:
        """Time series of candidate ``p``, one row per cycle interval.

        Columns: ``time_s`` (interval start), ``time_end_s``, ``speed_kmh`` (mean speed),
        ``acceleration_m_per_s2``, ``wheel_force_N``, ``wheel_power_W``, ``motor_speed_rpm``,
        ``motor_torque_Nm``, ``motor_loss_W``, ``power_electric_W``,
        ``friction_brake_power_W``, ``battery_power_W``, ``battery_current_A``,
        ``battery_voltage_V``, ``soc_start``, ``soc`` (at the interval end), ``battery_flags``.
        """
        import pandas as pd

        s = self.battery.series(p)
        tr = self.traction
        t = self.cycle.time_s
        return pd.DataFrame({
            "time_s": t[:-1],
            "time_end_s": t[1:],
            "speed_kmh": tr.speed_mean_m_per_s * 3.6,
            "acceleration_m_per_s2": tr.acceleration_m_per_s2,
            "wheel_force_N": tr.wheel_force_N,
            "wheel_power_W": tr.wheel_power_W,
            "motor_speed_rpm": tr.motor_speed_rad_per_s * RPM_PER_RAD_S,
            "motor_torque_Nm": tr.motor_torque_Nm,
            "motor_loss_W": tr.motor_loss_W,
            "power_electric_W": tr.power_electric_W,
            "friction_brake_power_W": tr.friction_brake_power_W,
            "battery_power_W": s["power_W"],
            "battery_current_A": s["current_A"],
            "battery_voltage_V": s["voltage_V"],
            "soc_start": s["soc"][:-1],
            "soc": s["soc"][1:],
            "battery_flags": s["flags"],
        })


def simulate_drive(cycle: DriveCycle, params: Parameters, *,
                   soc_init: float | np.ndarray | None = None,
                   extra_power_W: np.ndarray | None = None) -> DriveResult:
    """Drive a cycle: traction power → battery (+ aux, + extra load) → capacity fade.

    The battery and fade are :func:`evride.coupling.couple`, the one chain the coupled study
    uses too, so ``simulate_drive(cycle, params, extra_power_W=P_act)`` equals the coupled
    metrics of candidates with actuator electric power ``P_act`` bit for bit.

    Parameters
    ----------
    cycle : DriveCycle
        Speed trace.
    params : Parameters
        Full parameter set.
    soc_init : float or numpy.ndarray of shape (P,), optional
        Initial SOC; default ``params.battery.soc_init``.
    extra_power_W : numpy.ndarray, shape (N−1,) or (P, N−1), optional
        Further electrical load per interval added at the battery terminals (W, + drawn), e.g.
        the active-suspension actuators' mean electrical power per interval for P candidates.
        Non-finite entries count as 0 (the convention for a diverged candidate's actuator
        power, :func:`evride.coupling.battery_demand`).

    Returns
    -------
    DriveResult

    Raises
    ------
    ParameterError
        ``extra_power_W`` of a shape that does not fit the cycle, or an initial SOC outside
        the window.

    Examples
    --------
    >>> from evride import cycles
    >>> from evride.params import get_parameter_set
    >>> res = simulate_drive(cycles.load("nedc"), get_parameter_set("paper"))
    >>> 0.0 < res.metrics["soc_init"] - res.metrics["soc_end"] < 0.2
    True
    """
    from ..coupling import couple  # coupling imports this module: import at call time

    drive, _ = couple(traction_power(cycle, params), extra_power_W, params, cycle,
                      soc_init=soc_init)
    return drive
