"""Executors: who evaluates a population of gene vectors.

The optimiser hands every generation, as one array of shape (P, n_genes), to an executor.
The protocol is deliberately minimal so that other back-ends (a Dask cluster, a process pool)
can implement it in a few lines:

.. code-block:: python

    class Executor(Protocol):
        def evaluate(self, genes: np.ndarray) -> dict[str, np.ndarray]: ...
        def close(self) -> None: ...

``evaluate`` must return the same dict as the evaluator's ``evaluate_genes`` for the whole
population (arrays of shape (P,), rows in the order of ``genes``): an executor that splits the
population into chunks concatenates the chunk results with :func:`concat_metrics`. The result
must not depend on how the population is split (the batched kernel evaluates candidates
independently), which keeps "same seed, same result, whatever the number of workers".
``close`` releases resources; the runner closes only executors it created itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import ParameterError
from .evaluator import GeneEvaluator

__all__ = ["Executor", "InProcessExecutor", "concat_metrics"]


@runtime_checkable
class Executor(Protocol):
    """Evaluates a whole population: ``evaluate(genes (P, n)) -> dict[str, ndarray (P,)]``."""

    def evaluate(self, genes: np.ndarray) -> dict[str, np.ndarray]:
        """Metrics of each row of ``genes``."""
        ...

    def close(self) -> None:
        """Release workers, pools, clients."""
        ...


class InProcessExecutor:
    """Evaluates the population in this process with one batched kernel call.

    Parameters
    ----------
    evaluator : GeneEvaluator
        E.g. :class:`~evride.optimize.StudyEvaluator`.
    """

    def __init__(self, evaluator: GeneEvaluator) -> None:
        if not callable(getattr(evaluator, "evaluate_genes", None)):
            raise ParameterError(
                f"InProcessExecutor: {type(evaluator).__name__} has no evaluate_genes(genes)"
            )
        self.evaluator = evaluator

    def evaluate(self, genes: np.ndarray) -> dict[str, np.ndarray]:
        """Metrics of each row of ``genes`` (one call of the evaluator)."""
        g = np.atleast_2d(np.asarray(genes, dtype=float))
        out = self.evaluator.evaluate_genes(g)
        _check_lengths(out, g.shape[0])
        return out

    def close(self) -> None:
        """Nothing to release."""


def concat_metrics(parts: Sequence[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Concatenate the metric dicts of consecutive population chunks (keys must match)."""
    if not parts:
        raise ParameterError("concat_metrics: no chunks to concatenate")
    keys = list(parts[0])
    for i, p in enumerate(parts[1:], start=1):
        if set(p) != set(keys):
            raise ParameterError(
                f"concat_metrics: chunk {i} has keys {sorted(p)} but chunk 0 has {sorted(keys)}"
            )
    return {k: np.concatenate([np.atleast_1d(p[k]) for p in parts]) for k in keys}


def _check_lengths(metrics: dict[str, np.ndarray], n: int) -> None:
    bad = {k: np.shape(v) for k, v in metrics.items() if np.shape(v) != (n,)}
    if bad:
        raise ParameterError(f"evaluator returned arrays not of shape ({n},): {bad}")
