"""Per-generation checkpoints of the GA, so an interrupted optimisation can be resumed exactly.

What is saved (and why not the pymoo algorithm object): pickling a pymoo algorithm is fragile
across versions and drags the problem, the executor and the evaluator along (pymoo#574, #558).
The GA's state between generations is fully described by

* the surviving population: genes X (P, n) in pymoo's order, their J and their per-candidate
  extras (metrics and terms, for reporting),
* the state of the one random generator pymoo 0.6.2 uses: ``algorithm.random_state``, a
  ``numpy.random.Generator`` created in ``Algorithm.setup`` from ``seed`` and handed to every
  operator (sampling, tournament selection, SBX, polynomial mutation); the numpy global RNG is
  not used,
* the generation counter, the evaluation count and the history rows,

plus a fingerprint of the settings, so a resume with another cycle, model, road seed, GA
setting or objective is refused instead of silently mixing two studies.

The file is JSON (``checkpoint.json``), written atomically every generation: Python writes
floats with the shortest repr that round-trips, so X, F and the 128-bit PCG64 state come back
bit for bit, and loading it executes no code (unlike a pickle from a foreign folder).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DataError, ParameterError
from ..io import atomic_write_json

__all__ = ["CHECKPOINT_NAME", "CHECKPOINT_VERSION", "Checkpoint"]

CHECKPOINT_NAME = "checkpoint.json"
CHECKPOINT_VERSION = 1
_FORMAT = "evride-optimize-checkpoint"


@dataclass
class Checkpoint:
    """State of the GA after a completed generation.

    Attributes
    ----------
    fingerprint : str
        Hash of everything the run depends on except the generation budget.
    generation : int
        Last completed generation (1 = the evaluated initial population).
    n_evals : int
        Candidate evaluations so far (the reference evaluation not counted).
    elapsed_s : float
        Wall time spent so far (s), carried over by a resume.
    rng_state : dict
        ``algorithm.random_state.bit_generator.state``.
    X : numpy.ndarray, shape (P, n_genes)
        Surviving population, in pymoo's order.
    F : numpy.ndarray, shape (P,)
        J of each survivor.
    data : dict of str to numpy.ndarray (P,)
        Per-survivor extras (``metric:*``, ``term:*``).
    history : list of dict
        One row per completed generation.
    reference : dict
        :meth:`~evride.objective.ObjectiveReference.to_dict`.
    reference_metrics : dict
        All metrics of the non-optimised controller.
    settings : dict
        The run settings (for reports and for the mismatch message).
    stop_reason : str or None
        Why the run stopped, if it did (``"generations"``, ``"stall"``, ``"no offspring"``).
    """

    fingerprint: str
    generation: int
    n_evals: int
    elapsed_s: float
    rng_state: dict[str, Any]
    X: np.ndarray
    F: np.ndarray
    data: dict[str, np.ndarray]
    history: list[dict[str, Any]]
    reference: dict[str, float]
    reference_metrics: dict[str, Any]
    settings: dict[str, Any]
    stop_reason: str | None = None
    version: int = field(default=CHECKPOINT_VERSION)

    def save(self, directory: str | os.PathLike[str]) -> Path:
        """Write ``directory/checkpoint.json`` atomically; returns the path."""
        obj = {
            "format": _FORMAT,
            "version": self.version,
            "fingerprint": self.fingerprint,
            "generation": self.generation,
            "n_evals": self.n_evals,
            "elapsed_s": self.elapsed_s,
            "stop_reason": self.stop_reason,
            "settings": self.settings,
            "rng_state": self.rng_state,
            "reference": self.reference,
            "reference_metrics": self.reference_metrics,
            "history": self.history,
            "population": {
                "X": np.asarray(self.X, dtype=float).tolist(),
                "F": np.asarray(self.F, dtype=float).tolist(),
                "data": {k: np.asarray(v).tolist() for k, v in self.data.items()},
            },
        }
        return atomic_write_json(Path(directory) / CHECKPOINT_NAME, obj)

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> Checkpoint:
        """Read ``directory/checkpoint.json``.

        Raises
        ------
        ParameterError
            If the folder or the file does not exist.
        DataError
            If the file is not an evride checkpoint of a supported version.
        """
        d = Path(directory)
        path = d / CHECKPOINT_NAME if d.is_dir() or not d.suffix else d
        if not path.is_file():
            raise ParameterError(
                f"resume: no checkpoint at {str(path)!r} (expected a folder written by "
                f"'evride optimize --out DIR' containing {CHECKPOINT_NAME})"
            )
        try:
            obj = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise DataError(f"resume: {str(path)!r} is not a readable checkpoint: {exc}") from None
        if not isinstance(obj, dict) or obj.get("format") != _FORMAT:
            raise DataError(f"resume: {str(path)!r} is not an evride optimisation checkpoint")
        if obj.get("version") != CHECKPOINT_VERSION:
            raise DataError(
                f"resume: checkpoint version {obj.get('version')!r} of {str(path)!r} is not "
                f"supported (this evride reads version {CHECKPOINT_VERSION})"
            )
        try:
            pop = obj["population"]
            return cls(
                fingerprint=str(obj["fingerprint"]),
                generation=int(obj["generation"]),
                n_evals=int(obj["n_evals"]),
                elapsed_s=float(obj["elapsed_s"]),
                rng_state=obj["rng_state"],
                X=np.asarray(pop["X"], dtype=float),
                F=np.asarray(pop["F"], dtype=float),
                data={k: np.asarray(v) for k, v in pop["data"].items()},
                history=list(obj["history"]),
                reference=dict(obj["reference"]),
                reference_metrics=dict(obj["reference_metrics"]),
                settings=dict(obj["settings"]),
                stop_reason=obj.get("stop_reason"),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise DataError(f"resume: checkpoint {str(path)!r} is incomplete or malformed: "
                            f"{exc!r}") from None
