"""Lumped pack thermal model: steady state, energy balance, cooling loop, bit-identity off."""

from __future__ import annotations

import numpy as np
import pytest

from evride import cycles
from evride.coupling import battery_demand, couple
from evride.errors import ParameterError
from evride.params import ThermalParams, get_parameter_set
from evride.powertrain import simulate_battery, traction_power
from evride.powertrain.aging import (
    accumulate_fade,
    arrhenius_temperature_K,
    capacity_fade,
    equivalent_throughput,
)
from evride.powertrain.battery import pack_run
from evride.powertrain.thermal import pack_thermal, simulate_thermal

PAPER = get_parameter_set("paper")
ON = PAPER.replace(thermal={"enabled": True})


def test_paper_set_has_thermal_off_and_advisor_constants():
    assert PAPER.thermal.enabled is False
    th = pack_thermal(PAPER)
    # ADVISOR ess_module_mass 0.37824*3 kg × 38 modules × capacity_scale 7.107; cp 795 J/kgK
    assert th.mass_kg == pytest.approx(114 / 3 * 0.37824 * 3 * 50 / 7.035, rel=1e-12)
    assert th.heat_capacity_J_per_K == pytest.approx(th.mass_kg * 795.0, rel=1e-12)
    assert th.conductance_on_W_per_K > th.conductance_off_W_per_K > 0


def test_steady_state_constant_heat_equals_q_over_hA():
    th = pack_thermal(ON.replace(thermal={"cooling": False}))
    q = 150.0
    n = int(30 * th.time_constant_on_s)
    tr = simulate_thermal(np.full(n, q), np.ones(n), ON.replace(thermal={"cooling": False}),
                          ambient_C=20.0, temperature0_C=20.0)
    assert tr.temperature_C[-1] - 20.0 == pytest.approx(q / th.conductance_on_W_per_K, rel=1e-9)
    # the discrete transient is the exact geometric approach of explicit Euler
    g, c = th.conductance_on_W_per_K, th.heat_capacity_J_per_K
    k = 1000
    assert tr.temperature_C[k] - 20.0 == pytest.approx(q / g * (1 - (1 - g / c) ** k), rel=1e-9)


def test_steady_state_battery_square_wave_current_equals_i2r_over_hA():
    # ±P each second: SOC stays put, I²R is steady; the pack's rise must be mean(I²R)/(h·A)
    p = ON.replace(thermal={"cooling": False, "ambient_C": 25.0})
    th = pack_thermal(p)
    n = int(25 * th.time_constant_on_s) // 2 * 2
    pw = np.tile([20e3, -20e3], n // 2)
    bt = simulate_battery(pw, np.ones(n), p, soc_init=0.6)
    i2r = (bt.current_A[0] ** 2 * bt.resistance_ohm[0])[-2000:].mean()
    rise = bt.temperature_C[0, -2000:].mean() - 25.0
    assert rise == pytest.approx(i2r / th.conductance_on_W_per_K, rel=2e-3)
    np.testing.assert_allclose(bt.heat_W[0], bt.current_A[0] ** 2 * bt.resistance_ohm[0],
                               rtol=1e-12)


@pytest.mark.parametrize("ambient", [-10.0, 25.0, 40.0])
def test_energy_balance_closes(ambient):
    cyc = cycles.load("wltc3b")
    p = ON.replace(thermal={"ambient_C": ambient, "entropic_heat": True})
    drive, m = couple(traction_power(cyc, p), None, p, cyc)
    bt = drive.battery
    dt = bt.dt_s
    gen = (bt.heat_W[0] * dt).sum()
    stored = bt.heat_capacity_J_per_K * (bt.temperature_C[0, -1] - bt.temperature_C[0, 0])
    rejected = (bt.heat_to_ambient_W[0] * dt).sum()
    cooled = (bt.heat_cooled_W[0] * dt).sum()
    # tolerance: round-off of 1800 explicit steps, relative to the largest of the terms
    scale = max(abs(gen), abs(stored), abs(rejected), abs(cooled))
    assert abs(gen - (stored + rejected + cooled)) <= 1e-9 * scale
    assert m["heat_generated_kwh"][0] == pytest.approx(gen / 3.6e6, rel=1e-12)
    if ambient == 40.0:
        assert cooled > 0 and m["cooling_electric_energy_kwh"][0] > 0


def test_cooling_loop_holds_setpoint_within_power_limit():
    cyc = cycles.load("wltc3b")
    p = ON.replace(thermal={"ambient_C": 45.0})
    dem = battery_demand(traction_power(cyc, p), None, p)[0]
    n = 4
    bt = simulate_battery(np.tile(dem, n), np.ones(dem.size * n), p)
    t = bt.temperature_C[0]
    q = bt.heat_cooled_W[0]
    sp = p.thermal.cooling_setpoint_C
    reached = np.argmax(t <= sp + 1e-9)
    assert reached > 0
    assert np.all(q <= p.thermal.cooling_max_power_W + 1e-9)
    unsat = q[reached:] < p.thermal.cooling_max_power_W
    assert np.all(np.abs(t[reached + 1:][unsat] - sp) < 1e-3)
    # the electric power is cooling / COP and the pack supplies it
    np.testing.assert_allclose(bt.cooling_power_W[0], q / p.thermal.cooling_cop, rtol=1e-12)
    # a loop too weak for the heat cannot hold it: at its limit, T above the set-point
    weak = p.replace(thermal={"cooling_max_power_W": 50.0})
    bw = simulate_battery(np.tile(dem, n), np.ones(dem.size * n), weak)
    assert bw.temperature_C[0, -1] > sp + 1.0
    assert np.all(bw.heat_cooled_W[0] <= 50.0 + 1e-12)


def test_thermal_off_is_the_old_kernel_and_isothermal_kernel_matches_it_bit_for_bit():
    cyc = cycles.load("udds")
    dem = battery_demand(traction_power(cyc, PAPER), None, PAPER)[0]
    dt = np.ones(dem.size)
    a = simulate_battery(dem, dt, PAPER)
    b = simulate_battery(dem, dt, PAPER.battery)
    assert a.temperature_C is None
    np.testing.assert_array_equal(a.current_A, b.current_A)
    out = pack_run(dem[None, :], dt, PAPER, np.array([0.9]), np.array([25.0]),
                   np.full(dem.size, 25.0), np.ones(dem.size, bool), isothermal=True)
    np.testing.assert_array_equal(out["current_A"], a.current_A)
    np.testing.assert_array_equal(out["soc"], a.soc)
    assert np.all(out["temperature_C"] == 25.0)


def test_resistance_follows_cell_temperature():
    cold = ON.replace(thermal={"ambient_C": 0.0, "cooling": False})
    warm = ON.replace(thermal={"ambient_C": 41.0, "cooling": False})
    pw = np.full(10, 10e3)
    rc = simulate_battery(pw, np.ones(10), cold, soc_init=0.6).resistance_ohm[0, 0]
    rw = simulate_battery(pw, np.ones(10), warm, soc_init=0.6).resistance_ohm[0, 0]
    n, s = PAPER.battery.n_series_cells, PAPER.battery.capacity_scale
    assert rc == pytest.approx(0.0145 * n / s, rel=1e-12)   # ESS_LI7_temp R_dis(0.6, 0 °C)
    assert rw == pytest.approx(0.0059 * n / s, rel=1e-12)   # R_dis(0.6, 41 °C)


def test_fade_uses_the_evolving_temperature():
    cyc = cycles.load("wltc3b")
    q = {}
    for amb in (0.0, 40.0):
        p = ON.replace(thermal={"ambient_C": amb, "cooling": False})
        _, m = couple(traction_power(cyc, p), None, p, cyc)
        t_k = m["cell_temperature_fade_c"][0] + 273.15
        assert m["cell_temperature_start_c"][0] == amb
        expect = capacity_fade(m["ah_throughput"][0], m["soc_min"][0], p, temperature_K=t_k)
        assert m["q_loss_pct"][0] == pytest.approx(float(expect), rel=1e-12)
        q[amb] = m["q_loss_pct"][0]
    assert q[40.0] > q[0.0]


def test_arrhenius_temperature_and_accumulation():
    t = np.full((2, 5), 30.0)
    np.testing.assert_allclose(arrhenius_temperature_K(t, np.ones((2, 5)), PAPER), 303.15,
                               rtol=1e-12)
    # constant stress: the law of the summed throughput, not a sum of losses
    q = 0.0
    for _ in range(50):
        q = float(accumulate_fade(q, 9.0, 0.3, PAPER, temperature_K=300.0))
    assert q == pytest.approx(float(capacity_fade(450.0, 0.3, PAPER, temperature_K=300.0)),
                              rel=1e-12)
    assert float(equivalent_throughput(q, 0.3, PAPER, 300.0)) == pytest.approx(450.0, rel=1e-12)


def test_thermal_params_checks():
    with pytest.raises(ParameterError, match="ambient_C"):
        ThermalParams(ambient_C=-30.0)
    with pytest.raises(ParameterError):
        ThermalParams(cooling_cop=0.0)
    with pytest.raises(ParameterError):
        ThermalParams(enabled=1)  # type: ignore[arg-type]
