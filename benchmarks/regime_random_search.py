"""Uniform random search at the GA budget (1600 evaluations, 3 seeds) in the paper regime.

Usage: python benchmarks/regime_random_search.py udds (docs/paper_regime.md §6).
"""
import json
import sys
import time

import numpy as np

from evride import cycles
from evride.config import load_config
from evride.objective import ObjectiveReference, objective_value
from evride.optimize import StudyEvaluator

p = load_config("examples/paper_regime.toml")
cyc = sys.argv[1]
ev = StudyEvaluator(cycles.load(cyc), p, seed=1)
lo, hi = ev.gene_bounds()
ref_m = ev.evaluate_genes(ev.default_genes()[None, :])
ref = ObjectiveReference.from_metrics(ref_m)
j0 = float(np.atleast_1d(objective_value(ref_m, ref, p.objective))[0])
out = {"cycle": cyc, "J_non_op": j0, "best": []}
t = time.perf_counter()
for s in (1, 2, 3):
    rng = np.random.default_rng(s)
    best = np.inf
    for _ in range(40):
        g = lo + (hi - lo) * rng.random((40, lo.size))
        m = ev.evaluate_genes(g)
        j = np.asarray(objective_value(m, ref, p.objective), dtype=float)
        j = np.where(np.asarray(m["diverged"], bool), np.inf, j)
        best = min(best, float(np.min(j)))
    out["best"].append(best)
    print(cyc, "seed", s, best, round(time.perf_counter() - t), flush=True)
json.dump(out, open(f"random_search_{cyc}.json", "w"))
