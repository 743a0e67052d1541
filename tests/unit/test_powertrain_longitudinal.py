"""Road load (paper Eq. 1) on cycle intervals and the single-reduction driveline."""

from __future__ import annotations

import numpy as np
import pytest

from evride.cycles import DriveCycle
from evride.params import VehicleParams
from evride.powertrain import road_load, wheel_to_motor


def _cycle(v: list[float], dt: float = 1.0) -> DriveCycle:
    return DriveCycle(np.arange(len(v)) * dt, np.asarray(v, dtype=float))


def test_cruise_force_is_rolling_plus_aero():
    veh = VehicleParams()
    v = 20.0
    rl = road_load(_cycle([v] * 5), veh)
    expected = (veh.mass_kg * veh.rolling_resistance_coefficient * veh.gravity_m_per_s2
                + 0.5 * veh.air_density_kg_per_m3 * veh.drag_coefficient
                * veh.frontal_area_m2 * v**2)
    # 1144·0.009·9.81 + 0.5·1.2·0.335·2·400 = 101.0 + 160.8 N
    assert rl.force_N == pytest.approx(np.full(4, expected), rel=1e-12)
    assert expected == pytest.approx(261.8, abs=0.1)
    assert rl.power_W == pytest.approx(np.full(4, expected * v), rel=1e-12)


def test_interval_mean_speed_and_acceleration():
    cyc = DriveCycle(np.array([0.0, 2.0, 3.0]), np.array([0.0, 4.0, 5.0]))
    rl = road_load(cyc, VehicleParams())
    assert rl.dt_s == pytest.approx([2.0, 1.0])
    assert rl.speed_mean_m_per_s == pytest.approx([2.0, 4.5])
    assert rl.acceleration_m_per_s2 == pytest.approx([2.0, 1.0])
    assert rl.t_mid_s == pytest.approx([1.0, 2.5])


def test_inertia_work_telescopes_to_kinetic_energy():
    # Without drag and rolling, Σ M·δ·a·v̄·Δt = M·δ·(v_end² − v_0²)/2 exactly on intervals.
    veh = VehicleParams(drag_coefficient=0.0, rolling_resistance_coefficient=0.0)
    rng = np.random.default_rng(3)
    v = np.abs(rng.normal(10.0, 4.0, 200))
    cyc = DriveCycle(np.arange(v.size) * 0.5, v)
    rl = road_load(cyc, veh)
    work = float(rl.power_W @ rl.dt_s)
    ke = 0.5 * veh.mass_kg * veh.rotating_mass_factor * (v[-1] ** 2 - v[0] ** 2)
    assert work == pytest.approx(ke, rel=1e-10)


def test_grade_and_standing():
    veh = VehicleParams(grade_rad=0.05)
    rl = road_load(_cycle([0.0, 0.0, 10.0, 10.0]), veh)
    # standing interval: held by the brakes, no force, no rolling resistance
    assert rl.force_N[0] == 0.0 and rl.force_rolling_N[0] == 0.0
    expected_grade = veh.mass_kg * veh.gravity_m_per_s2 * np.sin(0.05)
    assert rl.force_grade_N[2] == pytest.approx(expected_grade, rel=1e-12)
    assert rl.force_rolling_N[2] == pytest.approx(
        veh.mass_kg * veh.rolling_resistance_coefficient * veh.gravity_m_per_s2 * np.cos(0.05))


def test_wheel_to_motor_efficiency_direction():
    veh = VehicleParams()
    tm, wm = wheel_to_motor(np.array([300.0, -300.0, 0.0]), np.array([50.0, 50.0, 0.0]), veh)
    assert tm[0] == pytest.approx(300.0 / (7.5 * 0.97), rel=1e-12)   # motor covers gear losses
    assert tm[1] == pytest.approx(-300.0 * 0.97 / 7.5, rel=1e-12)   # gear losses eat braking
    assert tm[2] == 0.0
    assert wm == pytest.approx([375.0, 375.0, 0.0])
    # mechanical power: motor ≥ wheel when driving, ≤ |wheel| when braking
    assert tm[0] * wm[0] == pytest.approx(300.0 * 50.0 / 0.97)
    assert -tm[1] * wm[1] == pytest.approx(300.0 * 50.0 * 0.97)
