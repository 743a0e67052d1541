"""Energy balance of the actuator's electrical models, recomputed in numpy from every step.

The kernel streams the electric energy, the mechanical energy and the copper loss; here they
are rebuilt independently from a run recorded at every step (force F_i and deflection rate
δ̇_i = v_corner − v_wheel of each corner), with the formulas of docs/actuator.md written out
again, not imported from the package.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from evride import cycles
from evride.control.base import ControllerBatch
from evride.params import get_parameter_set
from evride.suspension import RideSetup, controller_from_name, prepare_ride, run_ride_single

CORNERS = ("FL", "FR", "RL", "RR")


@pytest.fixture(scope="module")
def setup() -> RideSetup:
    """40 s of UDDS (stops and accelerations) on a class C road."""
    params = get_parameter_set("paper").replace(road={"iso_class": "C"})
    return prepare_ride(cycles.load("udds").head(40), params, seed=5)


def _run(setup: RideSetup, batch: ControllerBatch, **actuator):
    params = setup.params.replace(actuator=actuator)
    s = dataclasses.replace(setup, params=params)
    ser = run_ride_single(s, batch, output_dt_s=s.dt_s)
    sig = ser.signals
    F = np.stack([sig[f"force_{c}_N"] for c in CORNERS], axis=1)       # (n, 4)
    v = np.stack([sig[f"v_corner_{c}_m_s"] - sig[f"v_wheel_{c}_m_s"] for c in CORNERS], axis=1)
    return ser.metrics, F, v, params.actuator


def _sequential_sum(x: np.ndarray) -> float:
    """Σ in the kernel's order: step by step, corners FL..RR within a step."""
    total = 0.0
    for value in x.reshape(-1).tolist():
        total += value
    return total


@pytest.mark.parametrize("regeneration", [True, False], ids=["regen", "resistor"])
@pytest.mark.parametrize("controller", ["skyhook", "fuzzy"])
def test_electromagnetic_energy_balance(setup: RideSetup, controller: str,
                                        regeneration: bool) -> None:
    k_f, r_ohm, eta_c = 90.0, 1.7, 0.93
    m, F, v, act = _run(setup, controller_from_name(controller, setup.params),
                        electrical_model="electromagnetic", force_constant_N_per_A=k_f,
                        winding_resistance_ohm=r_ohm, converter_efficiency=eta_c,
                        regeneration=regeneration)
    assert act.electromagnetic and act.regeneration is regeneration
    dt = setup.dt_s
    assert not m.diverged[0]
    # Copper loss Σ R·(F/k_F)²·dt: the same operations in the same order, so exactly equal.
    current = F * (1.0 / k_f)
    copper = r_ohm * (current * current)
    assert m.actuator_copper_loss_J[0] == _sequential_sum(copper) * dt
    assert m.actuator_copper_loss_J[0] > 0
    # Terminal power P_dc = F·δ̇ + R·i²; the converter per step: drawn P_dc/η_c, returned
    # P_dc·η_c (or nothing, burnt in the resistor).
    mech = F * v
    p_dc = mech + copper
    drawn = np.sum(np.where(p_dc > 0, p_dc, 0.0)) * dt / eta_c
    returned = np.sum(np.where(p_dc < 0, -p_dc, 0.0)) * dt * (eta_c if regeneration else 0.0)
    e_el = m.actuator_energy_electric_J[0]
    assert e_el == pytest.approx(drawn - returned, rel=1e-9)
    # The balance: drawn·η_c − returned/η_c = mechanical + copper (terminal energy), with the
    # kernel's own mechanical energy and copper loss.
    if regeneration:
        lhs = drawn * eta_c - returned / eta_c
        assert lhs == pytest.approx(m.actuator_energy_mech_J[0] + m.actuator_copper_loss_J[0],
                                    rel=1e-9)
    else:
        assert e_el == pytest.approx(drawn, rel=1e-12) and e_el > 0
    # Mechanical energy as before: Σ F·δ̇·dt.
    assert m.actuator_energy_mech_J[0] == pytest.approx(np.sum(mech) * dt, rel=1e-9,
                                                        abs=1e-9)
    # Interval means hand exactly this energy to the battery.
    pint = m.actuator_electric_power_interval_W[0]
    assert np.sum(pint * setup.seg_duration_s) == pytest.approx(e_el, rel=1e-10)
    # Holding forces costs: more drawn than the lossless ideal actuator would need.
    ideal = _run(setup, controller_from_name(controller, setup.params),
                 efficiency_motoring=1.0, efficiency_generating=1.0)[0]
    assert e_el > ideal.actuator_energy_electric_J[0]
    assert ideal.actuator_copper_loss_J[0] == 0.0


def test_resistor_costs_more_than_regeneration(setup: RideSetup) -> None:
    batch = ControllerBatch.skyhook(2500.0)
    regen = _run(setup, batch, electrical_model="electromagnetic")[0]
    burnt = _run(setup, batch, electrical_model="electromagnetic", regeneration=False)[0]
    assert burnt.actuator_energy_electric_J[0] > regen.actuator_energy_electric_J[0]
    # The mechanics do not depend on where the absorbed power goes.
    assert burnt.ride_index_m_s2[0] == regen.ride_index_m_s2[0]
    assert burnt.actuator_copper_loss_J[0] == regen.actuator_copper_loss_J[0]


def test_ideal_energy_balance(setup: RideSetup) -> None:
    eta_m, eta_g = 0.8, 0.6
    m, F, v, _ = _run(setup, controller_from_name("fuzzy", setup.params),
                      efficiency_motoring=eta_m, efficiency_generating=eta_g)
    mech = F * v
    expected = (np.sum(np.where(mech > 0, mech, 0.0)) / eta_m
                - np.sum(np.where(mech < 0, -mech, 0.0)) * eta_g) * setup.dt_s
    assert m.actuator_energy_electric_J[0] == pytest.approx(expected, rel=1e-9)
    assert m.actuator_copper_loss_J[0] == 0.0
