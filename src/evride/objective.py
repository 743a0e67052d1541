"""The scalar objective J of the controller optimisation (paper Eq. 16, docs/design.md §4).

.. math::

    J = w_1 \\frac{RI}{RI_{ref}} + w_2 \\frac{\\max ST_f}{ST_{f,ref}}
        + w_3 \\frac{\\max ST_r}{ST_{r,ref}} + w_4 \\frac{1 - SOC_{end}}{SOC_{init}}
        + w_5 \\frac{Q_{loss}}{Q_{loss,ref}}

The references are the values of the *non-optimised* fuzzy controller (default membership
functions) on the same cycle and road (:meth:`ObjectiveReference.from_metrics`), so each of
the ride, travel and fade terms equals its weight for that controller.

Notes
-----
The SOC term is **not** normalised by a reference, exactly as printed in the paper: it is
(1 − SOC_end)/SOC_init, about 0.01–0.2 depending on the cycle, and barely depends on the
controller (the actuators draw a few hundred watts against kilowatts of traction). Hence the
non-optimised controller scores J_ref = w1 + w2 + w3 + w5 + w4·(1 − SOC_end)/SOC_init ≈ 4.1
with unit weights. The paper reports J ≈ 2.34–2.71 for its *optimised* controllers (Fig. 10,
Table 5) while its own Table 5 shows ride and fade improvements of only 2–15 % and 3–5 %:
with references equal to the non-optimised values that is impossible (J would stay ≈ 3.9+).
The paper's normalisers (RI-bar, ST-bar, Q_loss-bar of Eq. 16) are therefore not the
non-optimised values and are not given anywhere; they are not reproducible, and evride uses the
documented choice of docs/design.md §4 instead. Absolute J values are not comparable with the paper;
relative improvements of each term are.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import ParameterError
from .params import ObjectiveParams

__all__ = ["TERM_NAMES", "ObjectiveReference", "objective_terms", "objective_value"]

#: Names of the five weighted terms of J, in the order of Eq. 16.
TERM_NAMES = ("ride", "travel_front", "travel_rear", "soc", "qloss")

#: metric keys the objective reads
_NEEDED = ("ride_index_m_s2", "max_travel_front_mm", "max_travel_rear_mm", "soc_init", "soc_end",
           "q_loss_pct")


@dataclass(frozen=True)
class ObjectiveReference:
    """Normalisers of Eq. 16: the non-optimised controller's values on the same cycle and road.

    Attributes
    ----------
    ride_index_m_s2 : float
        RI_ref (m/s²).
    max_travel_front_mm, max_travel_rear_mm : float
        ST_f,ref and ST_r,ref (mm).
    q_loss_pct : float
        Q_loss,ref (%).
    """

    ride_index_m_s2: float
    max_travel_front_mm: float
    max_travel_rear_mm: float
    q_loss_pct: float

    def __post_init__(self) -> None:
        for name in ("ride_index_m_s2", "max_travel_front_mm", "max_travel_rear_mm", "q_loss_pct"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) \
                    or v <= 0:
                raise ParameterError(
                    f"ObjectiveReference.{name}={v!r} must be a finite number > 0 (the reference "
                    "controller must not diverge and must produce a non-zero value)"
                )
            object.__setattr__(self, name, float(v))

    @classmethod
    def from_metrics(cls, metrics: Mapping[str, Any], index: int = 0) -> ObjectiveReference:
        """Reference from the metrics of the non-optimised controller.

        Parameters
        ----------
        metrics : mapping
            Metric dict (scalars, or arrays of shape (P,) from a batched evaluation).
        index : int
            Which candidate of a batched dict to take.

        Raises
        ------
        ParameterError
            If a key is missing, the reference diverged, or a value is not finite and > 0.
        """
        missing = [k for k in ("ride_index_m_s2", "max_travel_front_mm", "max_travel_rear_mm",
                               "q_loss_pct") if k not in metrics]
        if missing:
            raise ParameterError(f"ObjectiveReference.from_metrics: missing metric(s) {missing}")
        if "diverged" in metrics and bool(np.atleast_1d(metrics["diverged"])[index]):
            raise ParameterError(
                "the non-optimised reference controller diverged; no objective reference can be "
                "formed (check the fuzzy scales and max force, docs/design.md §4 stability)"
            )

        def pick(key: str) -> float:
            return float(np.atleast_1d(np.asarray(metrics[key], dtype=float))[index])

        return cls(pick("ride_index_m_s2"), pick("max_travel_front_mm"),
                   pick("max_travel_rear_mm"), pick("q_loss_pct"))

    def to_dict(self) -> dict[str, float]:
        """Plain dict (JSON-ready)."""
        return dict(self.__dict__)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ObjectiveReference:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(**{k: data[k] for k in ("ride_index_m_s2", "max_travel_front_mm",
                                               "max_travel_rear_mm", "q_loss_pct")})
        except KeyError as exc:
            raise ParameterError(f"objective reference lacks key {exc.args[0]!r}") from None


def objective_terms(metrics: Mapping[str, ArrayLike], reference: ObjectiveReference,
                    weights: ObjectiveParams) -> dict[str, np.ndarray]:
    """The five weighted terms of Eq. 16, J, and the divergence flag, per candidate.

    Parameters
    ----------
    metrics : mapping of str to array_like
        Metrics of P candidates (each of shape (P,) or scalar): ``ride_index_m_s2``,
        ``max_travel_front_mm``, ``max_travel_rear_mm``, ``soc_init``, ``soc_end``,
        ``q_loss_pct`` and optionally ``diverged``.
    reference : ObjectiveReference
        Normalisers (the non-optimised controller).
    weights : ObjectiveParams
        w1…w5 and the divergence penalty.

    Returns
    -------
    dict of str to numpy.ndarray, each of shape (P,)
        ``ride``, ``travel_front``, ``travel_rear``, ``soc``, ``qloss``: the weighted terms
        (w·value/reference; ``soc`` is w4·(1 − SOC_end)/SOC_init, not normalised, see the module
        notes); ``J``: their sum, or ``weights.divergence_penalty`` for a diverged candidate;
        ``diverged``: bool. The terms of a diverged candidate are NaN (they have no meaning).

    Raises
    ------
    ParameterError
        If a needed metric is missing or the arrays do not share one length.
    """
    missing = [k for k in _NEEDED if k not in metrics]
    if missing:
        raise ParameterError(
            f"objective_terms: missing metric(s) {missing}; needed {list(_NEEDED)}"
        )
    arrays = {k: np.atleast_1d(np.asarray(metrics[k], dtype=float)) for k in _NEEDED}
    sizes = {a.shape for a in arrays.values()}
    if len(sizes) != 1 or len(next(iter(sizes))) != 1:
        raise ParameterError(
            f"objective_terms: metric arrays must share one shape (P,), got {sizes}"
        )
    n = next(iter(arrays.values())).shape[0]
    diverged = np.zeros(n, dtype=bool)
    if "diverged" in metrics:
        diverged = np.broadcast_to(np.atleast_1d(np.asarray(metrics["diverged"], dtype=bool)),
                                   (n,)).copy()

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        terms = {
            "ride": weights.w_ride * arrays["ride_index_m_s2"] / reference.ride_index_m_s2,
            "travel_front": weights.w_travel_front * arrays["max_travel_front_mm"]
            / reference.max_travel_front_mm,
            "travel_rear": weights.w_travel_rear * arrays["max_travel_rear_mm"]
            / reference.max_travel_rear_mm,
            "soc": weights.w_soc * (1.0 - arrays["soc_end"]) / arrays["soc_init"],
            "qloss": weights.w_qloss * arrays["q_loss_pct"] / reference.q_loss_pct,
        }
        J = terms["ride"] + terms["travel_front"] + terms["travel_rear"] + terms["soc"] \
            + terms["qloss"]
    # A candidate whose metrics are not finite is treated as diverged even if the kernel did not
    # flag it: the GA must only ever see finite costs.
    diverged |= ~np.isfinite(J)
    J = np.where(diverged, weights.divergence_penalty, J)
    out = {k: np.where(diverged, np.nan, v) for k, v in terms.items()}
    out["J"] = J
    out["diverged"] = diverged
    return out


def objective_value(metrics: Mapping[str, ArrayLike], reference: ObjectiveReference,
                    weights: ObjectiveParams) -> np.ndarray:
    """J of Eq. 16 per candidate, shape (P,) (see :func:`objective_terms`)."""
    return objective_terms(metrics, reference, weights)["J"]
