"""Energy bookkeeping closes from the wheels to the battery terminals."""

from __future__ import annotations

import numpy as np
import pytest

from evride import cycles
from evride.params import get_parameter_set
from evride.powertrain import simulate_drive, traction_power

ETA_T = 0.97


@pytest.mark.parametrize("name", ["udds", "wltc3b"])
def test_constant_efficiency_battery_energy(name):
    eta_m = 0.9
    aux = 400.0
    p = get_parameter_set("paper").replace(
        motor={"efficiency_map": "constant", "constant_efficiency": eta_m},
        vehicle={"aux_power_W": aux},
        # a low charge limit so that the friction brakes also take part
        battery={"max_charge_power_W": 12_000.0},
    )
    cyc = cycles.load(name)
    res = simulate_drive(cyc, p)
    tr, bt = res.traction, res.battery
    dt = tr.dt_s
    assert tr.friction_brake_power_W.max() > 0
    assert bt.flags.max() == 0            # battery did not limit anything
    drive = tr.wheel_power_W > 0
    brake = tr.wheel_power_W < 0
    wheel_in = (tr.wheel_power_W + tr.friction_brake_power_W)   # braking power the motor gets
    expected_J = (np.sum(tr.wheel_power_W[drive] / (ETA_T * eta_m) * dt[drive])
                  + np.sum(wheel_in[brake] * ETA_T * eta_m * dt[brake])
                  + aux * float(np.sum(dt)))
    battery_J = float(bt.power_W[0] @ dt)
    assert battery_J == pytest.approx(expected_J, rel=1e-6)
    # terminal energy = ∫V·I dt
    assert float((bt.voltage_V[0] * bt.current_A[0]) @ dt) == pytest.approx(battery_J, rel=1e-9)


@pytest.mark.parametrize("name", ["nedc", "wltc3b"])
def test_pmsm_map_loss_accounting(name):
    p = get_parameter_set("paper")
    cyc = cycles.load(name)
    tr = traction_power(cyc, p)
    # per interval: electric = mechanical + loss
    assert np.max(np.abs(tr.power_electric_W - (tr.motor_power_mech_W + tr.motor_loss_W))) <= \
        1e-9 * np.max(np.abs(tr.power_electric_W))
    # mechanical shaft power vs wheel power through η_T (no limits on the paper vehicle)
    drive = tr.wheel_power_W > 0
    brake = tr.wheel_power_W < 0
    np.testing.assert_allclose(tr.motor_power_mech_W[drive], tr.wheel_power_W[drive] / ETA_T,
                               rtol=1e-9)
    np.testing.assert_allclose(tr.motor_power_mech_W[brake], tr.wheel_power_W[brake] * ETA_T,
                               rtol=1e-9)
    # cycle totals: E_elec = E_wheel,drive/η_T + E_wheel,brake·η_T + E_loss to 1e-9
    dt = tr.dt_s
    lhs = float(tr.power_electric_W @ dt)
    rhs = float(np.sum(tr.wheel_power_W[drive] / ETA_T * dt[drive])
                + np.sum(tr.wheel_power_W[brake] * ETA_T * dt[brake]) + tr.motor_loss_W @ dt)
    assert lhs == pytest.approx(rhs, rel=1e-9)
    # the PMSM averages 80–95 % over a cycle in each quadrant
    e_out = np.sum(tr.motor_power_mech_W[drive] * dt[drive])
    e_in = np.sum(tr.power_electric_W[drive] * dt[drive])
    assert 0.80 < e_out / e_in < 0.95
