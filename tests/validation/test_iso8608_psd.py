"""Generated ISO 8608 road profiles against the standard's PSD (docs/model_facts.md §2).

Tolerance policy
----------------
* Variance vs ∫Gd(n)dn over the band: 3 % (brief). The random-phase harmonic method with
  bin-integrated powers makes it exact for every realisation; 3 % would still catch a wrong
  one-/two-sided convention (factor 2) or a wrong amplitude (factor √2).
* Welch PSD vs Gd(n): 5 %, for the mean over ±12 % in n around each checked frequency. With
  fixed amplitudes and random phases there is no χ² scatter of the periodogram; what is left is
  the interference of the harmonics inside one Welch bin, averaged over ~100 segments × several
  bins (observed ≤ 1.3 % for n ≥ 0.1 cycles/m over 8 seeds). Hann-window leakage of the n⁻²
  spectrum is negligible inside the band, so frequencies near the band edges are not checked.
* Left/right correlation: the tracks are independent; one 20 km realisation of a spectrum
  dominated by its lowest harmonics has sd(ρ) ≈ 0.04, so the mean over 8 seeds is checked
  against |ρ| < 0.05 (≈ 3.5 sd) and every seed against |ρ| < 0.15.
* σ_z per class vs the docs/model_facts.md table (0.011–2.83 cycles/m): 3 % (table rounded to 0.1 mm).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal
import scipy.stats

from evride import road
from evride.params.road import RoadParams

SEEDS = range(8)
LENGTH_M = 20_000.0


@pytest.fixture(scope="module")
def class_c_profiles() -> list[road.RoadProfile]:
    params = RoadParams(iso_class="C")
    return [road.iso8608_profile(LENGTH_M, params, np.random.default_rng(s)) for s in SEEDS]


def test_variance_equals_psd_integral(class_c_profiles):
    params = RoadParams(iso_class="C")
    g0 = 256e-6  # ISO 8608 class C geometric mean Gd(n0), m³
    expected = g0 * 0.1**2 * (1 / 0.01 - 1 / 10.0)  # ∫ Gd dn for w = 2, closed form
    assert road.iso8608_variance_m2(params) == pytest.approx(expected, rel=1e-12)
    for p in class_c_profiles:
        for z in (p.left_m, p.right_m):
            assert np.mean(z**2) == pytest.approx(expected, rel=0.03)
            assert abs(np.mean(z)) < 1e-3 * math.sqrt(expected)  # no DC component


@pytest.mark.parametrize("n_cycles_per_m", [0.1, 0.3, 1.0, 3.0, 6.0])
def test_welch_psd_matches_gd(class_c_profiles, n_cycles_per_m):
    g0 = road.gd_n0_m3("C")
    for p in class_c_profiles[:4]:
        for z in (p.left_m, p.right_m):
            f, pxx = scipy.signal.welch(z, fs=1.0 / p.spacing_m, nperseg=4096)
            sel = (f > n_cycles_per_m / 1.12) & (f < n_cycles_per_m * 1.12)
            ratio = np.mean(pxx[sel]) / np.mean(road.iso8608_psd(f[sel], g0))
            assert ratio == pytest.approx(1.0, abs=0.05)


def test_left_right_uncorrelated(class_c_profiles):
    rho = np.array([np.corrcoef(p.left_m, p.right_m)[0, 1] for p in class_c_profiles])
    assert abs(np.mean(rho)) < 0.05
    assert np.max(np.abs(rho)) < 0.15


def test_profile_is_close_to_gaussian(class_c_profiles):
    # Many independent random-phase harmonics: kurtosis ≈ 3, skewness ≈ 0 (ISO 8608 roads are
    # modelled as Gaussian processes).
    z = np.concatenate([p.left_m for p in class_c_profiles])
    assert scipy.stats.kurtosis(z, fisher=False) == pytest.approx(3.0, abs=0.3)
    assert abs(scipy.stats.skew(z)) < 0.2


@pytest.mark.parametrize(
    ("iso_class", "sigma_mm"),
    [("A", 3.8), ("B", 7.6), ("C", 15.2), ("D", 30.5), ("E", 60.9), ("H", 487.2)],
)
def test_sigma_z_matches_model_facts_table(iso_class, sigma_mm):
    params = RoadParams(iso_class=iso_class, n_min_cycles_per_m=0.011, n_max_cycles_per_m=2.83)
    assert 1000 * math.sqrt(road.iso8608_variance_m2(params)) == pytest.approx(sigma_mm, rel=0.03)
    if iso_class == "B":
        p = road.iso8608_profile(5_000.0, params, np.random.default_rng(11))
        assert 1000 * np.std(p.left_m) == pytest.approx(7.6, rel=0.03)
        assert 1000 * np.std(p.right_m) == pytest.approx(7.6, rel=0.03)
