"""``evride cycles``: list the bundled drive cycles with their Table-2 statistics."""

from __future__ import annotations

import argparse

from .. import cycles as _cycles
from ._common import print_envelope


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("cycles", help="list the bundled drive cycles (paper Table 2)",
                       description="List the bundled drive cycles with their Table-2 statistics.")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    data = {}
    for name in _cycles.builtin_names():
        c = _cycles.load(name)
        data[name] = {**c.stats().as_dict(), "source": c.source}
    if args.json:
        print_envelope("cycles", cycles=list(data), controllers=None, seed=None, params=None,
                       results=[{"cycle": name, "controller": None,
                                 "metrics": {k: v for k, v in s.items() if k != "source"},
                                 "source": s["source"]} for name, s in data.items()])
        return 0
    from rich.console import Console
    from rich.table import Table

    t = Table(title="Bundled drive cycles (idle: v < 0.1 km/h at both ends of a 1 s step)")
    for col in ("cycle", "duration s", "distance km", "max km/h", "mean km/h incl. stops",
                "idle s", "stops"):
        t.add_column(col, justify="right" if col != "cycle" else "left")
    for name, s in data.items():
        t.add_row(name, f"{s['duration_s']:.0f}", f"{s['distance_km']:.3f}",
                  f"{s['max_speed_kmh']:.2f}", f"{s['mean_speed_kmh']:.2f}",
                  f"{s['idle_time_s']:.0f}", str(s["n_stops"]))
    Console(soft_wrap=True).print(t)
    return 0
