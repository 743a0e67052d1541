"""A real short GA run: lowers J, resumes exactly, and the ``evride optimize`` command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from evride import cycles
from evride.cli import main
from evride.optimize import CHECKPOINT_NAME, OptimizationResult, StudyEvaluator, optimize_controller
from evride.params import get_parameter_set

POP, GENS = 8, 4


@pytest.fixture(scope="module")
def evaluator() -> StudyEvaluator:
    return StudyEvaluator(cycles.load("udds").head(300.0), get_parameter_set("paper"), seed=1)


@pytest.fixture(scope="module")
def full(evaluator: StudyEvaluator) -> OptimizationResult:
    return optimize_controller(evaluator, evaluator.params, seed=5, progress=False,
                               generations=GENS, population=POP)


def test_short_ga_lowers_J_below_the_non_optimised_controller(full: OptimizationResult) -> None:
    ref = full.reference_terms
    # non-optimised: ride, travel and fade terms are 1 each; J_ref = 4 + SOC term
    for t in ("ride", "travel_front", "travel_rear", "qloss"):
        assert ref[t] == pytest.approx(1.0, rel=1e-12)
    soc = full.reference_metrics
    assert ref["J"] == pytest.approx(4.0 + (1 - soc["soc_end"]) / soc["soc_init"], rel=1e-12)
    assert full.best_J < ref["J"]
    assert not full.best_metrics["diverged"]
    assert full.history["n_evals"].iloc[-1] <= POP * GENS


def test_real_resume_equals_uninterrupted(evaluator: StudyEvaluator, full: OptimizationResult,
                                          tmp_path: Path) -> None:
    class Stop(Exception):
        pass

    def stop(rec):  # type: ignore[no-untyped-def]
        if rec.generation == 2:
            raise Stop

    with pytest.raises(Stop):
        optimize_controller(evaluator, evaluator.params, seed=5, progress=False,
                            generations=GENS, population=POP, out_dir=tmp_path, callback=stop)
    res = optimize_controller(evaluator, evaluator.params, seed=5, progress=False,
                              generations=GENS, population=POP, resume=tmp_path)
    np.testing.assert_array_equal(res.best_genes, full.best_genes)
    assert res.best_J == full.best_J
    assert res.best_terms == full.best_terms
    np.testing.assert_array_equal(res.final_population_J, full.final_population_J)


def test_cli_optimize_writes_result_and_refuses_a_mismatched_resume(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ga"
    args = ["optimize", "--cycle", "udds", "--duration", "60", "--generations", "2",
            "--population", "4", "--seed", "2", "--out", str(out)]
    assert main([*args, "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    data = {**obj["context"]["details"],
            "reference_terms": obj["results"][0]["objective_terms"],
            "best_terms": obj["results"][1]["objective_terms"]}
    assert data["best_J"] <= data["reference_terms"]["J"]
    assert set(data["best_terms"]) == {"ride", "travel_front", "travel_rear", "soc", "qloss", "J"}
    assert (out / CHECKPOINT_NAME).is_file() and (out / "result.json").is_file()
    assert OptimizationResult.load(out).best_J == data["best_J"]

    assert main(["optimize", "--cycle", "udds", "--duration", "60", "--generations", "2",
                 "--population", "4", "--seed", "3", "--resume", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "evride optimize: error: resume:" in err and "seed: checkpoint 2 vs now 3" in err

    # table output (resume of a finished run: nothing left to evaluate)
    assert main([*args[:-2], "--resume", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "best J" in text and "non-optimised vs optimised" in text
