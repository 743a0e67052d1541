"""``evride report DIR``: redraw Table 5 and the figures of a results folder (no simulation)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``report`` sub-command."""
    p = sub.add_parser(
        "report", help="rebuild table5.* and the figures of an 'evride reproduce' folder",
        description="Rebuild table5.csv, table5.md and figures/*.png of a results folder from its "
        "summary.json, GA histories and time series, without simulating.")
    p.add_argument("dir", metavar="DIR", type=Path, help="the --out folder of evride reproduce")
    p.add_argument("--no-figures", action="store_true", help="rebuild the tables only")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Rebuild the outputs; print the list of files written."""
    from ..report import write_report

    t0 = time.perf_counter()
    files = write_report(args.dir, figures=not args.no_figures)
    for f in files:
        sys.stdout.write(f"{args.dir / f}\n")
    sys.stdout.write(f"{len(files)} files rebuilt in {time.perf_counter() - t0:.1f} s\n")
    return 0
