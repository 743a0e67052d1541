"""Issue 12 figures: transmissibility vs the time-domain kernel, PSD, bump/pothole, Result and
DriveCycle conveniences."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from evride import Simulation, cycles, get_parameter_set
from evride.manoeuvres import (
    BUMP,
    POTHOLE,
    Bump,
    bump_inputs,
    run_manoeuvre,
    time_domain_gain,
    transmissibility,
    weighted_psd,
)

PAPER = get_parameter_set("paper")


@pytest.mark.parametrize("controller", ["passive", "skyhook", "lqr"])
def test_theory_matches_the_kernel_at_three_frequencies(controller):
    for f in (1.0, 4.0, 12.0):
        th = transmissibility(PAPER, controller, [f])
        td = time_domain_gain(PAPER, controller, f)
        for key in ("a_body_z", "travel_FL", "tyre_load_FL"):
            assert td[key] == pytest.approx(th[key][0], rel=0.03), (controller, f, key)


def test_transmissibility_shape_and_fuzzy_has_no_theory():
    f = np.logspace(np.log10(0.5), np.log10(30), 50)
    t = transmissibility(PAPER, "passive", f)
    assert t["a_body_z"].shape == (50,) and np.all(t["a_body_z"] > 0)
    with pytest.raises(Exception, match="no linear theory"):
        transmissibility(PAPER, "fuzzy", f)


def test_bump_and_pothole_inputs():
    _t, z, v = bump_inputs(PAPER, BUMP)
    assert v == pytest.approx(30 / 3.6) and z.max() == pytest.approx(0.1, abs=2e-3)
    assert np.all(z[:, 2:].max(axis=0) > 0.09)  # the rear axle sees it too
    _, zp, _ = bump_inputs(PAPER, POTHOLE)
    assert zp.min() == pytest.approx(-0.05, abs=2e-3)
    _, zl, _ = bump_inputs(PAPER, Bump(0.1, 0.5, tracks="left"))
    assert zl[:, 0].max() > 0.09 and zl[:, 1].max() == 0.0  # one track only
    run = run_manoeuvre(PAPER, "skyhook", BUMP)
    assert np.isfinite(run["a_body_z_m_s2"]).all() and np.abs(run["a_body_z_m_s2"]).max() > 0.5


def test_result_repr_summary_plot_and_psd():
    res = Simulation(PAPER, cycles.load("nedc").head(30), controller="skyhook").run()
    text = repr(res)
    assert "skyhook" in text and "RI=" in text and len(text) < 300 and "array" not in text
    s = res.summary()
    assert s.loc["ride_index_m_s2", "unit"] == "m/s²"
    axs = res.plot()
    assert len(axs) == 4 and axs[0].get_ylabel() == "m/s²" and axs[-1].get_ylabel() == "-"
    ax = res.plot(["soc"])
    assert ax.get_ylabel() == "-"
    psd = weighted_psd(res.ride)
    f, p = psd["aw_body_z_m_s2"]
    assert f.size == p.size and p.max() > 0


def test_drive_cycle_conveniences():
    c = cycles.load("udds")
    assert repr(c).startswith("DriveCycle(name='udds'") and len(repr(c)) < 200
    df = c.to_dataframe()
    assert list(df.columns)[:2] == ["time_s", "speed_kmh"] and len(df) == len(c)
    assert c.summary()["duration_s"] == 1369
    ax = c.plot()
    assert ax.get_ylabel() == "speed (km/h)"


def test_simulate_figures_writes_pngs(tmp_path, capsys):
    from evride.cli import main

    out = tmp_path / "figs"
    assert main(["simulate", "--cycle", "nedc", "--duration", "20", "--controller", "passive",
                 "fuzzy", "--figures", "--out", str(out), "--quiet"]) == 0
    names = {p.name for p in out.iterdir()}
    for n in ("transmissibility.png", "bump.png", "pothole.png", "psd_nedc-head20s.png",
              "nedc-head20s_fuzzy_time.png", "nedc-head20s_fuzzy_ride.parquet"):
        assert n in names, n
