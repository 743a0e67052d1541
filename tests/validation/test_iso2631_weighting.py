"""ISO 2631-1 Wk/We weighting against the standard's one-third-octave tables (Tables 3 and 4).

Reference: tests/data/iso2631_wk_we_third_octave.csv, ``*_table_x1000`` columns (the values as
printed in the standard, transcribed in public code; docs/model_facts.md §1.3).

Tolerance policy
----------------
* Analog |W| vs the table: 0.5 % (the table is rounded to 3 significant digits, worst 0.36 %).
* Digital (bilinear at the simulation step, no pre-warping) vs the table: 2 %. The bilinear
  transform evaluates the analog filter at the warped frequency f_a = (fs/π)·tan(πf/fs), so the
  2 % band is limited by warping, not by the implementation: at dt = 2 ms it holds to 31.5 Hz
  (40 Hz: −2.2 %, 80 Hz: −14 %), at dt = 1 ms to 63 Hz (80 Hz: −3.1 %), at dt = 0.5 ms over the
  whole 0.5–80 Hz. Above those bands the test checks the exact warping identity instead.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from evride import comfort

TABLE = Path(__file__).resolve().parents[1] / "data" / "iso2631_wk_we_third_octave.csv"


def _read_table() -> dict[str, np.ndarray]:
    with TABLE.open(encoding="utf-8") as fh:
        rows = [r for r in csv.DictReader(ln for ln in fh if not ln.startswith("#"))]
    out = {"f": np.array([float(r["f_nominal_Hz"]) for r in rows])}
    for w in ("Wk", "We"):
        col = f"{w}_table_x1000"
        out[w] = np.array([float(r[col]) / 1000 if r[col] else math.nan for r in rows])
    return out


@pytest.fixture(scope="module")
def table() -> dict[str, np.ndarray]:
    return _read_table()


@pytest.mark.parametrize("name", ["Wk", "We"])
def test_analog_matches_table_within_half_percent(table, name):
    f = table["f"]
    sel = (f >= 0.1) & (f <= 80.0) & np.isfinite(table[name])
    assert sel.sum() == 30  # the 30 bands 0.1 … 80 Hz are all present
    ratio = comfort.weighting_frequency_response(name, f[sel]) / table[name][sel]
    np.testing.assert_allclose(ratio, 1.0, atol=0.005)


@pytest.mark.parametrize(
    ("name", "dt_s", "f_max_Hz"),
    [
        ("Wk", 0.002, 31.5), ("We", 0.002, 31.5),
        ("Wk", 0.001, 63.0), ("We", 0.001, 63.0),
        ("Wk", 0.0005, 80.0), ("We", 0.0005, 80.0),
    ],
)
def test_digital_matches_table_within_two_percent(table, name, dt_s, f_max_Hz):
    f = table["f"]
    sel = (f >= 0.5) & (f <= f_max_Hz)
    ratio = comfort.digital_frequency_response(name, dt_s, f[sel]) / table[name][sel]
    np.testing.assert_allclose(ratio, 1.0, atol=0.02)


@pytest.mark.parametrize("dt_s", [0.002, 0.001])
@pytest.mark.parametrize("name", ["Wk", "We"])
def test_digital_equals_analog_at_warped_frequency(table, name, dt_s):
    # Bilinear transform: H_d(e^{jωT}) = H_a(j·(2/T)·tan(ωT/2)) exactly, 0.5–80 Hz.
    f = table["f"][(table["f"] >= 0.5) & (table["f"] <= 80.0)]
    fs = 1.0 / dt_s
    f_warped = fs / math.pi * np.tan(math.pi * f / fs)
    np.testing.assert_allclose(
        comfort.digital_frequency_response(name, dt_s, f),
        comfort.weighting_frequency_response(name, f_warped),
        rtol=1e-9,
    )


@pytest.mark.parametrize(("name", "f_Hz"), [("Wk", 4.0), ("Wk", 10.0), ("We", 1.0), ("We", 4.0)])
def test_sine_weighted_rms_equals_gain_over_sqrt2(name, f_Hz):
    dt = 0.002
    t = np.arange(0.0, 25.0, dt)
    x = np.sin(2 * math.pi * f_Hz * t)
    # 5 s settling (HP time constant ≈ 0.56 s) leaves 20 s = an integer number of periods.
    rms = comfort.weighted_rms(x, dt, name, settle_s=5.0)
    gain = float(comfort.weighting_frequency_response(name, f_Hz))
    assert rms == pytest.approx(gain / math.sqrt(2.0), rel=0.01)
