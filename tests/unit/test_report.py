"""Unit tests of evride.report: Table 5 from a synthetic summary, folder checks, CLI errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from evride import report
from evride.cli import main
from evride.errors import DataError


def _metrics(scale: float) -> dict[str, float]:
    return {"ride_index_m_s2": 0.4 * scale, "max_travel_front_mm": 20.0 * scale,
            "max_travel_rear_mm": 18.0 * scale, "q_loss_pct": 0.011 * scale,
            "avg_power_consumed_w": 100.0 * scale, "avg_power_regenerated_w": 80.0 * scale,
            "net_battery_energy_kwh": 1.2, "wh_per_km": 100.0, "soc_end": 0.85, "soc_init": 0.9,
            "km_to_80pct_soh": 5.0e5 / scale}


def _summary(cycles=("udds", "nedc")) -> dict:
    res = {}
    for c in cycles:
        runs = {k: {"metrics": _metrics(s), "objective": {"J": 4.0 * s}}
                for k, s in (("passive", 1.5), ("skyhook", 1.2), ("non_op", 1.0), ("op", 0.9))}
        res[c] = {"cycle": {"duration_s": 1000.0, "distance_km": 10.0}, "runs": runs,
                  "ga": {"best_J": 3.6, "mean_J": 3.65, "n_generations": 3, "n_evals": 30}}
    return {"format": report.SUMMARY_FORMAT, "format_version": report.SUMMARY_FORMAT_VERSION,
            "evride_version": "0", "seed": 1, "quick": True, "cycles": list(cycles),
            "settings": {"ga": {"population": 10, "generations": 3}}, "results": res}


def test_table5_frame_rows_columns_and_paper_values():
    df = report.table5_frame(_summary())
    assert list(df.columns) == list(report.TABLE5_COLUMNS)
    assert len(df) == 2 * len(report.TABLE5_ROWS)
    udds = df[df.cycle == "udds"].set_index("row")
    assert udds.loc["ride_index", "non_op"] == pytest.approx(0.4)
    assert udds.loc["ride_index", "change_pct"] == pytest.approx(-10.0)
    assert udds.loc["best_J", "op"] == 3.6  # the GA's best, not the run's J
    assert udds.loc["best_J", "passive"] == 6.0
    assert math.isnan(udds.loc["mean_J", "non_op"]) and udds.loc["mean_J", "op"] == 3.65
    assert udds.loc["soc_end", "op"] == pytest.approx(85.0)  # fraction shown in %
    # the paper's column, verbatim (Table 5: UDDS RI 0.03709 -> 0.03628)
    assert udds.loc["ride_index", "paper_non_op"] == 0.03709
    assert udds.loc["ride_index", "paper_op"] == 0.03628
    nedc = df[df.cycle == "nedc"].set_index("row")
    assert nedc.loc["travel_front", "paper_change_pct"] == pytest.approx(-60.12, abs=0.01)
    assert math.isnan(nedc.loc["net_energy", "paper_op"])  # not in the paper


def test_paper_table_is_the_published_one():
    p = report.PAPER_TABLE5
    assert p["nedc"]["power_consumed"] == ("251", "175.8")
    assert p["wltc3b"]["power_regenerated"] == ("250.1", "255.23")
    assert p["udds"]["best_J"] == ("-", "2.64913")
    assert {k for v in p.values() for k in v} <= {r.key for r in report.TABLE5_ROWS}


def test_markdown_is_deterministic_and_has_one_table_per_cycle():
    s = _summary()
    md = report.table5_markdown(s)
    assert md == report.table5_markdown(json.loads(json.dumps(s)))
    assert md.count("| Quantity |") == 2
    assert "## UDDS" in md and "## NEDC" in md
    assert "| 0.03709 | 0.03628 |" in md


def test_write_report_tables_only(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps(_summary()))
    files = report.write_report(tmp_path, figures=False)
    assert {f.name for f in files} == {"table5.csv", "table5.md"}
    df = pd.read_csv(tmp_path / "table5.csv")
    assert np.isfinite(df[["passive", "skyhook", "non_op"]].drop(
        index=df.index[df.row == "mean_J"]).to_numpy()).all()
    assert not list(tmp_path.glob(".*"))  # no staging folder left behind


@pytest.mark.parametrize(("content", "match"), [
    (None, "no summary.json"), ("{not json", "not valid JSON"),
    ('{"format": "x"}', "not an evride"),
])
def test_load_summary_errors(tmp_path, content, match):
    if content is not None:
        (tmp_path / "summary.json").write_text(content)
    with pytest.raises(DataError, match=match):
        report.load_summary(tmp_path)


def test_missing_listed_file_is_a_data_error(tmp_path):
    s = _summary(("udds",))
    s["results"]["udds"]["ga"]["default_breakpoints"] = [[-0.75, -0.5, 0, 0.5, 0.75]] * 3
    s["results"]["udds"]["files"] = {"ride": {"passive": "udds/runs/passive_ride.parquet"}}
    (tmp_path / "summary.json").write_text(json.dumps(s))
    with pytest.raises(DataError, match=r"passive_ride\.parquet"):
        report.write_report(tmp_path)
    assert not (tmp_path / "table5.md").exists()  # nothing half-written


def test_cli_report_bad_dir_exit_2(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0]
