"""Peak memory of the optimisation: a GA with P = 64 and P = 256 on WLTC class 3b (1800 s).

Run from the repository root::

    python benchmarks/bench_memory.py             # P = 64 and 256, 2 generations each
    python benchmarks/bench_memory.py --quick     # UDDS head 300 s

Each population size runs in a fresh subprocess (so the peaks do not mix) that loads the cycle,
prepares the :class:`~evride.optimize.StudyEvaluator` (wheel inputs, plant, traction power) and
runs :func:`~evride.optimize.optimize_controller` in process for two generations. The peak
resident set size is ``resource.getrusage(RUSAGE_SELF).ru_maxrss`` at the end of the
subprocess; the resident size after imports and after preparation (``VmRSS`` in
``/proc/self/status``) show where it goes. Target (docs/design.md §5): peak ≤ 1.5 GB at P = 256.
Memory is given in MB = 10^6 bytes. Writes ``benchmarks/results/bench_memory.json`` and prints
a table.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

from _machine import cpu_model  # benchmarks/ is on sys.path when a script runs

ROOT = Path(__file__).resolve().parent
RESULTS = ROOT / "results" / "bench_memory.json"
TARGET_MB = 1500.0  # 1.5 GB, in MB of 10^6 bytes


def _rss_mb() -> float:
    """Current resident set size (MB) from /proc (NaN where there is no /proc)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return float(line.split()[1]) * 1024.0 / 1e6  # KiB -> MB
    except OSError:
        pass
    return float("nan")


def child(population: int, quick: bool, generations: int) -> None:
    """Subprocess body: prepare, optimise, print one JSON line of memory figures."""
    import resource

    t0 = time.perf_counter()
    import numpy as np

    from evride import cycles, get_parameter_set
    from evride.optimize import StudyEvaluator, optimize_controller
    from evride.suspension import compile_kernels

    compile_kernels()  # load the JIT cache before measuring (its code is part of the baseline)
    rss_import = _rss_mb()
    cycle = cycles.load("udds").head(300) if quick else cycles.load("wltc3b")
    params = get_parameter_set("paper")
    ev = StudyEvaluator(cycle, params, seed=1)
    ev.evaluate_genes(ev.default_genes()[None])  # prepares traction trace and ride setup
    rss_prepared = _rss_mb()
    t1 = time.perf_counter()
    res = optimize_controller(ev, params, seed=1, population=population,
                              generations=generations, progress=False)
    t2 = time.perf_counter()
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    print(json.dumps({
        "population": population, "generations": res.generations_run,
        "n_evals": int(res.history["n_evals"].iloc[-1]),
        "rss_after_import_mb": rss_import, "rss_after_prepare_mb": rss_prepared,
        "rss_end_mb": _rss_mb(), "peak_rss_mb": peak_kb * 1024.0 / 1e6,
        "prepare_s": t1 - t0, "optimize_s": t2 - t1, "best_J": res.best_J,
        "numpy": np.__version__,
    }))


def main() -> int:
    """Run the children; print a table and write the JSON results."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="UDDS head 300 s instead of WLTC")
    ap.add_argument("--generations", type=int, default=2)
    ap.add_argument("--populations", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        child(args.child, args.quick, args.generations)
        return 0

    from evride import __version__

    load_start = list(os.getloadavg())
    runs = []
    for p in args.populations:
        cmd = [sys.executable, __file__, "--child", str(p), "--generations",
               str(args.generations)] + (["--quick"] if args.quick else [])
        out = subprocess.run(cmd, capture_output=True, text=True, check=True)
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    results = {
        "benchmark": "bench_memory",
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        # the machine is shared: the load average says how much else was running
        "load_average_start": load_start,
        "load_average_end": list(os.getloadavg()),
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "python": platform.python_version(), "evride": __version__},
        "cycle": "udds[:300s]" if args.quick else "wltc3b",
        "target_peak_mb_at_256": TARGET_MB,
        "runs": runs,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")

    print(f"bench_memory: {results['cycle']}, GA {args.generations} generations, "
          f"{results['machine']['cpu']}, {results['machine']['cores']} cores")
    print(f"{'P':>5}{'evals':>7}{'RSS import MB':>15}{'RSS prepared MB':>17}{'peak MB':>9}"
          f"{'GA s':>7}  target")
    for r in runs:
        verdict = ""
        if r["population"] == 256:
            ok = r["peak_rss_mb"] <= TARGET_MB
            verdict = f"{'met' if ok else 'MISSED'} (<= {TARGET_MB:.0f} MB)"
        print(f"{r['population']:>5}{r['n_evals']:>7}{r['rss_after_import_mb']:>15.0f}"
              f"{r['rss_after_prepare_mb']:>17.0f}{r['peak_rss_mb']:>9.0f}"
              f"{r['optimize_s']:>7.1f}  {verdict}")
    print(f"load average {results['load_average_start'][0]:.1f} -> "
          f"{results['load_average_end'][0]:.1f}; written {RESULTS.relative_to(ROOT.parent)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
