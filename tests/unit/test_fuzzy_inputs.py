"""Selectable fuzzy input pairs: parameters, the signals the kernel computes, the auto scaling."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.signal

from evride import cycles
from evride.control import fuzzy, make
from evride.control.base import FUZZY_INPUT_PAIRS
from evride.control.fuzzy import fuzzy_highpass_coefficients, fuzzy_input_scales
from evride.cycles import DriveCycle
from evride.errors import ParameterError
from evride.params import ControlParams, get_parameter_set
from evride.suspension import METRIC_KEYS, prepare_ride, run_ride_batch, run_ride_single

CORNERS = ("FL", "FR", "RL", "RR")
#: Input signals of each pair in the recorded series.
PAIR_SIGNALS = {
    "velocity-acceleration": ("v_corner_{c}_m_s", "a_corner_{c}_m_s2"),
    "deflection-rate": ("travel_{c}_m", "travel_rate_{c}_m_s"),
    "displacement-velocity": ("z_corner_hp_{c}_m", "v_corner_{c}_m_s"),
}


def _const_cycle(speed: float, duration: float) -> DriveCycle:
    return DriveCycle(np.array([0.0, duration / 2, duration]), np.full(3, speed), name="const")


def _params(pair: str, road: str = "C", **control: object):
    return get_parameter_set("paper").replace(
        road={"iso_class": road}, simulation={"output_dt_s": 0.002},
        control={"fuzzy_inputs": pair, **control})


def test_parameters_and_defaults() -> None:
    c = ControlParams()
    assert c.fuzzy_inputs == "velocity-acceleration" and not c.fuzzy_auto_scaling
    assert ControlParams(fuzzy_inputs="deflection-rate").fuzzy_auto_scaling
    assert not ControlParams(fuzzy_inputs="deflection-rate",
                             fuzzy_input_scaling="explicit").fuzzy_auto_scaling
    assert ControlParams(fuzzy_input_scaling="auto").fuzzy_auto_scaling
    b = make("fuzzy", get_parameter_set("paper"))
    assert b.fuzzy_inputs == 0 and not b.auto_input_scales
    b2 = make("fuzzy", _params("displacement-velocity"), size=2)
    assert b2.fuzzy_inputs == 2 and b2.auto_input_scales and b2.select(1).fuzzy_inputs == 2
    for bad in ({"fuzzy_inputs": "velocity"}, {"fuzzy_input_scaling": "rms"},
                {"fuzzy_input_range_sigma": 0.0}, {"fuzzy_highpass_Hz": -1.0}):
        with pytest.raises(ParameterError) as exc:
            ControlParams(**bad)
        assert "\n" not in str(exc.value)
    assert FUZZY_INPUT_PAIRS == tuple(PAIR_SIGNALS)


def test_deflection_rate_signals_and_command() -> None:
    params = _params("deflection-rate")
    setup = prepare_ride(_const_cycle(15.0, 10.0), params, seed=7)
    batch = make("fuzzy", params)
    ser = run_ride_single(setup, batch, output_dt_s=setup.dt_s)
    s1, s2 = fuzzy_input_scales(params, setup)
    dt = setup.dt_s
    for c in CORNERS:
        tr, rate = ser.signals[f"travel_{c}_m"], ser.signals[f"travel_rate_{c}_m_s"]
        np.testing.assert_allclose(rate, ser.signals[f"v_corner_{c}_m_s"]
                                   - ser.signals[f"v_wheel_{c}_m_s"], rtol=0, atol=1e-15)
        # δ̇ is the state's exact derivative; the central difference of the 500 Hz samples
        # differs by O(dt²·δ'''): measured 0.43 % of the RMS rate on class C at 15 m/s.
        fd = np.gradient(tr, dt)[5:-5]
        err = np.sqrt(np.mean((fd - rate[5:-5]) ** 2)) / np.sqrt(np.mean(rate ** 2))
        assert err < 0.02, (c, err)
        # The kernel's command is the surface at (δ/s1, δ̇/s2): these are the inputs it reads.
        u = fuzzy.interpolate_surface(batch.surfaces[0], tr * (1.0 / s1), rate * (1.0 / s2))
        np.testing.assert_allclose(ser.signals[f"command_{c}_N"], -batch.max_force_N[0] * u,
                                   rtol=1e-12, atol=1e-9)
    assert np.all(np.isnan(run_ride_single(setup, make("fuzzy", setup.params.replace(
        control={"fuzzy_inputs": "velocity-acceleration"}))).signals["z_corner_hp_FL_m"]))


def test_displacement_highpass_equals_lfilter() -> None:
    params = _params("displacement-velocity", fuzzy_highpass_Hz=0.2)
    setup = prepare_ride(_const_cycle(15.0, 10.0), params, seed=7)
    batch = make("fuzzy", params)
    ser = run_ride_single(setup, batch, output_dt_s=setup.dt_s)
    b, a = fuzzy_highpass_coefficients(0.2, setup.dt_s)
    s1, s2 = fuzzy_input_scales(params, setup)
    for c in CORNERS:
        z = ser.signals[f"z_corner_{c}_m"]
        ref = scipy.signal.lfilter(b, a, z, zi=[-b[0] * z[0]])[0]
        hp = ser.signals[f"z_corner_hp_{c}_m"]
        np.testing.assert_allclose(hp, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        assert hp[0] == 0.0  # starts in the steady state of the first input
        u = fuzzy.interpolate_surface(batch.surfaces[0], hp * (1.0 / s1),
                                      ser.signals[f"v_corner_{c}_m_s"] * (1.0 / s2))
        np.testing.assert_allclose(ser.signals[f"command_{c}_N"], -batch.max_force_N[0] * u,
                                   rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("pair", ["deflection-rate", "displacement-velocity"])
def test_new_pairs_batch_equals_alone_and_auto_equals_explicit(pair: str) -> None:
    params = _params(pair)
    setup = prepare_ride(_const_cycle(15.0, 6.0), params, seed=3)
    lo, hi = fuzzy.gene_bounds()
    genes = lo + (hi - lo) * np.random.default_rng(5).random((6, lo.size))
    batch = make("fuzzy", params, genes=genes)
    full = run_ride_batch(setup, batch)
    for i in (0, 3, 5):
        alone = run_ride_batch(setup, batch.select(i))
        for key in (*METRIC_KEYS, "actuator_electric_power_interval_W"):
            np.testing.assert_array_equal(getattr(full, key)[i], getattr(alone, key)[0], key)
    assert not full.diverged.any()
    s1, s2 = fuzzy_input_scales(params, setup)
    explicit = dataclasses.replace(batch, auto_input_scales=False, velocity_scale_m_per_s=s1,
                                   acceleration_scale_m_per_s2=s2)
    np.testing.assert_array_equal(run_ride_batch(setup, explicit).ride_index_m_s2,
                                  full.ride_index_m_s2)


def _pooled_rms(ser, name: str, hp: tuple | None = None) -> float:
    ms = []
    for c in CORNERS:
        x = ser.signals[name.format(c=c)]
        if hp is not None:
            x = scipy.signal.lfilter(*hp, x, zi=[-hp[0][0] * x[0]])[0]
        ms.append(np.mean(x ** 2))
    return float(np.sqrt(np.mean(ms)))


@pytest.mark.parametrize("case", ["constant", "wltc"])
def test_scaling_rule_reproduces_the_range_share(case: str) -> None:
    # The rule: s = k·σ_passive, so RMS(input)/s = 1/k for the passive car the rule is made
    # of (k = 3: ±1 covers ±3σ). Measured in the kernel's passive run (k·RMS/s): 0.977–0.992
    # at constant speed (class B, 20 m/s, 200 s) and 0.974–0.998 on the WLTC 3b head (class A,
    # 300 s, stops and speed changes); tolerance 10 %.
    k = 3.0
    if case == "constant":
        params = _params("velocity-acceleration", road="B")
        cycle = _const_cycle(20.0, 200.0)
    else:
        params = _params("velocity-acceleration", road="A")
        cycle = cycles.load("wltc3b").head(300)
    setup = prepare_ride(cycle, params, seed=4)
    ser = run_ride_single(setup, make("passive", params), output_dt_s=setup.dt_s)
    hp = fuzzy_highpass_coefficients(params.control.fuzzy_highpass_Hz, setup.dt_s)
    for pair, (n1, n2) in PAIR_SIGNALS.items():
        s1, s2 = fuzzy_input_scales(params, cycle, inputs=pair, sigma=k)
        if pair == "displacement-velocity":
            r1 = _pooled_rms(ser, "z_corner_{c}_m", hp) / s1
        else:
            r1 = _pooled_rms(ser, n1) / s1
        r2 = _pooled_rms(ser, n2) / s2
        assert r1 == pytest.approx(1 / k, rel=0.10), (pair, "input 1", r1 * k)
        assert r2 == pytest.approx(1 / k, rel=0.10), (pair, "input 2", r2 * k)


def test_scales_errors() -> None:
    params = get_parameter_set("paper")
    with pytest.raises(ParameterError, match="unknown"):
        fuzzy_input_scales(params, cycles.load("udds").head(30), inputs="speed-jerk")
    with pytest.raises(ParameterError, match="never moves"):
        fuzzy_input_scales(params, DriveCycle(np.array([0.0, 10.0]), np.zeros(2), name="z"))
    with pytest.raises(ParameterError, match="time_s"):
        fuzzy_input_scales(params, object())
