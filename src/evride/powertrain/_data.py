"""Reading the vendored reference tables (``evride/data/reference/*.csv``)."""

from __future__ import annotations

import csv
import functools
from importlib import resources

from ..errors import DataError

__all__ = ["read_reference_csv"]


@functools.cache
def read_reference_csv(name: str) -> tuple[tuple[str, ...], tuple[tuple[str, ...], ...]]:
    """Header and rows (as strings) of a bundled reference CSV; ``#`` lines are skipped.

    Cached: the files are package data and never change while the process runs.
    """
    ref = resources.files("evride") / "data" / "reference" / name
    try:
        text = ref.read_text(encoding="utf-8")
    except (OSError, FileNotFoundError) as exc:  # a broken installation, not user input
        raise DataError(f"bundled reference table {name!r} cannot be read: {exc}") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.reader(lines)
    header = tuple(h.strip() for h in next(reader))
    rows = tuple(tuple(c.strip() for c in row) for row in reader)
    return header, rows
