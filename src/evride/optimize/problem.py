"""The controller-tuning problem as a vectorised pymoo :class:`~pymoo.core.problem.Problem`."""

from __future__ import annotations

from typing import Any

import numpy as np
from pymoo.core.problem import Problem

from ..objective import ObjectiveReference, objective_terms
from ..params import ObjectiveParams
from .executors import Executor

__all__ = ["METRIC_PREFIX", "TERM_PREFIX", "ControllerTuningProblem"]

#: Prefixes of the per-candidate extras that ``_evaluate`` puts into pymoo's ``out`` dict; pymoo's
#: Evaluator stores every key of ``out`` on the individuals, so the metrics and terms of each
#: survivor travel with it through survival selection without a second lookup table.
METRIC_PREFIX = "metric:"
TERM_PREFIX = "term:"


class ControllerTuningProblem(Problem):
    """Minimise J (paper Eq. 16) over the fuzzy membership-function genes.

    Single objective, no constraints: every gene vector inside the box decodes to a valid
    ordered partition (docs/design.md §4), and a diverged candidate gets a finite penalty.

    Parameters
    ----------
    executor : Executor
        Evaluates the whole population at once (one batched kernel call in process, or a
        distributed back-end).
    reference : ObjectiveReference
        Normalisers of J (the non-optimised controller).
    weights : ObjectiveParams
        Weights w1…w5 and the divergence penalty.
    xl, xu : numpy.ndarray
        Gene box bounds (15,).
    """

    def __init__(self, executor: Executor, reference: ObjectiveReference,
                 weights: ObjectiveParams, xl: np.ndarray, xu: np.ndarray) -> None:
        xl = np.asarray(xl, dtype=float)
        xu = np.asarray(xu, dtype=float)
        super().__init__(n_var=xl.size, n_obj=1, n_ieq_constr=0, xl=xl, xu=xu)
        self.executor = executor
        self.reference = reference
        self.weights = weights

    def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        metrics = self.executor.evaluate(np.asarray(X, dtype=float))
        terms = objective_terms(metrics, self.reference, self.weights)
        out["F"] = terms["J"][:, None]
        for k, v in terms.items():
            if k != "J":
                out[TERM_PREFIX + k] = v
        for k, v in metrics.items():
            out[METRIC_PREFIX + k] = np.asarray(v)
