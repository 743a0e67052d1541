"""Motor envelope and the three efficiency maps (docs/model_facts.md §5)."""

from __future__ import annotations

import numpy as np
import pytest

from evride.params import MotorParams
from evride.powertrain import MotorModel
from evride.powertrain.motor import RPM_PER_RAD_S

KC, KI, KW, C0 = 0.085, 0.11, 3.0e-7, 250.0   # docs/model_facts.md §5.3 loss-model coefficients


def _w(rpm):
    return np.asarray(rpm, dtype=float) / RPM_PER_RAD_S


def _formula_loss(rpm, torque):
    w = _w(rpm)
    return KC * np.asarray(torque) ** 2 + KI * w**1.5 + KW * w**3 + C0


@pytest.fixture(scope="module")
def pmsm() -> MotorModel:
    return MotorModel.from_params(MotorParams())


def test_envelope(pmsm):
    base_rpm = 75_000.0 / 280.0 * RPM_PER_RAD_S
    assert base_rpm == pytest.approx(2558, abs=1)          # docs/model_facts.md §5.1
    assert pmsm.max_torque_Nm(_w([0.0, 1000.0, 2500.0])) == pytest.approx([280.0] * 3)
    t = pmsm.max_torque_Nm(_w([5000.0, 10000.0]))
    assert t == pytest.approx(75_000.0 / _w([5000.0, 10000.0]), rel=1e-12)
    assert pmsm.max_speed_rad_per_s == pytest.approx(_w(10000.0))


def test_pmsm_loss_at_grid_points_matches_loss_model(pmsm):
    rpm = np.array([0.0, 250.0, 3000.0, 6000.0, 10000.0, 7750.0])
    tq = np.array([0.0, -280.0, 140.0, -60.0, 70.0, 10.0])
    # the CSV rounds the loss to 0.1 W
    assert pmsm.loss_W(_w(rpm), tq) == pytest.approx(_formula_loss(rpm, tq), abs=0.06)


def test_pmsm_loss_between_grid_points(pmsm):
    rng = np.random.default_rng(0)
    rpm = rng.uniform(0, 10000, 500)
    tq = rng.uniform(-280, 280, 500)
    # bilinear on the 250 rpm × 10 N·m grid: interpolation error bound k_c·(10/2)² = 2.1 W in
    # torque plus 2.2 W for ω^1.5 in the first speed cell; elsewhere < 0.5 %
    assert pmsm.loss_W(_w(rpm), tq) == pytest.approx(_formula_loss(rpm, tq), rel=0.005, abs=4.5)


def test_pmsm_efficiency_landmarks(pmsm):
    # docs/model_facts.md §5.3: 91 % at 280 N·m / 2700 rpm, 81 % at 280 N·m / 1000 rpm,
    # 94 % at 76 N·m / 10000 rpm, peak 95.9 % near 6000 rpm / 126 N·m
    eff = pmsm.efficiency(_w([2700.0, 1000.0, 10000.0, 6000.0]), np.array([280.0, 280, 76, 126]))
    assert eff == pytest.approx([0.91, 0.81, 0.94, 0.959], abs=0.006)


def test_generating_quadrant(pmsm):
    w = _w(np.array([4000.0, 4000.0, 300.0]))
    t = np.array([-150.0, 150.0, -5.0])
    pe = pmsm.electric_power_W(w, t)
    loss = pmsm.loss_W(w, t)
    assert pe == pytest.approx(t * w + loss, rel=1e-15)
    assert -pe[0] == pytest.approx(150.0 * w[0] - loss[0])  # |P_e| = |P_mech| − loss
    assert pe[0] < 0 < pe[1]
    # tiny regeneration at low speed: the loss exceeds |P_mech|, a net draw
    assert pe[2] > 0 and t[2] * w[2] < 0


def test_constant_map_exact():
    m = MotorModel.from_params(MotorParams(efficiency_map="constant", constant_efficiency=0.9))
    pe = m.electric_power_W(np.array([100.0, 100.0, 0.0]), np.array([50.0, -50.0, 0.0]))
    assert pe == pytest.approx([5000.0 / 0.9, -5000.0 * 0.9, 0.0], rel=1e-14)


def test_advisor_ac75_scaled_table():
    m = MotorModel.from_params(MotorParams(efficiency_map="advisor_ac75"))
    scale = 280.0 / 271.14
    # grid point of MC_AC75: 2000 rpm, 135.57 N·m (table) → 0.88 at 135.57·scale N·m
    eff = m.efficiency(_w([2000.0, 2000.0, 9000.0]), np.array([135.57, -135.57, 27.11]) * scale)
    assert eff == pytest.approx([0.88, 0.88, 0.92], abs=1e-9)


def test_torque_for_electric_power_both_sides(pmsm):
    w = _w(np.array([3000.0, 8000.0]))
    target = np.array([30_000.0, -40_000.0])
    lo = pmsm.torque_for_electric_power(w[:1], target[:1], np.zeros(1), np.array([280.0]))
    assert pmsm.electric_power_W(w[:1], lo) == pytest.approx(target[:1], rel=1e-9)
    assert pmsm.electric_power_W(w[:1], lo)[0] <= target[0]
    hi = pmsm.torque_for_electric_power(w[1:], target[1:], np.array([-80.0]), np.zeros(1),
                                        keep="above")
    assert pmsm.electric_power_W(w[1:], hi) == pytest.approx(target[1:], rel=1e-9)
    assert pmsm.electric_power_W(w[1:], hi)[0] >= target[1]
