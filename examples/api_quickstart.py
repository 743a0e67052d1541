"""evride from Python: one coupled run, a short GA, and the result objects.

Run: ``python examples/api_quickstart.py`` (about a minute on 2 cores; set EVRIDE_EXAMPLE_QUICK=1
for a 120 s cycle and a tiny GA, as the test suite does).
"""

from __future__ import annotations

import os

import evride
from evride.optimize import StudyEvaluator, optimize_controller

QUICK = bool(os.environ.get("EVRIDE_EXAMPLE_QUICK"))

params = evride.get_parameter_set("paper").replace(road={"iso_class": "B"})
cycle = evride.cycles.load("udds")
if QUICK:
    cycle = cycle.head(120)
print(cycle.stats())

# One coupled run: powertrain + battery + 7-DOF car with the non-optimised fuzzy controllers.
result = evride.Simulation(params, cycle, controller="fuzzy", seed=1).run()
for key in ("ride_index_m_s2", "max_travel_front_mm", "avg_power_consumed_w", "soc_end",
            "q_loss_pct"):
    print(f"{key:24s} {result.metrics[key]:.6g}")
ride = result.to_dataframe("ride")      # decimated ride signals (pandas)
energy = result.to_dataframe("energy")  # 1 s battery signals
print(ride[["time_s", "a_body_z_m_s2", "travel_FL_m"]].describe().loc[["mean", "std"]])

# A short GA over the 15 membership-function genes (paper Eq. 16 objective).
evaluator = StudyEvaluator(cycle, params, seed=1)
opt = optimize_controller(evaluator, params, seed=1, progress=False,
                          generations=2 if QUICK else 10, population=8 if QUICK else 24)
print(f"J non-optimised {opt.reference_terms['J']:.5f} -> optimised {opt.best_J:.5f}")
