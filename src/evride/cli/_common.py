"""Options and output helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..config import load_config
from ..errors import ParameterError
from ..params import Parameters

__all__ = [
    "add_config_option", "add_dask_options", "add_output_options", "add_seed_option",
    "check_out_dir", "dask_client_from_args", "nonnegative_int", "params_from_args",
    "positive_float", "positive_int", "print_json", "print_table", "unit_float",
]


def add_config_option(p: argparse.ArgumentParser) -> None:
    """``--config FILE.toml`` (overrides of the paper parameter set)."""
    p.add_argument("--config", metavar="FILE", type=Path, default=None,
                   help="TOML file overriding parameters of the 'paper' set")


def add_output_options(p: argparse.ArgumentParser, *, json_flag: bool = True) -> None:
    """``--out DIR`` and ``--json``."""
    p.add_argument("--out", metavar="DIR", type=Path, default=None,
                   help="write time series and summary into this folder (atomically)")
    if json_flag:
        p.add_argument("--json", action="store_true",
                       help="print one JSON object of metrics on stdout instead of a table")


def add_seed_option(p: argparse.ArgumentParser, default: int = 1) -> None:
    """``--seed N`` (an integer >= 0, as numpy.random.default_rng needs)."""
    p.add_argument("--seed", type=nonnegative_int, default=default, metavar="N",
                   help=f"random seed of the road profile and the GA (default {default})")


def nonnegative_int(text: str) -> int:
    """argparse type: an integer >= 0 (a random seed)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer >= 0")
    return v


def check_out_dir(path: str | os.PathLike[str] | None, *, option: str = "--out",
                  staged: bool = True) -> Path | None:
    """Check that ``path`` can become an output folder, before any work is done.

    Call it first thing in a sub-command's ``run()`` (``calibrate`` too); ``None`` (no
    ``--out``) passes. Accepted: an existing folder, or a new one below a writable folder.
    With ``staged`` (results staged next to the folder by :func:`evride.io.staged_dir`)
    the parent of an existing folder must be writable too. Staging folders left next to
    it by killed earlier runs are removed (:func:`evride.io.remove_stale_stages`).

    Raises
    ------
    ParameterError
        ``path`` is an existing file, lies below a file, or its folder is not writable.
    """
    if path is None:
        return None
    p = Path(path)
    try:
        existing = p if p.exists() else next((a for a in p.parents if a.exists()), Path("."))
        if existing == p and not p.is_dir():
            raise ParameterError(f"{option} {str(p)!r} is an existing file; {option} names a "
                                 "folder (new or existing)")
        if not existing.is_dir():
            raise ParameterError(f"{option} {str(p)!r} lies below the file {str(existing)!r}; "
                                 f"{option} names a folder (new or existing)")
        need = [existing]
        if existing == p and staged and p.parent != p:
            need.append(p.parent)
        for d in need:
            if not os.access(d, os.W_OK | os.X_OK):
                what = "the folder itself" if d == p else f"the folder {str(d)!r}"
                raise ParameterError(f"{option} {str(p)!r}: {what} is not writable; name a "
                                     "folder you can write to")
    except OSError as exc:
        raise ParameterError(f"{option} {str(p)!r}: {exc.strerror or exc}") from None
    if p.parent.is_dir():
        from ..io import remove_stale_stages

        remove_stale_stages(p)
    return p


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a number > 0")
    return v


def unit_float(text: str) -> float:
    """argparse type: a float in [0, 1]."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be in [0, 1]")
    return v


def params_from_args(args: argparse.Namespace) -> Parameters:
    """Parameters from ``--config`` (or the paper set)."""
    return load_config(getattr(args, "config", None))


def print_json(obj: Any) -> None:
    """One JSON object on stdout (non-finite floats as ``null``, :func:`evride.io.json_safe`)."""
    from ..io import dumps_json

    sys.stdout.write(dumps_json(obj) + "\n")


def print_table(title: str, rows: list[tuple[str, Any]]) -> None:
    """A two-column table on stdout (rich)."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for k, v in rows:
        table.add_row(k, _fmt(v))
    Console(soft_wrap=True).print(table)


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e6):
            return f"{v:.4e}"
        return f"{v:.4f}".rstrip("0").rstrip(".") if abs(v) < 1e3 else f"{v:.1f}"
    return str(v)


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer >= 1")
    return v


def add_dask_options(p: argparse.ArgumentParser) -> None:
    """``--dask-workers N | --scheduler ADDR`` (mutually exclusive)."""
    where = p.add_mutually_exclusive_group()
    where.add_argument("--dask-workers", metavar="N", type=positive_int, default=None,
                       help="evaluate on a local Dask cluster of N single-threaded worker "
                       "processes")
    where.add_argument("--scheduler", metavar="ADDR", default=None,
                       help="evaluate on the Dask cluster whose scheduler is at ADDR "
                       "(tcp://HOST:PORT)")


@contextlib.contextmanager
def dask_client_from_args(args: argparse.Namespace) -> Iterator[Any]:
    """A Dask client for ``--dask-workers``/``--scheduler``, or ``None`` (in-process)."""
    if getattr(args, "dask_workers", None) is None and getattr(args, "scheduler", None) is None:
        yield None
        return
    from ..optimize.distributed import dask_client

    with dask_client(scheduler=args.scheduler, n_workers=args.dask_workers) as client:
        yield client
