"""Loading bundled and user drive cycles."""

from __future__ import annotations

import csv
import difflib
import math
import re
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import DataError
from .cycle import DriveCycle

#: canonical name -> (file, description)
BUILTIN_CYCLES: dict[str, tuple[str, str]] = {
    "udds": ("udds.csv",
             "EPA Urban Dynamometer Driving Schedule (FTP-72 / LA-4), 40 CFR 86 App. I"),
    "nedc": ("nedc.csv", "NEDC, 4 x ECE-15 + EUDC, UNECE R83 Annex 4a"),
    "wltc3b": ("wltc_class3.csv", "WLTC class 3b, UN GTR 15 Annex 1"),
}

_ALIASES = {
    "udds": "udds", "ftp72": "udds", "ftp-72": "udds", "la4": "udds", "la-4": "udds",
    "nedc": "nedc",
    "wltc3": "wltc3b", "wltc3b": "wltc3b", "wltp": "wltc3b", "wltp3": "wltc3b",
    "wltc": "wltc3b", "wltc_class3": "wltc3b", "wltp_class3": "wltc3b",
}

_UNIT_FACTORS = {"km/h": 1 / 3.6, "kmh": 1 / 3.6, "kph": 1 / 3.6, "m/s": 1.0, "mps": 1.0,
                 "mph": 0.44704}


def builtin_names() -> list[str]:
    """Canonical names of the bundled cycles."""
    return list(BUILTIN_CYCLES)


def _resolve(name: str) -> str | None:
    key = name.strip().lower().replace(" ", "")
    return _ALIASES.get(key)


def load(name_or_path: str | Path, *, speed_unit: str | None = None) -> DriveCycle:
    """Load a bundled cycle by name (case-insensitive, with aliases) or a CSV file.

    Parameters
    ----------
    name_or_path : str or path
        ``udds``/``ftp72``, ``nedc``, ``wltc3``/``wltc3b``/``wltp``/``wltp3``, or a CSV path.
    speed_unit : {"km/h", "m/s", "mph"}, optional
        Speed unit of a CSV whose header does not give one.

    Raises
    ------
    DataError
        Unknown name (listing the valid ones), or a malformed CSV (naming file, line, value).
    """
    if isinstance(name_or_path, str):
        canonical = _resolve(name_or_path)
        if canonical is not None:
            fname, desc = BUILTIN_CYCLES[canonical]
            ref = resources.files("evride.cycles") / "data" / fname
            with resources.as_file(ref) as p:
                cyc = load_csv(p, speed_unit="km/h")
            return DriveCycle(cyc.time_s, cyc.speed_m_per_s, name=canonical,
                              source=f"{desc} (bundled {fname}; see PROVENANCE.md)")
    path = Path(name_or_path)
    if path.suffix.lower() == ".csv" or path.exists():
        return load_csv(path, speed_unit=speed_unit)
    names = sorted(set(_ALIASES))
    close = difflib.get_close_matches(str(name_or_path).lower(), names, n=2)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    raise DataError(
        f"unknown cycle {str(name_or_path)!r}{hint}; allowed: {', '.join(builtin_names())} "
        f"(aliases {', '.join(a for a in names if a not in BUILTIN_CYCLES)}) "
        "or a path to a .csv file"
    )


def _unit_from_header(col: str) -> str | None:
    low = col.lower()
    m = re.search(r"[\[(]\s*([a-z/]+)\s*[\])]", low)
    candidates = [m.group(1)] if m else []
    candidates += [low.split("_")[-1], low]
    for c in candidates:
        c = c.replace("kmh", "km/h").replace("kph", "km/h").replace("mps", "m/s")
        if c in _UNIT_FACTORS:
            return c
    for key in ("km/h", "m/s", "mph"):
        if key in low:
            return key
    return None


def load_csv(path: str | Path, *, speed_unit: str | None = None) -> DriveCycle:
    """Read a drive cycle from CSV: a time column (s) and a speed column.

    The header must name a time column (``time``, ``time_s``, ``t``) and a speed column
    (``speed``, ``speed_kmh``, ``speed [mph]``, ``v_m/s`` …). The speed unit comes from the
    header or from ``speed_unit``. Lines starting with ``#`` are ignored.

    Raises
    ------
    DataError
        With the file, line and offending value.
    """
    p = Path(path)
    if not p.exists():
        raise DataError(f"cycle file {str(p)!r} does not exist")
    if p.is_dir():
        raise DataError(f"cycle path {str(p)!r} is a folder, expected a .csv file")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"cannot read cycle file {str(p)!r}: {exc}") from None
    rows = [(i + 1, line) for i, line in enumerate(text.splitlines())
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise DataError(f"{p}: empty file, expected a header and at least 2 rows")
    hline, header_line = rows[0]
    header = [h.strip() for h in next(csv.reader([header_line]))]
    low = [h.lower() for h in header]
    t_idx = next((i for i, h in enumerate(low) if h in ("t", "time") or h.startswith("time")), None)
    v_idx = next((i for i, h in enumerate(low) if h.startswith(("speed", "v_", "velocity"))
                  or h in ("v", "speed")), None)
    if t_idx is None or v_idx is None:
        missing = "time" if t_idx is None else "speed"
        raise DataError(
            f"{p}:{hline}: no {missing} column in header {header!r}; expected columns like "
            "'time_s' and 'speed_kmh' (speed unit km/h, m/s or mph)"
        )
    unit = _unit_from_header(header[v_idx])
    if speed_unit is not None:
        su = speed_unit.strip().lower()
        if su not in _UNIT_FACTORS:
            raise DataError(f"speed_unit={speed_unit!r} is not allowed; choose km/h, m/s or mph")
        unit = su
    if unit is None:
        raise DataError(
            f"{p}:{hline}: speed unit not given in column {header[v_idx]!r}; name it like "
            "'speed_kmh', 'speed [m/s]' or 'speed_mph', or pass speed_unit"
        )
    factor = _UNIT_FACTORS[unit]
    times: list[float] = []
    speeds: list[float] = []
    for lineno, line in rows[1:]:
        cells = next(csv.reader([line]))
        if len(cells) <= max(t_idx, v_idx):
            raise DataError(f"{p}:{lineno}: expected {len(header)} columns, got {len(cells)}")
        try:
            t = float(cells[t_idx])
            v = float(cells[v_idx])
        except ValueError:
            raise DataError(
                f"{p}:{lineno}: not a number in {line.strip()!r}"
            ) from None
        if not math.isfinite(t):
            raise DataError(f"{p}:{lineno}: time {cells[t_idx].strip()!r} is not finite")
        if not math.isfinite(v) or v < 0:
            raise DataError(
                f"{p}:{lineno}: speed {cells[v_idx].strip()!r} must be finite and >= 0"
            )
        if times and t <= times[-1]:
            raise DataError(
                f"{p}:{lineno}: time {t:g} s is not after the previous {times[-1]:g} s; "
                "time must be strictly increasing"
            )
        times.append(t)
        speeds.append(v * factor)
    if len(times) < 2:
        raise DataError(f"{p}: {len(times)} data row(s), need at least 2")
    t_arr = np.asarray(times) - times[0]
    return DriveCycle(t_arr, np.asarray(speeds), name=p.stem, source=str(p))
