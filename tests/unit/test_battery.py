"""ADVISOR RINT pack (paper §2.1, docs/model_facts.md §4)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from evride.errors import ParameterError
from evride.params import BatteryParams
from evride.powertrain import BATTERY_FLAGS, pack_tables, simulate_battery

BP = BatteryParams()


def test_pack_tables_reproduce_model_facts_4_3():
    t = pack_tables(BP)
    # docs/model_facts.md §4.3 (rounded to 0.1 V and 0.001 Ω), 114S × 7.107 at 25 °C
    assert t.voc_V == pytest.approx([356.1, 381.8, 391.4, 401.1, 412.2, 427.7, 444.4], abs=0.051)
    assert t.r_discharge_ohm == pytest.approx([1.155, 0.243, 0.135, 0.079, 0.081, 0.089, 0.092],
                                              abs=5.1e-4)
    assert t.r_charge_ohm == pytest.approx([0.199, 0.109, 0.087, 0.071, 0.074, 0.094, 0.094],
                                           abs=5.1e-4)
    assert float(t.voc_at(0.6)) == pytest.approx(412.2, abs=0.05)
    assert t.capacity_Ah == pytest.approx(50.0, rel=1e-12)
    assert t.coulombic_efficiency == 0.99
    assert (t.v_min_V, t.v_max_V) == pytest.approx((228.0, 444.6))


def test_temperature_interpolation_between_rows():
    cold = pack_tables(BatteryParams(temperature_C=0.0))
    mid = pack_tables(BatteryParams(temperature_C=12.5))
    warm = pack_tables(BP)
    # per-cell R_dis(SOC 0.6): 0.0145 Ω at 0 °C, 0.00505 Ω at 25 °C; linear in T
    assert cold.r_discharge_ohm[4] == pytest.approx(0.0145 * 114 / BP.capacity_scale)
    assert mid.r_discharge_ohm[4] == pytest.approx(
        0.5 * (cold.r_discharge_ohm[4] + warm.r_discharge_ohm[4]))
    assert cold.capacity_Ah == pytest.approx(5.943 * BP.capacity_scale)
    assert cold.coulombic_efficiency == 0.968


def test_current_solves_rint_power_equation():
    rng = np.random.default_rng(1)
    p = rng.normal(0.0, 25_000.0, 600)
    tr = simulate_battery(p, np.ones(600), BP)
    s = tr.series()
    i = s["current_A"]
    residual = s["voc_V"] * i - s["resistance_ohm"] * i**2 - s["power_W"]
    assert np.max(np.abs(residual) / np.maximum(np.abs(s["power_W"]), 1.0)) < 1e-9
    # unlimited steps deliver what was asked; terminal energy ∫V·I dt = ∫P dt
    ok = s["flags"] == 0
    assert s["power_W"][ok] == pytest.approx(p[ok], rel=1e-12)
    assert float((s["voltage_V"] * s["current_A"]) @ tr.dt_s) == pytest.approx(
        float(s["power_W"] @ tr.dt_s), rel=1e-10)


def test_charge_and_discharge_use_their_own_resistance():
    t = pack_tables(BP)
    dis = simulate_battery(np.array([20_000.0]), np.ones(1), BP, soc_init=0.6)
    chg = simulate_battery(np.array([-20_000.0]), np.ones(1), BP, soc_init=0.6)
    assert dis.resistance_ohm[0, 0] == pytest.approx(t.r_discharge_ohm[4], rel=1e-12)
    assert chg.resistance_ohm[0, 0] == pytest.approx(t.r_charge_ohm[4], rel=1e-12)
    assert dis.resistance_ohm[0, 0] == pytest.approx(0.081, abs=5e-4)
    assert chg.resistance_ohm[0, 0] == pytest.approx(0.074, abs=5e-4)
    # discharge: V < V_oc; charge: V > V_oc
    assert dis.voltage_V[0, 0] < 412.224 < chg.voltage_V[0, 0]
    i = dis.current_A[0, 0]
    assert i == pytest.approx((412.224 - np.sqrt(412.224**2 - 4 * t.r_discharge_ohm[4] * 2e4))
                              / (2 * t.r_discharge_ohm[4]), rel=1e-12)


def test_soc_coulomb_counting_with_coulombic_efficiency():
    p = np.array([30_000.0, -20_000.0, 10_000.0, -5_000.0, 0.0])
    dt = np.array([10.0, 5.0, 20.0, 7.0, 3.0])
    tr = simulate_battery(p, dt, BP)
    i = tr.current_A[0]
    q_as = 50.0 * 3600.0
    charge_out = np.sum(np.where(i > 0, i, 0) * dt)
    charge_in = np.sum(np.where(i < 0, i, 0) * dt)
    expected = 0.9 - (charge_out + 0.99 * charge_in) / q_as
    assert tr.soc_end[0] == pytest.approx(expected, abs=1e-14)
    assert tr.ah_throughput[0] == pytest.approx(np.abs(i) @ dt / 3600.0, rel=1e-14)
    assert tr.energy_out_kWh[0] == pytest.approx((30_000 * 10 + 10_000 * 20) / 3.6e6, rel=1e-12)
    assert tr.energy_in_kWh[0] == pytest.approx((20_000 * 5 + 5_000 * 7) / 3.6e6, rel=1e-12)


def test_charge_power_limit_is_never_exceeded():
    tr = simulate_battery(np.array([-200_000.0, -80_000.0, -10_000.0]), np.ones(3), BP,
                          soc_init=0.5)
    assert np.all(-tr.power_W[0] <= BP.max_charge_power_W * (1 + 1e-12))
    assert -tr.power_W[0, 0] == pytest.approx(75_000.0, rel=1e-12)
    assert tr.flags[0, 0] & BATTERY_FLAGS["charge_power"]
    assert tr.flags[0, 2] == 0


def test_discharge_power_and_soc_min_limits_flagged():
    bp = BatteryParams(soc_min=0.2)
    tr = simulate_battery(np.array([100_000.0, 50_000.0]), np.array([1.0, 5000.0]), bp)
    assert tr.power_W[0, 0] == pytest.approx(75_000.0)
    assert tr.flags[0, 0] & BATTERY_FLAGS["discharge_power"]
    # 50 kW for 5000 s would empty the pack: stopped exactly at soc_min, flagged
    assert tr.flags[0, 1] & BATTERY_FLAGS["soc_min"]
    assert tr.soc_end[0] == pytest.approx(0.2, abs=1e-12)
    assert tr.power_W[0, 1] < 50_000.0
    assert tr.limit_counts()["soc_min"][0] == 1


def test_max_voltage_limits_charging_near_full():
    tr = simulate_battery(np.array([-30_000.0]), np.ones(1), BP, soc_init=0.99)
    v_max = 3.9 * 114
    assert tr.flags[0, 0] & BATTERY_FLAGS["max_voltage"]
    assert tr.voltage_V[0, 0] == pytest.approx(v_max, rel=1e-12)
    assert -tr.power_W[0, 0] < 30_000.0


def test_matched_load_or_voltage_floor_caps_discharge():
    bp = BatteryParams(max_discharge_power_W=5e6)
    tr = simulate_battery(np.array([2e6]), np.ones(1), bp, soc_init=0.5)
    t = pack_tables(bp)
    voc, r = float(t.voc_at(0.5)), float(t.r_discharge_at(0.5))
    assert tr.flags[0, 0] & BATTERY_FLAGS["min_voltage"]  # V_min = 228 V > V_oc/2
    assert tr.voltage_V[0, 0] == pytest.approx(228.0, rel=1e-9)
    assert tr.power_W[0, 0] == pytest.approx(228.0 * (voc - 228.0) / r, rel=1e-9)


def test_batch_rows_equal_single_runs():
    rng = np.random.default_rng(2)
    p = rng.normal(5_000.0, 20_000.0, (4, 300))
    dt = np.full(300, 1.0)
    soc0 = np.array([0.9, 0.7, 0.5, 0.3])
    batch = simulate_battery(p, dt, BP, soc_init=soc0)
    assert batch.soc.shape == (4, 301) and batch.ah_throughput.shape == (4,)
    for k in range(4):
        one = simulate_battery(p[k], dt, BP, soc_init=soc0[k])
        assert one.soc.shape == (1, 301)
        np.testing.assert_allclose(batch.soc[k], one.soc[0], rtol=0, atol=0)


def test_population_speed():
    p = np.random.default_rng(4).normal(5e3, 2e4, (64, 1800))
    simulate_battery(p[:1, :10], np.ones(10), BP)  # compile / load cache
    t0 = time.perf_counter()
    simulate_battery(p, np.ones(1800), BP)
    # 115,200 steps; a compiled loop does this in ~10 ms, pure Python would take ~1 s
    assert time.perf_counter() - t0 < 0.25


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"power_W": np.ones(3), "dt_s": np.ones(4)}, "does not match"),
    ({"power_W": np.array([1.0, np.nan]), "dt_s": np.ones(2)}, "non-finite"),
    ({"power_W": np.ones(2), "dt_s": np.array([1.0, 0.0])}, "dt_s"),
    ({"power_W": np.ones(2), "dt_s": np.ones(2), "soc_init": 1.2}, "soc_init=1.2"),
])
def test_bad_input(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        simulate_battery(params=BP, **kwargs)


def test_scalar_interp_is_numpys_value_bit_for_bit() -> None:
    """The battery kernels' allocation-free interpolation returns np.interp's value exactly:
    between nodes, on nodes, at and beyond the ends, for NaN and infinite inputs."""
    from evride.powertrain.battery import _interp

    rng = np.random.default_rng(11)
    tables = [(np.linspace(0.0, 1.0, 21), rng.uniform(3.0, 4.2, 21)),
              (np.sort(rng.uniform(-1.0, 1.0, 7)), rng.normal(size=7)),
              (np.array([0.0, 0.5, 0.5, 1.0]), np.array([1.0, 2.0, 3.0, 4.0])),  # a repeated node
              (np.array([0.2]), np.array([5.0]))]
    for xp, fp in tables:
        xs = np.concatenate([rng.uniform(xp[0] - 0.2, xp[-1] + 0.2, 400), xp,
                             np.nextafter(xp, np.inf), np.nextafter(xp, -np.inf),
                             [np.nan, np.inf, -np.inf]])
        got = np.array([_interp(float(x), xp, fp) for x in xs])
        want = np.interp(xs, xp, fp)
        assert got.tobytes() == want.tobytes()
