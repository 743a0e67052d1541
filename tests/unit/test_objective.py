"""Objective J of paper Eq. 16 (docs/design.md §4)."""

from __future__ import annotations

import numpy as np
import pytest

from evride.errors import ParameterError
from evride.objective import TERM_NAMES, ObjectiveReference, objective_terms, objective_value
from evride.params import ObjectiveParams


def _metrics(**over: object) -> dict[str, np.ndarray]:
    m = {
        "ride_index_m_s2": np.array([0.04, 0.02]),
        "max_travel_front_mm": np.array([80.0, 40.0]),
        "max_travel_rear_mm": np.array([70.0, 70.0]),
        "soc_init": np.array([0.9, 0.9]),
        "soc_end": np.array([0.8, 0.81]),
        "q_loss_pct": np.array([0.0116, 0.0058]),
        "diverged": np.array([False, False]),
    }
    m.update({k: np.asarray(v) for k, v in over.items()})
    return m


def test_reference_controller_scores_sum_of_weights_plus_soc_term() -> None:
    m = _metrics()
    ref = ObjectiveReference.from_metrics(m, index=0)
    t = objective_terms(m, ref, ObjectiveParams())
    # the ride, travel and fade terms of the reference are exactly 1 with unit weights
    assert t["ride"][0] == 1.0 and t["travel_front"][0] == 1.0 and t["travel_rear"][0] == 1.0
    assert t["qloss"][0] == 1.0
    assert t["soc"][0] == pytest.approx((1 - 0.8) / 0.9, rel=1e-15)
    assert t["J"][0] == pytest.approx(4.0 + 0.2 / 0.9, rel=1e-15)


def test_terms_are_weighted_and_sum_to_J() -> None:
    m = _metrics()
    ref = ObjectiveReference.from_metrics(m)
    w = ObjectiveParams(w_ride=2.0, w_travel_front=0.5, w_travel_rear=0.0, w_soc=3.0, w_qloss=1.5)
    t = objective_terms(m, ref, w)
    assert t["ride"][1] == pytest.approx(2.0 * 0.5)
    assert t["travel_front"][1] == pytest.approx(0.5 * 0.5)
    assert t["travel_rear"][1] == 0.0
    assert t["soc"][1] == pytest.approx(3.0 * 0.19 / 0.9)
    assert t["qloss"][1] == pytest.approx(1.5 * 0.5)
    total = sum(t[k] for k in TERM_NAMES)
    np.testing.assert_allclose(t["J"], total, rtol=1e-15)
    np.testing.assert_array_equal(objective_value(m, ref, w), t["J"])


def test_diverged_and_non_finite_candidates_get_the_finite_penalty() -> None:
    m = _metrics(diverged=[False, True])
    m["ride_index_m_s2"] = np.array([np.nan, 0.03])  # candidate 0: non-finite but not flagged
    ref = ObjectiveReference(0.04, 80.0, 70.0, 0.0116)
    t = objective_terms(m, ref, ObjectiveParams(divergence_penalty=55.0))
    np.testing.assert_array_equal(t["J"], [55.0, 55.0])
    np.testing.assert_array_equal(t["diverged"], [True, True])
    assert np.isnan(t["ride"]).all()


def test_reference_round_trip_and_validation() -> None:
    ref = ObjectiveReference(0.04, 80.0, 70.0, 0.0116)
    assert ObjectiveReference.from_dict(ref.to_dict()) == ref
    with pytest.raises(ParameterError, match=r"ride_index_m_s2=0.0 must be a finite number > 0"):
        ObjectiveReference(0.0, 80.0, 70.0, 0.0116)
    with pytest.raises(ParameterError, match="reference controller diverged"):
        ObjectiveReference.from_metrics(_metrics(diverged=[True, False]))
    with pytest.raises(ParameterError, match=r"missing metric\(s\) \['q_loss_pct'\]"):
        ObjectiveReference.from_metrics({k: v for k, v in _metrics().items() if k != "q_loss_pct"})
    with pytest.raises(ParameterError, match="lacks key 'q_loss_pct'"):
        ObjectiveReference.from_dict({"ride_index_m_s2": 1, "max_travel_front_mm": 1,
                                      "max_travel_rear_mm": 1})


def test_missing_or_mismatched_metrics_are_refused() -> None:
    ref = ObjectiveReference(0.04, 80.0, 70.0, 0.0116)
    m = _metrics()
    del m["soc_end"]
    with pytest.raises(ParameterError, match=r"missing metric\(s\) \['soc_end'\]"):
        objective_terms(m, ref, ObjectiveParams())
    with pytest.raises(ParameterError, match="must share one shape"):
        objective_terms(_metrics(soc_end=[0.8, 0.8, 0.8]), ref, ObjectiveParams())
