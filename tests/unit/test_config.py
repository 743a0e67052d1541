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


# --- strict types (issue 14): no silent bool/str <-> number conversions -----------------

@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[battery]\nsoc_init = true\n", r"battery\.soc_init: invalid value True .*boolean"),
        ('[vehicle]\nmass_kg = "1144"\n', r"vehicle\.mass_kg: invalid value '1144' .*quotes"),
        ("[motor]\nregenerative_braking = 1\n", r"motor\.regenerative_braking: .*true or false"),
        ("[motor]\nregenerative_braking = 1.0\n", r"motor\.regenerative_braking"),
        ('[motor]\nregenerative_braking = "yes"\n', r"motor\.regenerative_braking"),
        ("[battery]\nn_series_cells = 114.0\n", r"battery\.n_series_cells: invalid value 114\.0"),
        ("[battery]\nn_series_cells = false\n", r"battery\.n_series_cells: .*boolean"),
        ("[vehicle]\nmass_kg = [1144.0]\n", r"vehicle\.mass_kg: invalid value \[1144\.0\]"),
        ("[control]\nfuzzy_mf_input1 = [true, 0.5]\n", r"control\.fuzzy_mf_input1"),
        ('[control]\nfuzzy_mf_input1 = ["-1", "0"]\n', r"control\.fuzzy_mf_input1"),
    ],
)
def test_strict_types(tmp_path, text, match):
    with pytest.raises(ConfigError, match=match):
        load_config(_write(tmp_path, text))


def test_integers_still_accepted_as_floats_and_arrays_as_tuples(tmp_path):
    ref = get_parameter_set("paper").control.fuzzy_mf_input1
    arr = ", ".join(repr(float(x)) for x in ref)
    p = load_config(_write(tmp_path, f"[vehicle]\nmass_kg = 1144\n[control]\n"
                                     f"fuzzy_mf_input1 = [{arr}]\n"
                                     "[motor]\nregenerative_braking = false\n"))
    assert p.vehicle.mass_kg == 1144.0 and isinstance(p.vehicle.mass_kg, float)
    assert p.control.fuzzy_mf_input1 == tuple(ref)
    assert p.motor.regenerative_braking is False


@pytest.mark.parametrize("data", [b"\x89PNG\r\n\x1a\n\x00\xff\xfe", "# caf\xe9\n".encode("latin-1"),
                                  b"\xff\xfe[\x00v\x00"])
def test_binary_or_non_utf8_is_one_line_config_error(tmp_path, data):
    p = tmp_path / "b.toml"
    p.write_bytes(data)
    with pytest.raises(ConfigError, match="is not UTF-8 text") as info:
        load_config(p)
    assert "\n" not in str(info.value)


def test_folder_is_config_error(tmp_path):
    with pytest.raises(ConfigError, match="is a folder"):
        load_config(tmp_path)
