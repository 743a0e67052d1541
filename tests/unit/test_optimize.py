"""GA loop, checkpoints and exact resume, on a fast fake evaluator (no kernel)."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from evride.errors import DataError, ParameterError
from evride.optimize import (
    CHECKPOINT_NAME,
    Checkpoint,
    ControllerTuningProblem,
    GenerationRecord,
    InProcessExecutor,
    OptimizationResult,
    concat_metrics,
    optimize_controller,
)
from evride.optimize.progress import NullProgress, RichProgress, make_progress
from evride.params import Parameters

N_GENES = 15
TARGET = np.linspace(-0.6, 0.6, N_GENES)


class FakeEvaluator:
    """A smooth function of the genes with the metric keys the objective reads.

    Minimum of the ride/travel/fade terms at ``TARGET``; candidates with gene 0 > 0.97 "diverge".
    """

    def __init__(self, tag: str = "fake") -> None:
        self.tag = tag
        self.calls: list[int] = []

    def gene_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return -np.ones(N_GENES), np.ones(N_GENES)

    def default_genes(self) -> np.ndarray:
        return np.zeros(N_GENES)

    def fingerprint(self) -> str:
        return self.tag

    def evaluate_genes(self, genes: np.ndarray) -> dict[str, np.ndarray]:
        g = np.atleast_2d(genes)
        self.calls.append(g.shape[0])
        d2 = np.sum((g - TARGET) ** 2, axis=1)
        diverged = g[:, 0] > 0.97
        return {
            "ride_index_m_s2": 0.03 * (1.0 + d2) + np.where(diverged, np.nan, 0.0),
            "max_travel_front_mm": 50.0 + 10.0 * np.sum(np.abs(g - TARGET), axis=1),
            "max_travel_rear_mm": 60.0 + 5.0 * d2,
            "soc_init": np.full(g.shape[0], 0.9),
            "soc_end": 0.8 - 0.001 * np.sum(g**2, axis=1),
            "q_loss_pct": 0.01 * (1.0 + 0.2 * d2),
            "diverged": diverged,
        }


def _params(**opt: object) -> Parameters:
    base = {"population_size": 10, "generations": 6, "stall_generations": 50}
    base.update(opt)
    return Parameters().replace(optimizer=base)


def _same(a: OptimizationResult, b: OptimizationResult) -> None:
    np.testing.assert_array_equal(a.best_genes, b.best_genes)
    assert a.best_J == b.best_J
    assert a.best_terms == b.best_terms
    np.testing.assert_array_equal(a.final_population_genes, b.final_population_genes)
    np.testing.assert_array_equal(a.final_population_J, b.final_population_J)
    cols = ["generation", "best_J", "mean_J", "n_evals"]
    assert a.history[cols].equals(b.history[cols])


def test_ga_improves_on_the_reference_and_reports_history(tmp_path: Path) -> None:
    ev = FakeEvaluator()
    res = optimize_controller(ev, _params(), seed=3, progress=False, out_dir=tmp_path)
    ref_J = res.reference_terms["J"]
    # non-optimised controller: ride, travel and fade terms are 1 each, plus the SOC term
    assert ref_J == pytest.approx(4.0 + 0.2 / 0.9, rel=1e-12)
    assert res.best_J < ref_J
    assert res.best_terms["J"] == res.best_J == res.best_metrics["objective"]
    terms = sum(res.best_terms[k] for k in ("ride", "travel_front", "travel_rear", "soc", "qloss"))
    assert terms == pytest.approx(res.best_J, rel=1e-14)
    h = res.history
    assert list(h.columns) == ["generation", "best_J", "mean_J", "n_evals", "elapsed_s",
                               "evals_per_s"]
    assert h["generation"].tolist() == list(range(1, 7))
    assert np.all(np.diff(h["best_J"]) <= 0)  # elitist survival
    assert np.all(h["mean_J"] >= h["best_J"])
    # first call is the reference (1 candidate), then one batched call per generation
    assert ev.calls[0] == 1 and ev.calls[1] == 10 and len(ev.calls) == 1 + 6
    assert h["n_evals"].iloc[-1] == sum(ev.calls[1:])
    assert res.final_population_genes.shape == (10, N_GENES)
    assert np.all(np.diff(res.final_population_J) >= 0)
    assert res.stop_reason == "generations"
    assert (tmp_path / CHECKPOINT_NAME).is_file() and (tmp_path / "history.csv").is_file()


def test_default_genes_are_in_the_initial_population() -> None:
    ev = FakeEvaluator()
    res = optimize_controller(ev, _params(), seed=1, progress=False, generations=1)
    # with one generation the population is the initial sample: the default row is in it
    assert np.any(np.all(res.final_population_genes == 0.0, axis=1))
    assert res.best_J <= res.reference_terms["J"]


def test_same_seed_same_result_other_seed_other_result() -> None:
    a = optimize_controller(FakeEvaluator(), _params(), seed=7, progress=False)
    b = optimize_controller(FakeEvaluator(), _params(), seed=7, progress=False)
    c = optimize_controller(FakeEvaluator(), _params(), seed=8, progress=False)
    _same(a, b)
    assert not np.array_equal(a.final_population_genes, c.final_population_genes)


class _Interrupt(Exception):
    pass


@pytest.mark.parametrize("stop_after", [1, 3])
def test_resume_equals_uninterrupted_bit_for_bit(tmp_path: Path, stop_after: int) -> None:
    full = optimize_controller(FakeEvaluator(), _params(), seed=11, progress=False)

    def interrupt(rec: GenerationRecord) -> None:
        if rec.generation == stop_after:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        optimize_controller(FakeEvaluator(), _params(), seed=11, progress=False,
                            out_dir=tmp_path, callback=interrupt)
    assert Checkpoint.load(tmp_path).generation == stop_after
    ev = FakeEvaluator()
    resumed = optimize_controller(ev, _params(), seed=11, progress=False, resume=tmp_path)
    _same(full, resumed)
    # the resume evaluated only the remaining generations (no reference re-evaluation)
    assert len(ev.calls) == 6 - stop_after
    # and the saved result is the same as the returned one
    loaded = OptimizationResult.load(tmp_path)
    _same(full, loaded)
    assert loaded.reference == full.reference


def test_resume_can_extend_the_budget_exactly(tmp_path: Path) -> None:
    long = optimize_controller(FakeEvaluator(), _params(), seed=5, progress=False,
                               generations=6)
    optimize_controller(FakeEvaluator(), _params(), seed=5, progress=False, generations=4,
                        out_dir=tmp_path)
    ext = optimize_controller(FakeEvaluator(), _params(), seed=5, progress=False,
                              generations=6, resume=tmp_path)
    _same(long, ext)


def test_resume_with_other_settings_is_refused(tmp_path: Path) -> None:
    optimize_controller(FakeEvaluator(), _params(), seed=2, progress=False, generations=2,
                        out_dir=tmp_path)
    with pytest.raises(ParameterError, match=r"other settings \(seed: checkpoint 2 vs now 3\)"):
        optimize_controller(FakeEvaluator(), _params(), seed=3, progress=False, resume=tmp_path)
    with pytest.raises(ParameterError, match="population_size: checkpoint 10 vs now 12"):
        optimize_controller(FakeEvaluator(), _params(), seed=2, progress=False, population=12,
                            resume=tmp_path)
    with pytest.raises(ParameterError, match="model parameters, cycle or road differ"):
        optimize_controller(FakeEvaluator("other"), _params(), seed=2, progress=False,
                            resume=tmp_path)
    with pytest.raises(ParameterError, match="objective"):
        optimize_controller(FakeEvaluator(), _params().replace(objective={"w_ride": 2.0}),
                            seed=2, progress=False, resume=tmp_path)


def test_bad_arguments_raise_clear_errors(tmp_path: Path) -> None:
    ev = FakeEvaluator()
    with pytest.raises(ParameterError, match=r"generations=0 must be an integer >= 1"):
        optimize_controller(ev, _params(), generations=0, progress=False)
    with pytest.raises(ParameterError, match=r"population=1 must be an integer >= 2"):
        optimize_controller(ev, _params(), population=1, progress=False)
    with pytest.raises(ParameterError, match=r"seed=-1 must be an integer >= 0"):
        optimize_controller(ev, _params(), seed=-1, progress=False)
    with pytest.raises(ParameterError, match="no checkpoint at"):
        optimize_controller(ev, _params(), resume=tmp_path / "nowhere", progress=False)
    (tmp_path / CHECKPOINT_NAME).write_text("{not json")
    with pytest.raises(DataError, match="not a readable checkpoint"):
        optimize_controller(ev, _params(), resume=tmp_path, progress=False)
    (tmp_path / CHECKPOINT_NAME).write_text(json.dumps({"format": "other"}))
    with pytest.raises(DataError, match="not an evride optimisation checkpoint"):
        optimize_controller(ev, _params(), resume=tmp_path, progress=False)
    with pytest.raises(ParameterError, match=r"progress=.* must be True, False, None"):
        make_progress("yes")  # type: ignore[arg-type]


def test_stall_criterion_stops_early() -> None:
    # tolerance 1.0 = any improvement below 100 % counts as a stall
    res = optimize_controller(FakeEvaluator(), _params(stall_generations=2, stall_tolerance=1.0),
                              seed=1, progress=False, generations=20)
    assert res.stop_reason == "stall"
    assert len(res.history) == 3


def test_diverged_candidates_get_the_penalty_not_a_crash() -> None:
    ev = FakeEvaluator()
    ex = InProcessExecutor(ev)
    base = optimize_controller(ev, _params(), seed=1, progress=False, generations=1)
    prob = ControllerTuningProblem(ex, base.reference, Parameters().objective,
                                   *ev.gene_bounds())
    X = np.zeros((3, N_GENES))
    X[1, 0] = 0.99
    out = prob.evaluate(X, return_as_dictionary=True)
    assert out["F"][1, 0] == Parameters().objective.divergence_penalty
    assert np.isfinite(out["F"]).all()
    assert out["term:diverged"].tolist() == [0.0, 1.0, 0.0]


def test_problem_and_executor_are_picklable() -> None:
    ev = FakeEvaluator()
    res = optimize_controller(ev, _params(), seed=1, progress=False, generations=1)
    prob = ControllerTuningProblem(InProcessExecutor(ev), res.reference, Parameters().objective,
                                   *ev.gene_bounds())
    clone = pickle.loads(pickle.dumps(prob))
    X = np.random.default_rng(0).uniform(-1, 1, (4, N_GENES))
    np.testing.assert_array_equal(clone.evaluate(X), prob.evaluate(X))


def test_concat_metrics_and_executor_checks() -> None:
    a = {"x": np.array([1.0]), "y": np.array([True])}
    b = {"x": np.array([2.0, 3.0]), "y": np.array([False, True])}
    c = concat_metrics([a, b])
    assert c["x"].tolist() == [1.0, 2.0, 3.0] and c["y"].tolist() == [True, False, True]
    with pytest.raises(ParameterError, match="chunk 1 has keys"):
        concat_metrics([a, {"x": np.array([1.0])}])
    with pytest.raises(ParameterError, match="has no evaluate_genes"):
        InProcessExecutor(object())  # type: ignore[arg-type]


def test_progress_is_silent_off_a_terminal_and_reporters_receive_records() -> None:
    class NotTTY:
        def isatty(self) -> bool:
            return False

    class TTY:
        def isatty(self) -> bool:
            return True

    assert isinstance(make_progress(True, stream=NotTTY()), NullProgress)
    assert isinstance(make_progress(None, stream=NotTTY()), NullProgress)
    assert isinstance(make_progress(True, stream=TTY()), RichProgress)
    assert isinstance(make_progress(False, stream=TTY()), NullProgress)

    class Recorder:
        def __init__(self) -> None:
            self.events: list[object] = []

        def start(self, total_generations: int, completed: int) -> None:
            self.events.append(("start", total_generations, completed))

        def update(self, record: GenerationRecord) -> None:
            self.events.append(record.generation)

        def close(self) -> None:
            self.events.append("close")

    rec = Recorder()
    optimize_controller(FakeEvaluator(), _params(), seed=1, progress=rec, generations=3)
    assert rec.events == [("start", 3, 0), 1, 2, 3, "close"]
