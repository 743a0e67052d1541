"""Bundled drive cycles against PROVENANCE.md, and CSV loading."""

from __future__ import annotations

import numpy as np
import pytest

from evride import cycles
from evride.errors import DataError

# PROVENANCE.md verification table: duration s, max km/h, trapezoidal distance km,
# idle s (v < 0.1 km/h at both ends of a 1 s step), stops
PROVENANCE = {
    "udds": (1369.0, 91.2498048, 11.9902, 241.0, 17),
    "nedc": (1180.0, 120.0, 11.0132, 280.0, 13),
    "wltc3b": (1800.0, 131.3, 23.2663, 226.0, 8),
}


@pytest.mark.parametrize("name", list(PROVENANCE))
def test_bundled_cycle_statistics(name):
    duration, vmax, dist, idle, stops = PROVENANCE[name]
    st = cycles.load(name).stats()
    assert st.duration_s == duration
    assert st.max_speed_kmh == pytest.approx(vmax, abs=1e-9)
    assert st.distance_km == pytest.approx(dist, rel=0.005)
    assert st.distance_km == pytest.approx(dist, abs=6e-5)   # the table's 4 decimals
    assert st.idle_time_s == idle
    assert st.n_stops == stops


@pytest.mark.parametrize(("alias", "canonical"), [
    ("UDDS", "udds"), ("FTP72", "udds"), ("la4", "udds"), ("Nedc", "nedc"),
    ("WLTC3", "wltc3b"), ("wltp", "wltc3b"), ("WLTP3", "wltc3b"), ("wltc3b", "wltc3b"),
])
def test_aliases_case_insensitive(alias, canonical):
    assert cycles.load(alias).name == canonical


@pytest.mark.parametrize(("header", "factor"), [
    ("time_s,speed_kmh", 1 / 3.6), ("time,speed [m/s]", 1.0), ("t,speed_mph", 0.44704),
    ("time_s,speed (km/h)", 1 / 3.6),
])
def test_csv_units_from_header(tmp_path, header, factor):
    f = tmp_path / "c.csv"
    f.write_text(f"# my cycle\n{header}\n0,0\n1,10\n2,20\n")
    c = cycles.load(str(f))
    assert c.speed_m_per_s == pytest.approx(np.array([0.0, 10.0, 20.0]) * factor, rel=1e-12)
    assert c.name == "c"
    assert c.distance_m[-1] == pytest.approx(20.0 * factor, rel=1e-12)


def test_csv_time_shifted_to_zero(tmp_path):
    f = tmp_path / "shift.csv"
    f.write_text("time_s,speed_m/s\n10,1\n11,2\n")
    assert cycles.load(f).time_s == pytest.approx([0.0, 1.0])


@pytest.mark.parametrize(("body", "match"), [
    ("time_s,speed_kmh\n0,0\n2,1\n1,2\n", "strictly increasing"),
    ("time_s,speed_kmh\n0,0\n1,nan\n", "'nan'"),
    ("time_s,speed_kmh\n0,0\n1,-3\n", "'-3'"),
    ("time_s,distance_m\n0,0\n1,2\n", "no speed column"),
    ("", "empty file"),
    ("time_s,speed\n0,0\n1,2\n", "speed unit"),
])
def test_malformed_csv(tmp_path, body, match):
    f = tmp_path / "bad.csv"
    f.write_text(body)
    with pytest.raises(DataError, match=match):
        cycles.load(str(f))


def test_unknown_name_lists_allowed():
    with pytest.raises(DataError, match=r"unknown cycle 'udsd' \(did you mean udds"):
        cycles.load("udsd")
