"""TOML config files: overrides, key-path errors, round trip."""

from __future__ import annotations

import pytest

from evride.config import dump_toml, load_config
from evride.errors import ConfigError
from evride.params import get_parameter_set


def _write(tmp_path, text):
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


def test_override_changes_only_named_keys(tmp_path):
    p = load_config(_write(tmp_path, '[road]\niso_class = "B"\n[suspension]\nsprung_mass_kg = 1400\n'))
    assert p.road.iso_class == "B"
    assert p.suspension.sprung_mass_kg == 1400.0
    assert isinstance(p.suspension.sprung_mass_kg, float)
    ref = get_parameter_set("paper")
    assert p.vehicle == ref.vehicle and p.battery == ref.battery


def test_full_dump_round_trips_exactly(tmp_path):
    ref = get_parameter_set("paper")
    p = load_config(_write(tmp_path, dump_toml(ref)))
    assert p == ref


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[suspension]\nsprung_mas_kg = 1.0\n", r"unknown key suspension\.sprung_mas_kg \(did you mean 'sprung_mass_kg'\?\)"),
        ("[suspensions]\nx = 1\n", r"unknown section \[suspensions\]"),
        ("[vehicle]\nmass_kg = -3.0\n", r"vehicle\.mass_kg.*must be > 0"),
        ('[vehicle]\nmass_kg = "heavy"\n', r"vehicle\.mass_kg: invalid value 'heavy'"),
        ("[road]\niso_class = 3\n", r"road\.iso_class: invalid value 3"),
        ("[vehicle\nmass_kg = 1\n", r"is not valid TOML"),
        ('base = "nope"\n', r"base: unknown parameter set 'nope'"),
    ],
)
def test_bad_config_names_the_key_path(tmp_path, text, match):
    with pytest.raises(ConfigError, match=match):
        load_config(_write(tmp_path, text))


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "missing.toml")
