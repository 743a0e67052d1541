"""Powertrain shortfall is explicit (issue 14): trace miss, SOC floor, closed energy books."""

from __future__ import annotations

import numpy as np
import pytest

from evride import cycles
from evride.cli import main
from evride.params import get_parameter_set
from evride.powertrain import simulate_drive, traction_power
from evride.powertrain.drive import TRACE_MISS_KMH
from evride.powertrain.longitudinal import road_load_intervals

P = get_parameter_set("paper")
SMALL_MOTOR = P.replace(motor={"max_torque_Nm": 60.0})
WEAK_BATTERY = P.replace(battery={"max_discharge_power_W": 20_000.0})
CYCLES = ("udds", "nedc", "wltc3b")

# Energy books close to round-off: a few 1e-16 kWh measured; this leaves room for summation order.
BALANCE_TOL_KWH = 1e-9


@pytest.fixture(scope="module")
def udds():
    return cycles.load("udds")


@pytest.mark.parametrize("name", CYCLES)
def test_paper_vehicle_follows_every_cycle_exactly(name):
    cyc = cycles.load(name)
    tr = traction_power(cyc, P)
    assert np.array_equal(tr.speed_achieved_m_per_s, cyc.speed_m_per_s)
    assert np.all(tr.trace_miss_m_per_s == 0.0)
    # the vectorised values stand: the mean speed is the cycle's, bit for bit
    assert np.array_equal(tr.speed_mean_m_per_s, tr.road_load.speed_mean_m_per_s)
    m = simulate_drive(cyc, P).metrics
    assert m["trace_miss_max_kmh"] == 0.0 and m["trace_miss_time_s"] == 0.0
    assert m["soc_floor_hit"] == 0 and m["battery_undelivered_energy_kwh"] == 0.0


def test_undersized_motor_misses_the_trace(udds):
    tr = traction_power(udds, SMALL_MOTOR)
    v = udds.speed_m_per_s
    miss = tr.trace_miss_m_per_s
    assert tr.limit_events["torque"].count > 0
    # measured: 11.16 km/h max, 85 s more than 2 km/h off
    assert 5.0 < tr.trace_miss_max_kmh < 20.0
    assert 30.0 < tr.trace_miss_time_s < 200.0
    assert tr.trace_miss_time_s == float(np.sum(tr.dt_s[np.abs(miss[1:]) * 3.6 > TRACE_MISS_KMH]))
    # the vehicle falls behind, never ahead, never backwards; it rejoins the cycle at a stop
    assert np.all(miss <= 0.0) and np.all(tr.speed_achieved_m_per_s >= 0.0)
    assert miss[-1] == 0.0
    assert np.all(miss[np.flatnonzero(v == 0.0)] == 0.0)
    # the motor never exceeds its envelope
    assert tr.motor_torque_Nm.max() <= 60.0 + 1e-12
    m = simulate_drive(udds, SMALL_MOTOR).metrics
    assert m["trace_miss_max_kmh"] == pytest.approx(tr.trace_miss_max_kmh, rel=0, abs=0)


def test_achieved_acceleration_is_what_the_capped_torque_allows(udds):
    """In a missed interval, Eq. 1 at the achieved (v̄, a) equals the delivered force."""
    tr = traction_power(udds, SMALL_MOTOR)
    hit = np.isin(tr.t_mid_s, tr.limit_events["torque"].times_s)
    va = tr.speed_achieved_m_per_s
    rl = road_load_intervals(va[:-1], va[1:], tr.dt_s, SMALL_MOTOR.vehicle)
    veh = SMALL_MOTOR.vehicle
    f_del = tr.motor_torque_Nm * veh.gear_ratio * veh.driveline_efficiency / veh.wheel_radius_m
    # residual of the bracketing search: < 1e-3 N of a ~1.5 kN force
    assert np.max(np.abs(rl.force_N[hit] - f_del[hit])) < 1e-3
    assert np.allclose(tr.motor_torque_Nm[hit], tr.motor_torque_max_Nm[hit], rtol=1e-12)
    assert np.all(tr.motor_torque_request_Nm[hit] > tr.motor_torque_Nm[hit])
    assert np.all(tr.traction_shortfall_W[hit] > 0.0)
    assert np.all(tr.traction_shortfall_W[~hit] == 0.0)
    # the achieved speeds are the re-integrated ones
    assert np.allclose(tr.speed_mean_m_per_s, rl.speed_mean_m_per_s, rtol=0, atol=1e-12)


def test_battery_power_limit_misses_the_trace(udds):
    tr = traction_power(udds, WEAK_BATTERY)
    hit = np.isin(tr.t_mid_s, tr.limit_events["power"].times_s)
    assert hit.any() and tr.trace_miss_max_kmh > 1.0
    assert tr.power_electric_W[hit] == pytest.approx(20_000.0, rel=1e-9)
    assert tr.power_electric_W.max() <= 20_000.0


def _books(res) -> tuple[float, float, float]:
    """(wheel + driveline + motor losses + friction + aux) − terminal; chemical − I²R − terminal."""
    tr, bt = res.traction, res.battery
    aux = res.params.vehicle.aux_power_W
    lhs = tr.energy_kWh(tr.wheel_power_W + tr.driveline_loss_W + tr.motor_loss_W
                        + tr.friction_brake_power_W + aux)
    terminal = float(res.battery.net_energy_kWh[0])
    chem = float((bt.voc_V[0] * bt.current_A[0] * bt.dt_s).sum() / 3.6e6)
    joule = float((bt.current_A[0] ** 2 * bt.resistance_ohm[0] * bt.dt_s).sum() / 3.6e6)
    return lhs - terminal, chem - joule - terminal, joule


@pytest.mark.parametrize("name", CYCLES)
@pytest.mark.parametrize("label", ["paper", "small_motor", "weak_battery"])
def test_energy_books_close(name, label):
    """wheel + driveline + motor losses + friction brakes + aux = terminal = chemical − I²R."""
    params = {"paper": P, "small_motor": SMALL_MOTOR, "weak_battery": WEAK_BATTERY}[label]
    res = simulate_drive(cycles.load(name), params)
    m = res.metrics
    assert m["battery_undelivered_energy_kwh"] == 0.0  # the pack delivers what is asked
    r_traction, r_battery, joule = _books(res)
    assert abs(r_traction) <= BALANCE_TOL_KWH
    assert abs(r_battery) <= BALANCE_TOL_KWH
    assert joule > 0.0
    if label != "paper" and name != "nedc":
        assert m["trace_miss_max_kmh"] > 1.0  # the balance also holds where the trace is missed
    # the metric keys carry the same books
    wheel_net = m["wheel_energy_out_kwh"] - m["wheel_energy_in_kwh"]
    total = (wheel_net + m["driveline_loss_energy_kwh"] + m["motor_loss_energy_kwh"]
             + m["friction_brake_energy_kwh"] + params.vehicle.aux_power_W
             * m["duration_s"] / 3.6e6)
    assert total == pytest.approx(m["net_battery_energy_kwh"], abs=1e-9)


def test_soc_floor_is_clamped_and_flagged():
    params = P.replace(battery={"soc_min": 0.2, "soc_init": 0.25})
    res = simulate_drive(cycles.load("wltc3b"), params)
    m = res.metrics
    assert m["soc_floor_hit"] > 0
    assert m["soc_min"] >= 0.2 - 1e-12 and res.battery.soc.min() >= 0.2 - 1e-12
    assert m["battery_undelivered_energy_kwh"] > 0.0
    # the books close once the undelivered energy is counted
    r_traction, r_battery, _ = _books(res)
    assert r_traction == pytest.approx(m["battery_undelivered_energy_kwh"], abs=1e-9)
    assert abs(r_battery) <= BALANCE_TOL_KWH


def test_batch_candidates_share_the_trace_miss(udds):
    cyc = udds.head(300)
    n = len(cyc) - 1
    res = simulate_drive(cyc, SMALL_MOTOR, extra_power_W=np.stack([np.zeros(n), np.full(n, 300.0)]))
    single = simulate_drive(cyc, SMALL_MOTOR).metrics
    m = res.metrics
    assert m["trace_miss_max_kmh"][0] == m["trace_miss_max_kmh"][1] == single["trace_miss_max_kmh"]
    assert single["trace_miss_max_kmh"] > 0.0


def test_timeseries_columns(udds):
    df = simulate_drive(udds, SMALL_MOTOR).to_dataframe()
    assert {"cycle_speed_kmh", "achieved_speed_end_kmh", "trace_miss_kmh"} <= set(df)
    assert df["trace_miss_kmh"].min() * -1 == pytest.approx(
        simulate_drive(udds, SMALL_MOTOR).metrics["trace_miss_max_kmh"])


def _cli(tmp_path, capsys, toml: str, *extra: str) -> tuple[str, str]:
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml)
    capsys.readouterr()
    assert main(["drive", "--cycle", "udds", "--config", str(cfg), "--json", *extra]) == 0
    cap = capsys.readouterr()
    return cap.out, cap.err


def test_cli_warns_once_on_a_trace_miss(tmp_path, capsys):
    out, err = _cli(tmp_path, capsys, "[motor]\nmax_torque_Nm = 60.0\n")
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("evride drive: warning: cycle udds: the vehicle cannot follow the "
                               "speed trace: achieved speed up to 11.")
    assert "motor torque limit in 128 intervals" in lines[0]
    import json
    assert json.loads(out)["results"][0]["metrics"]["trace_miss_max_kmh"] > 10.0


def test_cli_is_silent_when_the_cycle_is_followed(tmp_path, capsys):
    _, err = _cli(tmp_path, capsys, "[vehicle]\naux_power_W = 300.0\n")
    assert err == ""


def test_cli_warns_on_the_soc_floor(tmp_path, capsys):
    _, err = _cli(tmp_path, capsys, "[battery]\nsoc_min = 0.2\nsoc_init = 0.22\n")
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert "the battery could not deliver the demand: SOC held at the floor soc_min=0.2" in lines[0]
