"""Traction power limits and the drive chain (cycle → traction → battery → fade)."""

from __future__ import annotations

import numpy as np
import pytest

from evride import cycles
from evride.errors import ParameterError
from evride.params import get_parameter_set
from evride.powertrain import METRIC_KEYS, capacity_fade, simulate_drive, traction_power

P = get_parameter_set("paper")


@pytest.fixture(scope="module")
def wltc():
    return cycles.load("wltc3b")


def test_no_limits_on_paper_vehicle(wltc):
    tr = traction_power(wltc, P)
    assert all(ev.count == 0 for ev in tr.limit_events.values())
    assert np.all(tr.motor_torque_Nm == tr.motor_torque_request_Nm)
    assert np.all(tr.friction_brake_power_W == 0.0)
    # WLTC 3b at 131.3 km/h: 8709 rpm < 10000 rpm
    assert tr.motor_speed_rad_per_s.max() * 60 / (2 * np.pi) == pytest.approx(
        131.3 / 3.6 / 0.3 * 7.5 * 60 / (2 * np.pi), rel=0.01)


def test_discharge_power_limit_flagged_and_held(wltc):
    p = P.replace(battery={"max_discharge_power_W": 20_000.0})
    tr = traction_power(wltc, p)
    ev = tr.limit_events["power"]
    assert ev.count > 0
    assert tr.power_electric_W.max() <= 20_000.0
    hit = np.isin(tr.t_mid_s, ev.times_s)
    assert tr.power_electric_W[hit] == pytest.approx(20_000.0, rel=1e-9)
    assert np.all(tr.traction_shortfall_W[hit] > 0)
    assert np.all(tr.traction_shortfall_W[~hit] == 0)


def test_torque_limit_flagged(wltc):
    p = P.replace(motor={"max_torque_Nm": 60.0})
    tr = traction_power(wltc, p)
    ev = tr.limit_events["torque"]
    assert ev.count > 0
    assert tr.motor_torque_Nm.max() <= 60.0 + 1e-12
    # regen is limited by the same envelope; the friction brakes take the rest
    assert tr.limit_events["regen_torque"].count > 0
    assert tr.motor_torque_Nm.min() >= -60.0 - 1e-12
    assert tr.friction_brake_power_W.max() > 0


def test_speed_limit_flagged(wltc):
    p = P.replace(motor={"max_speed_rpm": 8000.0})
    ev = traction_power(wltc, p).limit_events["speed"]
    # v > 8000 rpm ↔ v̄ > 8000·2π/60·0.3/7.5 m/s = 120.6 km/h
    v_lim = 8000 * 2 * np.pi / 60 * 0.3 / 7.5
    vbar = 0.5 * (wltc.speed_m_per_s[1:] + wltc.speed_m_per_s[:-1])
    assert ev.count == int(np.sum(vbar > v_lim * (1 + 1e-9))) > 0


def test_charge_power_limit_sends_rest_to_friction(wltc):
    p = P.replace(battery={"max_charge_power_W": 5_000.0})
    tr = traction_power(wltc, p)
    assert tr.limit_events["regen_power"].count > 0
    assert tr.power_electric_W.min() >= -5_000.0
    assert tr.friction_brake_power_W.max() > 0


def test_regen_off_means_all_friction(wltc):
    p = P.replace(motor={"regenerative_braking": False})
    tr = traction_power(wltc, p)
    braking = tr.wheel_power_W < 0
    assert tr.friction_brake_power_W[braking] == pytest.approx(-tr.wheel_power_W[braking])
    assert np.all(tr.motor_torque_Nm[braking] == 0.0)
    # spinning at zero torque still costs the PMSM its iron and standby loss
    assert np.all(tr.power_electric_W[braking] > 0)


def test_standing_vehicle_has_motor_off():
    tr = traction_power(cycles.load("udds"), P)
    standing = tr.speed_mean_m_per_s == 0
    assert standing.sum() == 241
    assert np.all(tr.power_electric_W[standing] == 0.0)


def test_simulate_drive_metrics(wltc):
    res = simulate_drive(wltc, P)
    m = res.metrics
    assert set(METRIC_KEYS) == set(m)
    assert isinstance(m["soc_end"], float) and isinstance(m["limit_events_torque"], int)
    assert m["net_battery_energy_kwh"] == pytest.approx(
        m["battery_energy_out_kwh"] - m["battery_energy_in_kwh"], rel=1e-12)
    assert m["wh_per_km"] == pytest.approx(m["net_battery_energy_kwh"] * 1000 / 23.2663, rel=1e-4)
    # SOC drop ≈ net energy / (50 Ah · ~430 V): 2.65 kWh/21.5 kWh ≈ 0.12 (±0.01)
    assert m["soc_init"] - m["soc_end"] == pytest.approx(m["net_battery_energy_kwh"] / 21.5,
                                                         abs=0.01)
    q = float(capacity_fade(m["ah_throughput"], m["soc_min"], P))
    assert m["q_loss_pct"] == pytest.approx(q, rel=1e-12)
    df = res.to_dataframe()
    assert len(df) == len(wltc) - 1
    assert float((df["battery_power_W"] * (df["time_end_s"] - df["time_s"])).sum() / 3.6e6) == \
        pytest.approx(m["net_battery_energy_kwh"], rel=1e-12)


def test_extra_power_batch(wltc):
    cyc = wltc.head(300)
    n = len(cyc) - 1
    extra = np.stack([np.zeros(n), np.full(n, 500.0), np.full(n, -200.0)])
    res = simulate_drive(cyc, P, extra_power_W=extra)
    base = simulate_drive(cyc, P)
    m = res.metrics
    assert m["soc_end"].shape == (3,)
    assert m["soc_end"][0] == base.metrics["soc_end"]
    # + 500 W for 300 s = 0.0417 kWh more net energy (no limit is hit)
    assert m["net_battery_energy_kwh"][1] - m["net_battery_energy_kwh"][0] == pytest.approx(
        500 * 300 / 3.6e6, rel=1e-9)
    assert m["soc_end"][1] < m["soc_end"][0] < m["soc_end"][2]
    assert res.to_dataframe(p=1)["battery_power_W"].iloc[0] == pytest.approx(500.0)
    with pytest.raises(ParameterError, match="extra_power_W"):
        simulate_drive(cyc, P, extra_power_W=np.zeros(n + 1))
