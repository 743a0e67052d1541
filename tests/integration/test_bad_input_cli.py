"""Bad input → one line on stderr naming the value, exit code 2, no traceback, no files."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from evride.cli import main

GOOD_HEADER = "time_s,speed_kmh\n"


def _run(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse errors exit from inside the parser
        return int(exc.code)


def _write(tmp_path: Path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


CASES = {
    "unknown cycle": (lambda d: ["--cycle", "udsd"], "'udsd'"),
    "decreasing time": (
        lambda d: ["--cycle", _write(d, "dec.csv", GOOD_HEADER + "0,0\n2,5\n1,6\n")], "time 1 s"),
    "nan speed": (lambda d: ["--cycle", _write(d, "nan.csv", GOOD_HEADER + "0,0\n1,nan\n")],
                  "'nan'"),
    "negative speed": (lambda d: ["--cycle", _write(d, "neg.csv", GOOD_HEADER + "0,0\n1,-4\n")],
                       "'-4'"),
    "missing column": (lambda d: ["--cycle", _write(d, "col.csv", "time_s\n0\n1\n")],
                       "no speed column"),
    "empty file": (lambda d: ["--cycle", _write(d, "empty.csv", "")], "empty file"),
    "unknown toml key": (
        lambda d: ["--config", _write(d, "k.toml", "[vehicle]\nmasss_kg = 1200.0\n")],
        "vehicle.masss_kg"),
    "negative mass": (lambda d: ["--config", _write(d, "m.toml", "[vehicle]\nmass_kg = -5.0\n")],
                      "mass_kg=-5.0"),
    "bad toml syntax": (lambda d: ["--config", _write(d, "s.toml", "[vehicle\nmass_kg = 1\n")],
                        "not valid TOML"),
    "soc0 out of range": (lambda d: ["--soc0", "1.5"], "'1.5'"),
    "soc0 outside window": (lambda d: ["--soc0", "0.1", "--config",
                                       _write(d, "w.toml", "[battery]\nsoc_min = 0.2\n")],
                            "--soc0 0.1"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_one_line_exit_2_no_files(case, tmp_path, capsys):
    make_args, needle = CASES[case]
    inputs = tmp_path / "in"
    inputs.mkdir()
    out = tmp_path / "out"
    rc = _run(["drive", *make_args(inputs), "--out", str(out)])
    captured = capsys.readouterr()
    assert rc == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert needle in lines[0]
    assert "Traceback" not in captured.err + captured.out
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in"]   # no staging left-overs


def test_installed_script_subprocess(tmp_path):
    exe = shutil.which("evride", path=str(Path(sys.executable).parent)) or shutil.which("evride")
    assert exe is not None, "the evride console script is not installed"
    bad = tmp_path / "bad.csv"
    bad.write_text(GOOD_HEADER + "0,0\n1,-2\n")
    proc = subprocess.run([exe, "drive", "--cycle", str(bad), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "'-2'" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()
