"""Throughput of GA generations on local Dask workers against in-process evaluation.

Run from the repository root::

    python benchmarks/bench_dask.py                 # WLTC class 3b (1800 s), P = 64
    python benchmarks/bench_dask.py --quick         # UDDS head 300 s, P = 32, 2 repeats

What is measured, on one cycle and road (seed 1) with random valid fuzzy genes:

* in process: :class:`~evride.optimize.InProcessExecutor` (one batched kernel call, numba
  threads = all cores);
* :class:`~evride.optimize.distributed.DaskExecutor` on a fresh :class:`LocalCluster` of 1 and
  of 2 single-threaded worker processes (one chunk per worker, one numba thread per chunk):
  cluster start-up, warm-up (scatter + per-worker preparation + JIT cache load), and the
  median wall time of a generation; results are checked bit for bit against in process;
* the per-generation overhead: the median wall time of a generation whose evaluation costs
  nothing (an evaluator returning zeros), i.e. scheduling, shipping the genes and results, and
  reassembly.

evals/s = P / median generation time. Writes ``benchmarks/results/bench_dask.json`` and prints
a table. Timings on a shared machine are noisy; the ratios are measured in the same run.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np
from _machine import cpu_model  # benchmarks/ is on sys.path when a script runs

ROOT = Path(__file__).resolve().parent
RESULTS = ROOT / "results" / "bench_dask.json"


class NullEvaluator:
    """Returns one metric of zeros at once: a generation of it is pure Dask overhead."""

    def evaluate_genes(self, genes: np.ndarray) -> dict[str, np.ndarray]:
        """Zeros of shape (P,)."""
        return {"objective": np.zeros(np.asarray(genes).shape[0])}


def _median_times(fn, repeats: int) -> list[float]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def _same(a: dict, b: dict) -> bool:
    return list(a) == list(b) and all(
        np.array_equal(a[k], b[k], equal_nan=np.asarray(a[k]).dtype.kind == "f") for k in a)


def main() -> int:
    """Run the benchmark; print a table and write the JSON results."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="short cycle, small population")
    ap.add_argument("--population", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=None)
    args = ap.parse_args()

    from evride import __version__, cycles, get_parameter_set
    from evride.optimize import InProcessExecutor, StudyEvaluator
    from evride.optimize.distributed import DaskExecutor

    if args.quick:
        cycle, label, pop, reps = cycles.load("udds").head(300), "udds[:300s]", 32, 2
    else:
        cycle, label, pop, reps = cycles.load("wltc3b"), "wltc3b", 64, 3
    pop = args.population or pop
    reps = args.repeats or reps
    params = get_parameter_set("paper")
    ev = StudyEvaluator(cycle, params, seed=1)
    lo, hi = ev.gene_bounds()
    genes = lo + (hi - lo) * np.random.default_rng(0).random((pop, lo.size))

    results: dict = {
        "benchmark": "bench_dask",
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        # the machine is shared: the load average says how much else was running
        "load_average_start": list(os.getloadavg()),
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "python": platform.python_version(), "evride": __version__},
        "cycle": label, "cycle_duration_s": cycle.duration_s, "population": pop,
        "repeats": reps, "dt_s": params.simulation.dt_s,
    }

    inproc = InProcessExecutor(ev)
    t0 = time.perf_counter()
    reference = inproc.evaluate(genes[:1])  # preparation + JIT cache load, off the clock
    results["in_process_warmup_s"] = time.perf_counter() - t0
    reference = inproc.evaluate(genes)
    times = _median_times(lambda: inproc.evaluate(genes), reps)
    med = statistics.median(times)
    results["in_process"] = {"times_s": times, "median_s": med, "evals_per_s": pop / med}

    results["dask"] = {}
    for n in (1, 2):
        t0 = time.perf_counter()
        with DaskExecutor(ev, n_workers=n) as ex:
            t_start = time.perf_counter() - t0
            t0 = time.perf_counter()
            ex.warm_up(genes[:1])
            t_warm = time.perf_counter() - t0
            out = ex.evaluate(genes)
            times = _median_times(lambda ex=ex: ex.evaluate(genes), reps)
        med = statistics.median(times)
        results["dask"][str(n)] = {
            "workers": n, "cluster_start_s": t_start, "warm_up_s": t_warm, "times_s": times,
            "median_s": med, "evals_per_s": pop / med, "bit_for_bit": _same(out, reference),
            "speedup_vs_in_process": results["in_process"]["median_s"] / med,
        }

    with DaskExecutor(NullEvaluator(), n_workers=2) as ex:
        ex.evaluate(genes)
        times = _median_times(lambda: ex.evaluate(genes), 20)
    results["overhead_per_generation_s"] = {"workers": 2, "times_s": times,
                                            "median_s": statistics.median(times)}

    results["load_average_end"] = list(os.getloadavg())
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")

    print(f"bench_dask: {label} ({cycle.duration_s:.0f} s), P = {pop}, "
          f"{results['machine']['cpu']}, {results['machine']['cores']} cores")
    print(f"{'executor':<26}{'generation s':>14}{'evals/s':>10}{'vs in-proc':>12}"
          f"{'start s':>9}{'warm s':>8}{'bitwise':>9}")
    ip = results["in_process"]
    print(f"{'in process (numba thr.)':<26}{ip['median_s']:>14.3f}{ip['evals_per_s']:>10.1f}"
          f"{1.0:>12.2f}{'':>9}{results['in_process_warmup_s']:>8.1f}{'':>9}")
    for n, r in results["dask"].items():
        print(f"{f'dask, {n} worker(s)':<26}{r['median_s']:>14.3f}{r['evals_per_s']:>10.1f}"
              f"{r['speedup_vs_in_process']:>12.2f}{r['cluster_start_s']:>9.1f}"
              f"{r['warm_up_s']:>8.1f}{r['bit_for_bit']!s:>9}")
    oh = results["overhead_per_generation_s"]["median_s"]
    print(f"per-generation overhead (null evaluator, 2 workers): {oh * 1e3:.1f} ms")
    print(f"load average {results['load_average_start'][0]:.1f} -> "
          f"{results['load_average_end'][0]:.1f}; written {RESULTS.relative_to(ROOT.parent)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
