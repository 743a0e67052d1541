"""``evride sensitivity`` end to end on a 60 s UDDS head (real kernel, tiny N)."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from evride.cli import main

ARGS = ["sensitivity", "--cycle", "udds", "--duration", "60", "--samples", "4", "--seed", "2",
        "--quiet"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sens") / "out"
    assert main([*ARGS, "--out", str(out)]) == 0
    return out


def test_files(run_dir):
    for name in ("sensitivity.csv", "sensitivity.json", "sensitivity.png", "memo/memo.json"):
        assert (run_dir / name).is_file(), name
    t = pd.read_csv(run_dir / "sensitivity.csv")
    assert set(t["group"]) == {"input1", "input2", "output"}
    assert set(t["output"]) == {"J", "ride", "travel_front", "travel_rear", "soc", "qloss"}
    assert {"S1", "S1_conf", "ST", "ST_conf"} <= set(t.columns)
    s = json.loads((run_dir / "sensitivity.json").read_text())
    assert s["n_evals"] == 4 * 5 and s["method"] == "sobol"


def test_resume_json(run_dir, capsys):
    capsys.readouterr()
    assert main([*ARGS, "--resume", str(run_dir), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)["context"]["details"]
    assert obj["n_reused"] == obj["n_evals"] + 1  # + the non-optimised reference


@pytest.mark.parametrize("extra, msg", [
    (["--samples", "0"], "must be an integer >= 1"),
    (["--method", "fast"], "invalid choice"),
    (["--input-pair", "nope"], "not known"),
])
def test_bad_input_one_line(extra, msg, capsys, tmp_path):
    with pytest.raises(SystemExit) as e:
        rc = main([*ARGS, *extra, "--out", str(tmp_path / "o")])
        raise SystemExit(rc)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert msg in err and len(err.splitlines()) == 1


def test_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main([*ARGS, "--out", str(f)]) == 2
    assert "existing file" in capsys.readouterr().err


def test_resume_other_settings(run_dir, capsys):
    args = [a if a != "4" else "8" for a in ARGS]
    assert main([*args, "--resume", str(run_dir)]) == 2
    assert "other settings" in capsys.readouterr().err
