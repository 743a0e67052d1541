"""Multi-objective tuning (evride.optimize.pareto) on pymoo's ZDT1: hypervolume, exact resume."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evride.config import load_config
from evride.errors import DataError, ParameterError
from evride.optimize.pareto import (
    ALGORITHMS,
    check_algorithm,
    check_objectives,
    hypervolume,
    knee_index,
    normalise_objectives,
    pareto_tune,
)


class ZDT1:
    """pymoo's ZDT1 (n = 30) behind the GeneEvaluator protocol: metrics f1, f2."""

    def __init__(self, n: int = 30) -> None:
        self.n = n

    def evaluate_genes(self, X):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        f1 = X[:, 0]
        g = 1.0 + 9.0 * X[:, 1:].mean(axis=1)
        return {"f1": f1, "f2": g * (1.0 - np.sqrt(f1 / g))}

    def gene_bounds(self):
        return np.zeros(self.n), np.ones(self.n)

    def default_genes(self):
        return np.full(self.n, 0.5)

    def fingerprint(self):
        return f"zdt1-{self.n}"


PARAMS = load_config(None)
ZDT = dict(objectives=("f1", "f2"), normalise=False, hv_reference=(1.0, 1.0),
           seed_default=False, progress=False)


def test_zdt1_reference_matches_pymoo_problem():
    from pymoo.problems import get_problem

    X = np.random.default_rng(0).random((7, 30))
    F = get_problem("zdt1").evaluate(X)
    m = ZDT1().evaluate_genes(X)
    np.testing.assert_allclose(np.column_stack([m["f1"], m["f2"]]), F, rtol=1e-12)


def test_nsga2_zdt1_reaches_published_hypervolume(tmp_path):
    """True ZDT1 front HV with reference (1, 1) is 2/3; NSGA-II 200 x 200 gets within 1 %."""
    res = pareto_tune(ZDT1(), PARAMS, algorithm="nsga2", population=200, generations=200,
                      seed=1, out_dir=tmp_path, **ZDT)
    hv = res.history["hypervolume"].to_numpy()
    assert hv[-1] == pytest.approx(hypervolume(res.front_F, (1.0, 1.0)), rel=1e-12)
    assert abs(hv[-1] - 2.0 / 3.0) / (2.0 / 3.0) < 0.01, hv[-1]
    assert hv[-1] >= hv[0]
    assert (tmp_path / "checkpoint.json").is_file()
    assert len(list((tmp_path / "pareto_evals").glob("gen_*.json"))) == 200


class _Kill(Exception):
    pass


def _kill_at(k):
    def cb(rec):
        if rec.generation == k:
            raise _Kill
    return cb


def _same(a, b):
    np.testing.assert_array_equal(a.X, b.X)
    np.testing.assert_array_equal(a.F, b.F)
    np.testing.assert_array_equal(a.front, b.front)
    assert a.knee == b.knee
    for col in ("generation", "hypervolume", "n_front", "n_evals"):
        np.testing.assert_array_equal(a.history[col], b.history[col])
    assert a.metrics.keys() == b.metrics.keys()
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k])


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_resume_after_kill_equals_uninterrupted(tmp_path, algorithm):
    kw = dict(algorithm=algorithm, population=16, generations=9, seed=3, **ZDT)
    full = pareto_tune(ZDT1(), PARAMS, out_dir=tmp_path / "full", **kw)
    with pytest.raises(_Kill):
        pareto_tune(ZDT1(), PARAMS, out_dir=tmp_path / "cut", callback=_kill_at(4), **kw)
    resumed = pareto_tune(ZDT1(), PARAMS, resume=tmp_path / "cut", **kw)
    _same(full, resumed)


def test_budget_extension_equals_longer_run(tmp_path):
    kw = dict(algorithm="nsga2", population=12, seed=5, **ZDT)
    long = pareto_tune(ZDT1(), PARAMS, generations=8, **kw)
    pareto_tune(ZDT1(), PARAMS, generations=5, out_dir=tmp_path, **kw)
    ext = pareto_tune(ZDT1(), PARAMS, generations=8, resume=tmp_path, **kw)
    _same(long, ext)


def test_resume_other_settings_and_tampered_evaluations_refused(tmp_path):
    kw = dict(algorithm="nsga2", population=8, generations=3, **ZDT)
    pareto_tune(ZDT1(), PARAMS, seed=1, out_dir=tmp_path, **kw)
    with pytest.raises(ParameterError, match=r"^resume:.*seed"):
        pareto_tune(ZDT1(), PARAMS, seed=2, resume=tmp_path, **kw)
    p = tmp_path / "pareto_evals" / "gen_0002.json"
    obj = json.loads(p.read_text())
    obj["X"][0][0] = 0.5 * obj["X"][0][0] + 0.25
    p.write_text(json.dumps(obj))
    with pytest.raises(DataError, match=r"^resume:"):
        pareto_tune(ZDT1(), PARAMS, seed=1, resume=tmp_path, generations=4, **{
            k: v for k, v in kw.items() if k != "generations"})
    with pytest.raises(ParameterError, match="no checkpoint"):
        pareto_tune(ZDT1(), PARAMS, seed=1, resume=tmp_path / "nothing", **kw)


def test_same_seed_same_front():
    kw = dict(algorithm="nsga2", population=10, generations=4, seed=7, **ZDT)
    _same(pareto_tune(ZDT1(), PARAMS, **kw), pareto_tune(ZDT1(), PARAMS, **kw))


def test_knee_is_farthest_from_extreme_hyperplane():
    F = np.array([[0.0, 1.0], [0.5, 0.45], [0.2, 0.3], [1.0, 0.0]])
    assert knee_index(F) == 2
    F3 = np.array([[0, 1, 1], [1, 0, 1], [1, 1, 0], [0.3, 0.3, 0.3], [0.5, 0.5, 0.2]], float)
    assert knee_index(F3) == 3
    assert knee_index(np.array([[1.0, 2.0]])) == 0
    # only points inside the box are candidates (unless none is)
    far = np.array([[0.985, 1.0], [0.98, 1.002], [5.0, 0.5], [15.0, 0.4]])
    assert knee_index(far) == 2
    assert knee_index(far, within=(1.2, 1.2)) == 1
    assert knee_index(far, within=(0.5, 0.5)) == 2


def test_normalisation_maps_reference_to_one_whatever_its_sign():
    ref = np.array([2.0, -4.0])
    F = normalise_objectives(np.array([[2.0, -4.0], [1.0, -8.0], [4.0, 0.0]]), ref)
    np.testing.assert_allclose(F, [[1.0, 1.0], [0.5, 0.0], [2.0, 2.0]])


def test_bad_objectives_and_algorithms():
    with pytest.raises(ParameterError, match="at least 2"):
        check_objectives(["ride_index_m_s2"])
    with pytest.raises(ParameterError, match="unknown objective"):
        check_objectives(["ride_index_m_s2", "comfort"])
    with pytest.raises(ParameterError, match="twice"):
        check_objectives(["q_loss_pct", "q_loss_pct"])
    assert check_objectives(["ride_index_m_s2,q_loss_pct"]) == ("ride_index_m_s2", "q_loss_pct")
    with pytest.raises(ParameterError, match="unknown algorithm"):
        check_algorithm("moead")
    assert check_algorithm("NSGA-II") == "nsga2"
    with pytest.raises(ParameterError, match="not metrics of this evaluator"):
        pareto_tune(ZDT1(), PARAMS, **{**ZDT, "objectives": ("f1", "f3")}, population=4,
                    generations=1)
    with pytest.raises(ParameterError, match="population"):
        pareto_tune(ZDT1(), PARAMS, algorithm="nsga3", population=2, generations=1,
                    **{**ZDT, "objectives": ("f1", "f2", "f1x"), "hv_reference": (1, 1, 1)})
