"""``evride pareto`` end to end on a 20 s UDDS head (the real kernel, a tiny budget)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from evride import cycles
from evride.cli import main
from evride.config import load_config
from evride.simulation import Simulation

SEED = 2
HEAD_S = 20.0


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("pareto") / "out"
    rc = main(["pareto", "--cycle", "udds", "--duration", str(HEAD_S), "--population", "6",
               "--generations", "2", "--seed", str(SEED), "--quiet", "--out", str(out)])
    assert rc == 0
    return out


def test_outputs_written(run_dir):
    for name in ("front.csv", "front.parquet", "hypervolume.csv", "pareto.json",
                 "pareto_projections.png", "pareto_3d.png", "checkpoint.json",
                 "eq16/result.json"):
        assert (run_dir / name).is_file(), name
    assert (run_dir / "pareto_3d.png").read_bytes()[:4] == b"\x89PNG"
    s = json.loads((run_dir / "pareto.json").read_text())
    assert s["objectives"] == ["ride_index_m_s2", "max_travel_mm", "q_loss_pct"]
    assert s["hv_reference_point"] == [1.2, 1.2, 1.2]
    assert set(s["markers"]) == {"non_op", "passive", "skyhook", "eq16", "knee"}
    assert s["markers"]["non_op"]["objectives_norm"] == [1.0, 1.0, 1.0]
    assert len(s["history"]) == 2 and s["front_size"] >= 1
    hv = pd.read_csv(run_dir / "hypervolume.csv")
    assert list(hv["generation"]) == [1, 2] and (hv["hv_ref_q_loss_pct"] == 1.2).all()
    front = pd.read_csv(run_dir / "front.csv")
    pq = pd.read_parquet(run_dir / "front.parquet")
    assert list(front.columns) == list(pq.columns) and len(front) == s["front_size"]
    assert front["knee"].sum() == 1
    assert {"gene_0", "gene_14", "max_travel_mm", "ride_index_m_s2", "q_loss_pct",
            "actuator_energy_electric_J", "soc_end"} <= set(front.columns)


def test_every_front_point_reproduced_by_a_fresh_simulation(run_dir):
    front = pd.read_parquet(run_dir / "front.parquet")
    params = load_config(None)
    cycle = cycles.load("udds").head(HEAD_S)
    genes = front[[f"gene_{i}" for i in range(15)]].to_numpy()
    for i, g in enumerate(genes):
        m = Simulation(params, cycle, controller="fuzzy", genes=g, seed=SEED).run().metrics
        checked = 0
        for k, v in m.items():
            if k not in front.columns or isinstance(v, (bool, np.bool_)) or k == "diverged":
                continue
            a, b = float(front[k].iloc[i]), float(v)
            if math.isnan(b):
                assert math.isnan(a), k
            else:
                assert a == pytest.approx(b, rel=1e-9, abs=1e-12), (i, k, a, b)
            checked += 1
        assert checked >= 20
        assert front["max_travel_mm"].iloc[i] == max(m["max_travel_front_mm"],
                                                     m["max_travel_rear_mm"])


def test_json_and_resume_of_finished_run(run_dir, capsys):
    rc = main(["pareto", "--cycle", "udds", "--duration", str(HEAD_S), "--population", "6",
               "--generations", "2", "--seed", str(SEED), "--resume", str(run_dir), "--json"])
    assert rc == 0
    obj = json.loads(capsys.readouterr().out)["context"]["details"]
    s = json.loads((run_dir / "pareto.json").read_text())
    assert obj["hypervolume"] == [r["hypervolume"] for r in s["history"]]
    assert obj["front_size"] == s["front_size"] and obj["knee"]["genes"] == s["knee"]["genes"]


@pytest.mark.parametrize("extra, text", [
    (["--objectives", "ride_index_m_s2", "comfort"], "unknown objective"),
    (["--objectives", "ride_index_m_s2"], "at least 2 objectives"),
    (["--algorithm", "moead"], "unknown algorithm"),
    (["--objectives", "q_loss_pct", "q_loss_pct"], "twice"),
])
def test_bad_inputs_one_line_exit_2(tmp_path, capsys, extra, text):
    rc = main(["pareto", "--cycle", "udds", "--duration", "5", "--out",
               str(tmp_path / "o"), *extra])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("evride pareto: error:") and text in err
    assert not (tmp_path / "o").exists()
