"""Unit tests of evride.comfort (ISO 2631-1 filters and ride index)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from evride import comfort
from evride.errors import ParameterError


@pytest.mark.parametrize(("name", "n_sections"), [("Wk", 4), ("We", 3), ("Wd", 3), ("Wc", 3),
                                                   ("Wj", 3), ("Wf", 4)])
def test_sos_layout_and_stability(name, n_sections):
    sos = comfort.weighting_sos(name, 0.002)
    assert sos.shape == (n_sections, 6)
    assert sos.dtype == np.float64 and sos.flags.c_contiguous
    np.testing.assert_array_equal(sos[:, 3], 1.0)
    # Bilinear transform of a stable analog filter: every pole strictly inside the unit circle.
    _, poles, _ = scipy.signal.sos2zpk(sos)
    assert np.max(np.abs(poles)) < 1.0


def test_name_is_case_insensitive():
    np.testing.assert_array_equal(comfort.weighting_sos("wk", 0.001),
                                  comfort.weighting_sos("Wk", 0.001))


def test_unknown_name_lists_valid_ones():
    with pytest.raises(ParameterError, match=r"'Wz'.*Wk, Wd, We, Wc, Wj, Wf"):
        comfort.weighting_sos("Wz", 0.002)


@pytest.mark.parametrize("dt", [0.0051, 0.02])
def test_step_above_nyquist_limit_raises(dt):
    with pytest.raises(ParameterError, match=r"Nyquist.*100 Hz.*dt_s <= 0.005"):
        comfort.weighting_sos("Wk", dt)


def test_step_at_nyquist_limit_and_low_frequency_weighting_accepted():
    assert comfort.weighting_sos("Wk", 0.005).shape == (4, 6)
    # Wf (motion sickness) has no corner above 0.63 Hz: a 0.5 s step is representable.
    assert comfort.weighting_sos("Wf", 0.5).shape == (4, 6)


@pytest.mark.parametrize("dt", [0.0, -0.001, math.nan, "x"])
def test_bad_step_raises(dt):
    with pytest.raises(ParameterError, match="dt_s"):
        comfort.weighting_sos("Wk", dt)


def test_prewarp_is_exact_at_its_frequency():
    dt, fp = 0.002, 50.0
    d = comfort.digital_frequency_response("Wk", dt, [fp], prewarp_Hz=fp)[0]
    a = float(comfort.weighting_frequency_response("Wk", fp))
    assert d == pytest.approx(a, rel=1e-9)
    with pytest.raises(ParameterError, match="prewarp_Hz"):
        comfort.weighting_sos("Wk", dt, prewarp_Hz=250.0)


def test_analog_sections_match_scipy_freqs():
    f = np.array([0.3, 2.0, 12.5, 60.0])
    h = np.ones(f.size, dtype=complex)
    for b, a in comfort.analog_sections("Wk"):
        h *= scipy.signal.freqs(b, a, worN=2 * np.pi * f)[1]
    np.testing.assert_allclose(np.abs(h), comfort.weighting_frequency_response("Wk", f),
                               rtol=1e-12)


def test_other_weightings_reference_values():
    # docs/model_facts.md §1.3 cautions (b), (c): formula values Wj(4 Hz) = 0.625, Wd(10 Hz) = 0.2017.
    assert float(comfort.weighting_frequency_response("Wj", 4.0)) == pytest.approx(0.625,
                                                                                   rel=0.005)
    assert float(comfort.weighting_frequency_response("Wd", 10.0)) == pytest.approx(0.2017,
                                                                                    rel=0.005)


def test_weighting_blocks_dc_and_nyquist():
    # Band-limited: a constant signal is removed by the 0.4 Hz high-pass.
    dt = 0.002
    rms = comfort.weighted_rms(np.ones(20000), dt, "Wk", settle_s=20.0)
    assert rms < 1e-6
    # Bilinear maps analog ∞ to Nyquist: the low-pass puts an exact zero there.
    assert comfort.digital_frequency_response("Wk", dt, [250.0])[0] < 1e-12


def test_weighted_rms_batched_equals_rowwise():
    rng = np.random.default_rng(3)
    x = rng.standard_normal((3, 2000))
    batch = comfort.weighted_rms(x, 0.002, "We")
    rows = [comfort.weighted_rms(r, 0.002, "We") for r in x]
    np.testing.assert_allclose(batch, rows, rtol=1e-12)


def test_weighted_rms_bad_input():
    with pytest.raises(ParameterError, match="at least one sample"):
        comfort.weighted_rms([], 0.002, "Wk")
    with pytest.raises(ParameterError, match="finite"):
        comfort.weighted_rms([0.0, math.nan], 0.002, "Wk")
    with pytest.raises(ParameterError, match="settle_s"):
        comfort.weighted_rms(np.zeros(100), 0.002, "Wk", settle_s=0.2)
    with pytest.raises(ParameterError, match="settle_s"):
        comfort.weighted_rms(np.zeros(100), 0.002, "Wk", settle_s=-1.0)


def test_ride_index_factors():
    assert comfort.ride_index(1.0, 0.0, 0.0) == pytest.approx(1.0, rel=1e-12)
    assert comfort.ride_index(0.0, 1.0, 0.0) == pytest.approx(0.40, rel=1e-12)
    assert comfort.ride_index(0.0, 0.0, 1.0) == pytest.approx(0.63, rel=1e-12)
    # 3-4-5 triangle: 0.40 · 10 rad/s² = 4 m/s².
    assert comfort.ride_index(3.0, 10.0, 0.0) == pytest.approx(5.0, rel=1e-12)
    ri = comfort.ride_index(np.array([0.3, 0.4]), np.array([0.5, 0.0]), np.array([0.0, 1.0]))
    np.testing.assert_allclose(ri, [math.hypot(0.3, 0.2), math.hypot(0.4, 0.63)], rtol=1e-12)


def test_ride_index_rejects_negative():
    with pytest.raises(ParameterError, match="aroll_w_rms"):
        comfort.ride_index(0.1, 0.1, -0.1)
