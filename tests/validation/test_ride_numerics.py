"""Numerical checks of the ride kernel: step convergence and energy bookkeeping.

* Step convergence (docs/design.md §4 "time step"): the ride index and the maximum travels change by
  less than 1 % when the step is halved from 2 ms to 1 ms, on the same physical road, for the
  non-optimised fuzzy controller and for skyhook; the change shrinks by about 4 when the step is
  halved again (second order, as the mid-step command extrapolation is designed to give).
* Energy balance over a driven run: with every tyre on the ground,

      ΔE_stored = W_road + W_actuator − W_damper,

  E_stored = kinetic + spring + tyre potential of the deviations from static equilibrium (the
  static loads cancel while the tyres touch the road), W_road = Σ∫F_tyre·ż_r dt,
  W_actuator = Σ∫F_i(ż_s,i − ż_u,i) dt (Eq. 13), W_damper = Σ∫c_i(ż_s,i − ż_u,i)² dt (the tyre
  has no damping). The kernel's trajectory solves the continuous equations exactly for its
  piecewise inputs (road linear in each step, command held, exact lag), so the only residual
  is the trapezoid quadrature of the recorded samples, which is O(dt²): the test checks the
  residual at 1 ms (< 1e-3 of W_damper), its ratio between 2 ms and 1 ms (≈ 4) and that the
  Richardson extrapolation to dt → 0 is < 1e-4 (measured ~1e-6). A bookkeeping error (power
  from the command instead of the lagged force, a sign, a wrong spring) would leave an O(1)
  residual that does not shrink with dt.
* Free decay: after a single bump under one track the passive car's stored energy never rises,
  falls by what the dampers dissipate, and late on decays at twice the slowest modal rate.

Every quantity here is computed from the recorded signals with matrices assembled in this file
from :class:`~evride.params.SuspensionParams`, not from the kernel's.
"""

from __future__ import annotations

import numpy as np
import pytest

from evride import cycles
from evride.cycles import DriveCycle
from evride.params import get_parameter_set
from evride.road import RoadProfile, make_profile_for_cycle
from evride.suspension import controller_from_name, prepare_ride, run_ride_batch, run_ride_single

CORNERS = ("FL", "FR", "RL", "RR")
ROAD_SEED = 7


@pytest.fixture(scope="module")
def paper():
    return get_parameter_set("paper")


def _with_dt(params, dt):
    return params.replace(simulation={"dt_s": dt, "output_dt_s": dt})


# ------------------------------------------------------------------------- step convergence
@pytest.fixture(scope="module")
def convergence_runs(paper):
    cycle = cycles.load("udds").head(300)
    # One physical road for every step size: generated once, handed over as a profile.
    profile = make_profile_for_cycle(cycle, paper.road, ROAD_SEED, paper.suspension.wheelbase_m)
    out = {}
    for name in ("fuzzy", "skyhook"):
        for dt in (0.002, 0.001, 0.0005):
            params = _with_dt(paper, dt)
            m = run_ride_batch(prepare_ride(cycle, params, profile=profile),
                               controller_from_name(name, params))
            assert not m.diverged[0]
            out[name, dt] = (float(m.ride_index_m_s2[0]), float(m.max_travel_front_mm[0]),
                             float(m.max_travel_rear_mm[0]))
    return out


@pytest.mark.parametrize("controller", ["fuzzy", "skyhook"])
@pytest.mark.slow
def test_halving_the_step_changes_ri_and_travel_by_less_than_1_percent(convergence_runs,
                                                                        controller):
    coarse, fine = convergence_runs[controller, 0.002], convergence_runs[controller, 0.001]
    for label, a, b in zip(("RI", "max travel front", "max travel rear"), coarse, fine,
                           strict=True):
        # docs/design.md §4 bar; measured 0.02–0.11 % on UDDS, class A.
        assert abs(a / b - 1.0) < 0.01, label


@pytest.mark.parametrize("controller", ["fuzzy", "skyhook"])
@pytest.mark.slow
def test_ride_index_converges_at_second_order(convergence_runs, controller):
    ri = [convergence_runs[controller, dt][0] for dt in (0.002, 0.001, 0.0005)]
    ratio = (ri[0] - ri[1]) / (ri[1] - ri[2])
    # Second order gives 4 (measured 3.9 fuzzy, 3.9 skyhook); first order would give 2.
    assert 3.0 < ratio < 5.5


# ---------------------------------------------------------------------------- energy balance
def _corner_arrays(susp, active):
    factor = susp.active_spring_factor if active else 1.0
    k_s = factor * np.array([susp.spring_front_N_per_m] * 2 + [susp.spring_rear_N_per_m] * 2)
    c_s = np.array([susp.damper_front_Ns_per_m] * 2 + [susp.damper_rear_Ns_per_m] * 2)
    k_t = np.array([susp.tyre_stiffness_front_N_per_m] * 2
                   + [susp.tyre_stiffness_rear_N_per_m] * 2)
    m_u = np.array([susp.unsprung_mass_front_kg] * 2 + [susp.unsprung_mass_rear_kg] * 2)
    return k_s, c_s, k_t, m_u


def _stored_energy(sig, susp, active):
    k_s, _, k_t, m_u = _corner_arrays(susp, active)
    e = (0.5 * susp.sprung_mass_kg * sig["v_body_z_m_s"] ** 2
         + 0.5 * susp.pitch_inertia_kg_m2 * sig["pitch_rate_rad_s"] ** 2
         + 0.5 * susp.roll_inertia_kg_m2 * sig["roll_rate_rad_s"] ** 2)
    for i, c in enumerate(CORNERS):
        e = e + (0.5 * m_u[i] * sig[f"v_wheel_{c}_m_s"] ** 2
                 + 0.5 * k_s[i] * sig[f"travel_{c}_m"] ** 2
                 + 0.5 * k_t[i] * (sig[f"z_wheel_{c}_m"] - sig[f"road_{c}_m"]) ** 2)
    return e


def _damper_power(sig, susp, active):
    _, c_s, _, _ = _corner_arrays(susp, active)
    return sum(c_s[i] * (sig[f"v_corner_{c}_m_s"] - sig[f"v_wheel_{c}_m_s"]) ** 2
               for i, c in enumerate(CORNERS))


def _trapz_steps(y, dt):
    return 0.5 * (y[1:] + y[:-1]) * dt


def _energy_residual(series, susp, active):
    sig, dt = series.signals, series.output_dt_s
    stored = _stored_energy(sig, susp, active)
    road = 0.0
    for c in CORNERS:
        # The kernel's road is linear within a step, so ż_r = Δz_r/dt exactly there.
        f_t = sig[f"tyre_force_{c}_N"]
        road += float(np.sum(0.5 * (f_t[1:] + f_t[:-1]) * np.diff(sig[f"road_{c}_m"])))
    actuator = sum(float(np.sum(_trapz_steps(sig[f"power_mech_{c}_W"], dt))) for c in CORNERS)
    damper = float(np.sum(_trapz_steps(_damper_power(sig, susp, active), dt)))
    residual = (stored[-1] - stored[0]) - (road + actuator - damper)
    return residual / damper, road, actuator, damper


@pytest.fixture(scope="module")
def energy_runs(paper):
    # UDDS's first 150 s: standing start, the first hill with stop and go, class A road.
    cycle = cycles.load("udds").head(150)
    profile = make_profile_for_cycle(cycle, paper.road, ROAD_SEED, paper.suspension.wheelbase_m)
    out = {}
    for name in ("fuzzy", "skyhook"):
        for dt in (0.002, 0.001):
            params = _with_dt(paper, dt)
            series = run_ride_single(prepare_ride(cycle, params, profile=profile),
                                     controller_from_name(name, params), output_dt_s=dt)
            assert series.metrics.airborne_fraction[0] == 0.0  # the balance assumes contact
            out[name, dt] = _energy_residual(series, params.suspension, active=True)
    return out


@pytest.mark.parametrize("controller", ["fuzzy", "skyhook"])
def test_energy_balance_closes_to_quadrature_accuracy(energy_runs, controller):
    r2, road, actuator, _ = energy_runs[controller, 0.002]
    r1 = energy_runs[controller, 0.001][0]
    # The run is driven: the road does real work and the actuators exchange real energy.
    assert road > 100.0 and abs(actuator) > 1.0
    assert abs(r1) < 1e-3  # the brief's bar; measured 4.6e-4 (fuzzy), 4.3e-4 (skyhook)
    # Quadrature error is O(dt²): ratio 4 (measured 3.99); a bookkeeping error gives ~1.
    assert 3.5 < r2 / r1 < 4.5
    # Richardson extrapolation removes the dt² term: measured |r0| ~ 1e-6.
    assert abs((4.0 * r1 - r2) / 3.0) < 1e-4


# ----------------------------------------------------------------------------- free decay
def test_passive_free_decay_energy_never_rises(paper):
    dt = 0.002
    params = _with_dt(paper, dt)
    susp = params.suspension
    speed = 10.0
    x = np.arange(0.0, 400.0, params.road.spacing_m)
    # A 10 mm, 2 m long cosine bump under the left track only (heave, pitch, roll and warp all
    # excited), flat road elsewhere (also at the wrapped end read by the rear wheels at t = 0).
    left = np.where((x >= 20.0) & (x <= 22.0), 0.005 * (1.0 - np.cos(np.pi * (x - 20.0))), 0.0)
    profile = RoadProfile(x, left, np.zeros_like(x), source="bump")
    cycle = DriveCycle(np.array([0.0, 20.0]), np.array([speed, speed]), name="bump")
    series = run_ride_single(prepare_ride(cycle, params, profile=profile),
                             controller_from_name("passive", params), output_dt_s=dt)
    assert series.metrics.airborne_fraction[0] == 0.0
    energy = _stored_energy(series.signals, susp, active=False)
    # From when the rear wheel has left the bump (x − L > 22 m) on, the road is flat.
    free = series.time_s >= (22.0 + susp.wheelbase_m) / speed + dt
    e = energy[free]
    assert e[0] > 0.1  # the bump put energy in (measured 0.27 J)
    # The passive kernel is exact on a flat road, so sampled energy can only fall (roundoff).
    assert np.all(np.diff(e) <= 1e-12 * e[0])
    # It falls by the damper dissipation between samples (trapezoid, O(dt²): measured 1.8e-4).
    loss = -np.diff(e)
    dissipated = _trapz_steps(_damper_power(series.signals, susp, False)[free], dt)
    assert np.sum(loss) == pytest.approx(np.sum(dissipated), rel=2e-3)
    # Late decay rate = twice the slowest modal decay rate of the linear model assembled here
    # (0.627 1/s, the roll-dominated pair; the heave pair at 0.694 1/s beats with it, which
    # keeps the fitted rate a few % above: measured ratio 1.034 over 8–18 s).
    model = _linear_model(susp)
    sigma_min = float(np.min(-np.linalg.eigvals(model).real))
    late = (series.time_s >= 8.0) & (series.time_s <= 18.0)
    slope = np.polyfit(series.time_s[late], np.log(energy[late]), 1)[0]
    assert 0.95 < slope / (-2.0 * sigma_min) < 1.10


def _linear_model(susp):
    # State matrix of the passive car in [q, q̇], assembled here independently of fullcar.py.
    a, b = susp.cg_to_front_axle_m, susp.cg_to_rear_axle_m
    x = np.array([a, a, -b, -b])
    y = np.array([susp.track_front_m, -susp.track_front_m,
                  susp.track_rear_m, -susp.track_rear_m]) / 2.0
    k_s, c_s, k_t, m_u = _corner_arrays(susp, active=False)
    travel = np.zeros((4, 7))  # travel_i = z_s + x_i θ + y_i φ − z_u,i
    travel[:, 0], travel[:, 1], travel[:, 2], travel[:, 3:] = 1.0, x, y, -np.eye(4)
    mass = np.diag([susp.sprung_mass_kg, susp.pitch_inertia_kg_m2, susp.roll_inertia_kg_m2,
                    *m_u])
    stiff = travel.T @ np.diag(k_s) @ travel + np.diag([0.0, 0.0, 0.0, *k_t])
    damp = travel.T @ np.diag(c_s) @ travel
    inv_m = np.linalg.inv(mass)
    return np.block([[np.zeros((7, 7)), np.eye(7)], [-inv_m @ stiff, -inv_m @ damp]])
