"""Reading the vendored reference tables (``evride/data/reference/*.csv``): the one reader.

Battery tables, the motor map, the ISO 2631-1 filter parameters and the ISO 8608 road
classes all come through :func:`read_reference_csv` (or :func:`read_reference_rows`, the
same rows as dicts keyed by the header).
"""

from __future__ import annotations

import csv
import functools
from importlib import resources

from .errors import DataError

__all__ = ["read_reference_csv", "read_reference_rows"]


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


def read_reference_rows(name: str) -> list[dict[str, str]]:
    """The rows of a bundled reference CSV as dicts keyed by its (stripped) header."""
    header, rows = read_reference_csv(name)
    return [dict(zip(header, row, strict=False)) for row in rows]
