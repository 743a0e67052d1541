"""Parameter sweeps: many simulations or GA optimisations, one table (``evride sweep``).

Command line::

    evride sweep --config sweep.toml [--out DIR] [--dask-workers N | --scheduler ADDR] [--quiet]

writes into ``DIR`` (default ``sweep-<config stem>/``); ``--dask-workers N`` runs the points on a
local cluster of N worker processes, ``--scheduler tcp://HOST:PORT`` on an existing cluster.
From Python: ``run_sweep(load_sweep("sweep.toml"), "out")``.

A sweep file is TOML::

    base = "paper"               # parameter set the sweep starts from (default "paper")
    mode = "simulate"            # "simulate" (default) or "optimize" (one GA per point)
    cycles = ["udds", "nedc"]    # bundled names/aliases or CSV paths (default ["udds"])
    seeds = [1, 2]               # road seeds; in optimize mode also the GA seed (default [1])
    controllers = ["passive", "skyhook", "fuzzy"]   # simulate default: all three;
                                 # optimize: only "fuzzy" (the GA tunes the fuzzy controller)
    metric = "ride_index_m_s2"   # plotted metric (default ride_index_m_s2)
    duration_s = 300.0           # optional: only the first 300 s of each cycle

    [grid]                       # cartesian product over any parameter keys "section.key"
    "road.iso_class" = ["A", "B", "C"]
    "control.skyhook_damping_Ns_per_m" = [1000.0, 2000.0]

    [[points]]                   # and/or an explicit list of points
    "road.iso_class" = "D"
    "control.skyhook_damping_Ns_per_m" = 3000.0
    controller = "skyhook"       # optional: pin the point to one controller / cycle / seed
                                 # (keys controller, cycle, seed) instead of all of them

    [overrides]                  # fixed overrides, as in a config file (also accepted as
    simulation.dt_s = 0.002      # top-level [section] tables)
    optimizer.generations = 10

Keys may be written quoted (``"road.iso_class"``) or as TOML dotted keys (``road.iso_class``);
both mean section ``road``, field ``iso_class``. Every point is validated before anything runs:
an unknown key, a value of the wrong type, an empty grid or list, an unknown cycle or controller
raise :class:`~evride.errors.ConfigError` naming the key path.

Points and rows
---------------
The points are every combination of (cycle, grid/listed values, controller, seed), in that
nesting order (cycle outermost); each is one row of ``results.parquet`` / ``results.csv`` with
the columns ``point``, ``point_id``, ``cycle``, ``seed``, ``controller``, the swept keys (by their
key path; list values as JSON text) and the docs/design.md §6 metrics (``objective`` = J of Eq. 16
normalised by the non-optimised fuzzy controller on the same cycle, road and parameters), then
the extra ride metrics (weighted RMS components, actuator energies, ``airborne_fraction``,
``diverged``). In optimize mode the metrics are those of the GA's best controller, plus
``objective_reference`` (J of the non-optimised controller), ``ga_generations``,
``ga_evaluations``, ``ga_stop_reason`` and ``best_genes`` (JSON).

Resume
------
Each finished point is written atomically to ``OUT/points/<point_id>.json`` (point_id = SHA-256
of the mode, the cycle samples, the seed, the controller and the full resolved parameters).
A rerun reuses the stored points and computes only the others; the table is always built from
the stored records, so an interrupted and resumed sweep gives exactly the table of an
uninterrupted one (floats round-trip exactly through JSON).

Batching
--------
Simulated points that share the cycle, seed and every parameter except
``control.skyhook_damping_Ns_per_m`` share one :class:`~evride.optimize.StudyEvaluator` (one
road and plant preparation) and are evaluated with one batched kernel call per controller kind:
all skyhook gains at once, the passive car once, the non-optimised fuzzy controller once (it is
also the objective's reference). Every run reaches the battery through
:func:`evride.coupling.couple` (inside the evaluator). On a Dask cluster each such group is one
task; in optimize mode each point is one task running its GA on one worker.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import json
import logging
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._version import __version__
from .config import apply_overrides, read_toml
from .control.base import CONTROLLER_NAMES, PAPER_CONTROLLER_NAMES
from .cycles import DriveCycle
from .errors import ConfigError, EvrideError, ParameterError
from .io import atomic_write_bytes, atomic_write_json, atomic_write_text
from .params import SECTION_TYPES, Parameters, get_parameter_set

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from distributed import Client

__all__ = [
    "MODES",
    "RESULT_METRICS",
    "SweepPoint",
    "SweepProgress",
    "SweepResult",
    "SweepSpec",
    "load_sweep",
    "parse_sweep",
    "run_sweep",
]

logger = logging.getLogger(__name__)

MODES = ("simulate", "optimize")

#: docs/design.md §6 metric keys, in table order (``objective`` last).
RESULT_METRICS = (
    "distance_km", "duration_s", "max_speed_kmh",
    "battery_energy_out_kwh", "battery_energy_in_kwh", "net_battery_energy_kwh", "wh_per_km",
    "soc_init", "soc_end", "ah_throughput", "q_loss_pct",
    "ride_index_m_s2", "max_travel_front_mm", "max_travel_rear_mm",
    "avg_power_consumed_w", "avg_power_regenerated_w", "objective",
)

POINT_FORMAT = "evride-sweep-point"
POINT_FORMAT_VERSION = 1

_TOP_KEYS = ("base", "mode", "cycles", "seeds", "controllers", "metric", "duration_s", "grid",
             "points", "overrides")
_POINT_PINS = ("cycle", "seed", "controller")
#: the only parameter a batch of controllers can vary inside one kernel call
_BATCHED_KEY = ("control", "skyhook_damping_Ns_per_m")


# --------------------------------------------------------------------------------------------
# the sweep file
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SweepPoint:
    """One point of a sweep: a cycle, a seed, a controller and parameter values.

    Attributes
    ----------
    index : int
        Row number in the results table.
    cycle : str
        The cycle as named in the sweep file (bundled name or path).
    seed : int
        Road seed (and GA seed in optimize mode).
    controller : str
        ``"passive"``, ``"skyhook"`` or ``"fuzzy"``.
    values : dict
        Swept key path → value of this point (only the swept keys).
    params : Parameters
        Fully resolved parameters (base + overrides + values).
    point_id : str
        Hex SHA-256 of everything the point's result depends on.
    """

    index: int
    cycle: str
    seed: int
    controller: str
    values: dict[str, Any]
    params: Parameters
    point_id: str


@dataclass(frozen=True, eq=False)
class SweepSpec:
    """A parsed, validated sweep (see the module notes for the file format).

    Attributes
    ----------
    mode : str
        ``"simulate"`` or ``"optimize"``.
    base : str
        Name of the base parameter set.
    metric : str
        Metric plotted against the swept keys.
    swept_keys : tuple of str
        Key paths varied by ``[grid]`` and ``[[points]]``, in file order.
    cycles : dict of str to DriveCycle
        The loaded (and possibly shortened) cycles by the name used in the file.
    points : tuple of SweepPoint
        Every point, in table order.
    source : str
        Where the spec came from (file path), for messages.
    """

    mode: str
    base: str
    metric: str
    swept_keys: tuple[str, ...]
    cycles: dict[str, DriveCycle]
    points: tuple[SweepPoint, ...]
    source: str = "sweep"


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep TOML file.

    Raises
    ------
    ConfigError
        Missing or malformed file, or any invalid entry (the message names the key path).
    """
    return parse_sweep(read_toml(path), source=str(path), base_dir=Path(path).parent)


def _fail(source: str, msg: str) -> ConfigError:
    return ConfigError(f"{source}: {msg}")


def _flatten(table: Mapping[str, Any], source: str, where: str) -> dict[str, Any]:
    """``{"road": {"iso_class": v}}`` or ``{"road.iso_class": v}`` → ``{"road.iso_class": v}``."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if "." in key:
            path = key
        elif isinstance(value, dict):
            for sub, v in value.items():
                if isinstance(v, dict):
                    raise _fail(source, f"{where}: {key}.{sub} is a table; expected section.key")
                path = f"{key}.{sub}"
                if path in out:
                    raise _fail(source, f"{where}: {path} is given twice")
                out[path] = v
            continue
        else:
            raise _fail(source, f"{where}: key {key!r} must be a key path 'section.key' "
                                f"(sections: {', '.join(SECTION_TYPES)})")
        if path in out:
            raise _fail(source, f"{where}: {path} is given twice")
        out[path] = value
    for path in out:
        name = path.partition(".")[2]
        if not name or "." in name:
            raise _fail(source, f"{where}: key {path!r} must be 'section.key'")
    return out


def _nest(flat: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    nested: dict[str, dict[str, Any]] = {}
    for path, value in flat.items():
        section, _, name = path.partition(".")
        nested.setdefault(section, {})[name] = value
    return nested


def _str_list(data: Mapping[str, Any], key: str, default: Sequence[str], source: str) -> list[str]:
    value = data.get(key, list(default))
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise _fail(source, f"{key} must be a non-empty list of strings, got {value!r}")
    for i, v in enumerate(value):
        if not isinstance(v, str) or not v:
            raise _fail(source, f"{key}[{i}] must be a non-empty string, got {v!r}")
    return value


def _seed(value: Any, source: str, where: str) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < 0:
        raise _fail(source, f"{where} must be an integer >= 0, got {value!r}")
    return value


def _controller(value: Any, mode: str, source: str, where: str) -> str:
    if not isinstance(value, str) or value.lower() not in CONTROLLER_NAMES:
        raise _fail(source, f"{where}: unknown controller {value!r}; allowed: "
                            f"{', '.join(CONTROLLER_NAMES)}")
    name = value.lower()
    if mode == "optimize" and name != "fuzzy":
        raise _fail(source, f"{where}: {name!r} cannot be optimised; mode 'optimize' tunes the "
                            "fuzzy controller (controllers = [\"fuzzy\"])")
    return name


def _cycle_digest(cycle: DriveCycle) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(cycle.time_s, dtype=float).tobytes())
    h.update(np.ascontiguousarray(cycle.speed_m_per_s, dtype=float).tobytes())
    return h.hexdigest()


def _point_id(mode: str, cycle_digest: str, seed: int, controller: str,
              params: Parameters) -> str:
    pd_ = params.to_dict()
    if mode == "simulate":
        # the GA settings do not change a simulated point
        pd_.pop("optimizer", None)
    doc = {"format": POINT_FORMAT, "version": POINT_FORMAT_VERSION, "mode": mode,
           "cycle": cycle_digest, "seed": seed, "controller": controller, "params": pd_}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def parse_sweep(data: Mapping[str, Any], *, source: str = "sweep",
                base_dir: Path | None = None) -> SweepSpec:
    """Validate a sweep given as a dict (the parsed TOML) and resolve all its points.

    Parameters
    ----------
    data : mapping
        Parsed sweep file (see the module notes).
    source : str
        Name used in error messages (the file path).
    base_dir : path, optional
        Folder a relative cycle CSV path is looked up in (the sweep file's folder) when it
        does not exist relative to the working folder.

    Raises
    ------
    ConfigError
        On any invalid entry; the message names the key path and what is allowed.
    """
    from . import cycles as _cycles

    data = dict(data)
    unknown = [k for k in data if k not in _TOP_KEYS and k not in SECTION_TYPES]
    if unknown:
        import difflib

        close = difflib.get_close_matches(unknown[0], [*_TOP_KEYS, *SECTION_TYPES], n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise _fail(source, f"unknown key {unknown[0]!r}{hint}; allowed: {', '.join(_TOP_KEYS)} "
                            f"and parameter sections [{'], ['.join(SECTION_TYPES)}]")

    base = data.get("base", "paper")
    if not isinstance(base, str):
        raise _fail(source, f"base must be a string naming a parameter set, got {base!r}")
    try:
        base_params = get_parameter_set(base)
    except EvrideError as exc:
        raise _fail(source, f"base: {exc}") from None

    mode = data.get("mode", "simulate")
    if mode not in MODES:
        raise _fail(source, f"mode {mode!r} unknown; allowed: {', '.join(MODES)}")

    metric = data.get("metric", "ride_index_m_s2")
    if metric not in RESULT_METRICS:
        raise _fail(source, f"metric {metric!r} unknown; allowed: {', '.join(RESULT_METRICS)}")

    duration = data.get("duration_s")
    if duration is not None and (not isinstance(duration, (int, float))
                                 or isinstance(duration, bool) or not math.isfinite(duration)
                                 or duration <= 0):
        raise _fail(source, f"duration_s must be a number > 0, got {duration!r}")

    # cycles: loaded now, so that a typo fails before any work
    cycle_names = _str_list(data, "cycles", ["udds"], source)
    loaded: dict[str, DriveCycle] = {}
    for i, name in enumerate(cycle_names):
        if name in loaded:
            raise _fail(source, f"cycles[{i}]: {name!r} is listed twice")
        loaded[name] = _load_cycle(name, duration, source, f"cycles[{i}]", base_dir, _cycles)

    seeds_raw = data.get("seeds", [1])
    seeds_list = [seeds_raw] if isinstance(seeds_raw, int) else seeds_raw
    if not isinstance(seeds_list, list) or not seeds_list:
        raise _fail(source, f"seeds must be a non-empty list of integers >= 0, got {seeds_raw!r}")
    seeds = [_seed(s, source, f"seeds[{i}]") for i, s in enumerate(seeds_list)]

    default_ctrl = ["fuzzy"] if mode == "optimize" else list(PAPER_CONTROLLER_NAMES)
    controllers = [_controller(c, mode, source, f"controllers[{i}]")
                   for i, c in enumerate(_str_list(data, "controllers", default_ctrl, source))]

    # fixed overrides: [overrides] and top-level [section] tables
    overrides: dict[str, Any] = {}
    if "overrides" in data:
        if not isinstance(data["overrides"], dict):
            raise _fail(source, "[overrides] must be a table of section.key = value")
        overrides = _flatten(data["overrides"], source, "[overrides]")
    for section in SECTION_TYPES:
        if section in data:
            if not isinstance(data[section], dict):
                raise _fail(source, f"[{section}] must be a table of key = value pairs")
            for k, v in _flatten({section: data[section]}, source, f"[{section}]").items():
                if k in overrides:
                    raise _fail(source, f"{k} is given twice (in [overrides] and [{section}])")
                overrides[k] = v
    fixed = _apply(base_params, overrides, f"{source} [overrides]")

    combos, swept = _value_sets(data, source)
    # each value on its own first (once per distinct value, not per combination), so that a
    # message points at the value rather than at the combination it first appears in
    coerced: dict[tuple[str, str], Any] = {}
    for values, _pins, where in combos:
        loc = "[grid]" if where.startswith("[grid]") else where
        for key, value in values.items():
            if (key, repr(value)) not in coerced:
                one = _apply(fixed, {key: value}, f"{source} {loc} {key} = {value!r}")
                section, _, name = key.partition(".")
                coerced[key, repr(value)] = getattr(getattr(one, section), name)
    for key in swept:
        if key in overrides:
            raise _fail(source, f"{key} is both swept and fixed in the overrides; keep one")
        if mode == "simulate" and key.startswith("optimizer."):
            raise _fail(source, f"{key} is swept but has no effect in mode 'simulate'")

    for _values, pins, where in combos:
        if "cycle" in pins and pins["cycle"] not in loaded:
            raise _fail(source, f"{where}.cycle {pins['cycle']!r} is not one of cycles "
                                f"{cycle_names}")
    digests = {name: _cycle_digest(c) for name, c in loaded.items()}
    points: list[SweepPoint] = []
    resolved: dict[int, Parameters] = {}
    for cycle_name in cycle_names:
        for vi, (values, pins, where) in enumerate(combos):
            if pins.get("cycle", cycle_name) != cycle_name:
                continue
            if vi not in resolved:
                resolved[vi] = _combine(fixed, values, coerced, f"{source} {where} {values}")
            for ctrl in [pins["controller"]] if "controller" in pins else controllers:
                for seed in [pins["seed"]] if "seed" in pins else seeds:
                    pid = _point_id(mode, digests[cycle_name], seed, ctrl, resolved[vi])
                    points.append(SweepPoint(index=len(points), cycle=cycle_name, seed=seed,
                                             controller=ctrl, values=dict(values),
                                             params=resolved[vi], point_id=pid))
    if not points:
        raise _fail(source, "the sweep has no points")
    return SweepSpec(mode=mode, base=base, metric=metric, swept_keys=tuple(swept),
                     cycles=loaded, points=tuple(points), source=source)


def _combine(params: Parameters, values: Mapping[str, Any],
             coerced: Mapping[tuple[str, str], Any], where: str) -> Parameters:
    """``params`` with the (already type-checked) ``values``; checks their combination."""
    changes: dict[str, dict[str, Any]] = {}
    for key, value in values.items():
        section, _, name = key.partition(".")
        changes.setdefault(section, {})[name] = coerced[key, repr(value)]
    try:
        # Parameters.replace re-runs each section's physical checks (e.g. n_min < n_max)
        return params.replace(**changes)
    except ParameterError as exc:
        raise ConfigError(f"{where}: invalid combination: {exc}") from None


def _apply(params: Parameters, flat: Mapping[str, Any], where: str) -> Parameters:
    """:func:`~evride.config.apply_overrides` with ``where`` in front of every message."""
    try:
        return apply_overrides(params, _nest(flat), source=where)
    except ConfigError as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith(where) else f"{where}: {msg}") from None


def _load_cycle(name: str, duration: float | None, source: str, where: str,
                base_dir: Path | None, cycles_mod: Any) -> DriveCycle:
    """A bundled cycle, or a CSV relative to the working folder, else to the sweep file."""
    target: str | Path = name
    p = Path(name)
    if base_dir is not None and p.suffix.lower() == ".csv" and not p.is_absolute() \
            and not p.exists() and (base_dir / p).exists():
        target = base_dir / p
    try:
        cyc = cycles_mod.load(target)
        if duration is not None:
            cyc = cyc.head(float(duration))
    except EvrideError as exc:
        raise _fail(source, f"{where}: {exc}") from None
    return cyc


def _value_sets(data: Mapping[str, Any], source: str
                ) -> tuple[list[tuple[dict[str, Any], dict[str, Any], str]], list[str]]:
    """(values, pins, where) of the grid product followed by the listed points."""
    swept: list[str] = []
    combos: list[tuple[dict[str, Any], dict[str, Any], str]] = []
    if "grid" in data:
        grid_raw = data["grid"]
        if not isinstance(grid_raw, dict):
            raise _fail(source, "[grid] must be a table of section.key = [values]")
        grid = _flatten(grid_raw, source, "[grid]")
        if not grid:
            raise _fail(source, "[grid] is empty; give at least one section.key = [values] "
                                "or leave [grid] out")
        for key, values in grid.items():
            if not isinstance(values, list):
                raise _fail(source, f"[grid] {key} must be a list of values, got {values!r}")
            if not values:
                raise _fail(source, f"[grid] {key} is an empty list; give at least one value")
            swept.append(key)
        keys = list(grid)
        for i, combo in enumerate(itertools.product(*(grid[k] for k in keys))):
            combos.append((dict(zip(keys, combo, strict=True)), {}, f"[grid] point {i}"))
    if "points" in data:
        listed = data["points"]
        if not isinstance(listed, list) or not listed or not all(isinstance(p, dict)
                                                                 for p in listed):
            raise _fail(source, "points must be a non-empty array of tables ([[points]])")
        mode = data.get("mode", "simulate")
        for i, entry in enumerate(listed):
            where = f"points[{i}]"
            pins: dict[str, Any] = {}
            body = dict(entry)
            if "cycle" in body:
                c = body.pop("cycle")
                if not isinstance(c, str):
                    raise _fail(source, f"{where}.cycle must be a string, got {c!r}")
                pins["cycle"] = c
            if "seed" in body:
                pins["seed"] = _seed(body.pop("seed"), source, f"{where}.seed")
            if "controller" in body:
                pins["controller"] = _controller(body.pop("controller"), mode, source,
                                                 f"{where}.controller")
            values = _flatten(body, source, where)
            for key in values:
                if key not in swept:
                    swept.append(key)
            combos.append((values, pins, where))
    if not combos:
        combos.append(({}, {}, "base point"))
    return combos, swept


# --------------------------------------------------------------------------------------------
# evaluation
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Group:
    """Points evaluated together: one evaluator, one batched kernel call per controller kind."""

    cycle: DriveCycle
    params: Parameters
    seed: int
    mode: str
    points: tuple[tuple[str, str, float], ...]  # (point_id, controller, skyhook damping)


def _group_key(point: SweepPoint, mode: str) -> str:
    if mode == "optimize":
        return point.point_id
    d = point.params.to_dict()
    d.pop("optimizer", None)
    d[_BATCHED_KEY[0]].pop(_BATCHED_KEY[1])
    return json.dumps({"c": point.cycle, "s": point.seed, "p": d}, sort_keys=True, default=str)


def _make_groups(spec: SweepSpec, pending: Iterable[SweepPoint]) -> list[_Group]:
    groups: dict[str, list[SweepPoint]] = {}
    for p in pending:
        groups.setdefault(_group_key(p, spec.mode), []).append(p)
    out = []
    for members in groups.values():
        first = members[0]
        out.append(_Group(cycle=spec.cycles[first.cycle], params=first.params, seed=first.seed,
                          mode=spec.mode,
                          points=tuple((m.point_id, m.controller,
                                        m.params.control.skyhook_damping_Ns_per_m)
                                       for m in members)))
    return out


def _make_evaluator(cycle: DriveCycle, params: Parameters, seed: int) -> Any:
    from .optimize import StudyEvaluator

    return StudyEvaluator(cycle, params, seed=seed)


def _simulate_group(group: _Group) -> dict[str, dict[str, Any]]:
    """point_id → metrics of every point of a simulate group."""
    from .control import ControllerBatch, make
    from .coupling import candidate_metrics
    from .objective import ObjectiveReference, objective_value

    ev = _make_evaluator(group.cycle, group.params, group.seed)
    # The non-optimised fuzzy controller is also the objective's reference: make("fuzzy") is
    # the controller of the default genes the optimiser starts from, bit for bit.
    fz = ev.evaluate(make("fuzzy", group.params))
    try:
        reference = ObjectiveReference.from_metrics(fz, index=0)
    except EvrideError as exc:
        logger.warning("no objective reference for this point (%s); objective = NaN", exc)
        reference = None

    results: dict[str, dict[str, Any]] = {}

    def store(pid: str, metrics: Mapping[str, np.ndarray], i: int) -> None:
        row: dict[str, Any] = candidate_metrics(metrics, i)
        if reference is None:
            row["objective"] = math.nan
        else:
            J = objective_value({k: np.atleast_1d(v)[i:i + 1] for k, v in metrics.items()},
                                reference, group.params.objective)
            row["objective"] = float(J[0])
        results[pid] = row

    kinds = {c for _, c, _ in group.points}
    if "passive" in kinds:
        passive = ev.evaluate(make("passive", group.params))
    if "skyhook" in kinds:
        # the group's points differ only in the gain: one batch of all the gains swept
        gains = sorted({c for _, k, c in group.points if k == "skyhook"})
        sky = ev.evaluate(ControllerBatch.skyhook(np.asarray(gains, dtype=float)))
    for pid, kind, c in group.points:
        if kind == "passive":
            store(pid, passive, 0)
        elif kind == "skyhook":
            store(pid, sky, gains.index(c))
        else:
            store(pid, fz, 0)
    return results


def _optimize_group(group: _Group) -> dict[str, dict[str, Any]]:
    """point_id → metrics of the GA's best controller (one point per group)."""
    from .optimize import optimize_controller

    (pid, _, _), = group.points
    ev = _make_evaluator(group.cycle, group.params, group.seed)
    res = optimize_controller(ev, group.params, seed=group.seed, progress=False)
    row = {k: (bool(v) if k == "diverged" else float(v)) for k, v in res.best_metrics.items()}
    row["objective"] = float(res.best_J)
    row["objective_reference"] = float(res.reference_terms["J"])
    row["ga_generations"] = int(res.generations_run)
    row["ga_evaluations"] = int(res.history["n_evals"].iloc[-1]) if len(res.history) else 0
    row["ga_stop_reason"] = str(res.stop_reason)
    row["best_genes"] = json.dumps([float(x) for x in res.best_genes])
    return {pid: row}


def _evaluate_group(group: _Group, numba_threads: int | None = None) -> dict[str, dict[str, Any]]:
    """Evaluate one group (in process or as a Dask task)."""
    if numba_threads is not None:
        from .optimize.distributed import _limit_numba_threads

        _limit_numba_threads(numba_threads)
    if group.mode == "optimize":
        return _optimize_group(group)
    return _simulate_group(group)


# --------------------------------------------------------------------------------------------
# running
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepProgress:
    """State of a running sweep, passed to the progress callback after each stored point.

    Attributes
    ----------
    done, total : int
        Points finished (stored or reused) and in the sweep.
    computed, reused : int
        Of ``done``: computed in this run, taken from an earlier run.
    elapsed_s : float
        Wall time of this run so far.
    eta_s : float
        Estimated time to the end (NaN before the first computed point).
    """

    done: int
    total: int
    computed: int
    reused: int
    elapsed_s: float
    eta_s: float


@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per point (see the module notes for the columns).
    out_dir : pathlib.Path
        The results folder.
    files : list of pathlib.Path
        Files written (relative to ``out_dir``), the per-point records excluded.
    n_computed, n_reused : int
        Points computed in this run and reused from stored records.
    wall_s : float
        Wall time of the run.
    """

    table: pd.DataFrame
    out_dir: Path
    files: list[Path] = field(default_factory=list)
    n_computed: int = 0
    n_reused: int = 0
    wall_s: float = 0.0


def _record_path(out: Path, point_id: str) -> Path:
    return out / "points" / f"{point_id}.json"


def _read_record(path: Path, point_id: str) -> dict[str, Any] | None:
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(obj, dict) or obj.get("format") != POINT_FORMAT \
            or obj.get("point_id") != point_id or not isinstance(obj.get("metrics"), dict):
        return None
    # JSON carries non-finite metrics as null (io.json_safe); a reused point must give the
    # same table as a computed one, so null comes back as NaN.
    return {k: float("nan") if v is None else v for k, v in obj["metrics"].items()}


def run_sweep(spec: SweepSpec, out_dir: str | Path, *, client: Client | None = None,
              progress: Callable[[SweepProgress], None] | None = None,
              numba_threads: int | None = 1) -> SweepResult:
    """Run (or resume) a sweep and write its table and plot.

    Parameters
    ----------
    spec : SweepSpec
        From :func:`load_sweep` / :func:`parse_sweep`.
    out_dir : path
        Results folder: ``results.parquet``, ``results.csv``, ``sweep_<metric>.png`` and the
        per-point records ``points/<point_id>.json`` (each written atomically).
    client : distributed.Client, optional
        Evaluate the groups of points as tasks on this Dask cluster; default in process.
    progress : callable, optional
        Called with a :class:`SweepProgress` after each point is stored (and once at the start
        for the reused ones). An exception raised there stops the sweep; the points stored so
        far are kept for the next run.
    numba_threads : int or None
        Numba threads of a task on a Dask worker (default 1; see
        :mod:`evride.optimize.distributed`). Ignored in process.

    Returns
    -------
    SweepResult
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    records: dict[str, dict[str, Any]] = {}
    for p in spec.points:
        if p.point_id not in records:
            rec = _read_record(_record_path(out, p.point_id), p.point_id)
            if rec is not None:
                records[p.point_id] = rec
    pending_ids = {p.point_id for p in spec.points} - set(records)
    total = len(spec.points)
    count = {pid: 0 for pid in pending_ids}
    for p in spec.points:
        if p.point_id in count:
            count[p.point_id] += 1
    reused = total - sum(count.values())
    computed = 0

    def report() -> None:
        if progress is None:
            return
        elapsed = time.perf_counter() - t0
        remaining = total - reused - computed
        eta = elapsed / computed * remaining if computed else math.nan
        progress(SweepProgress(done=reused + computed, total=total, computed=computed,
                               reused=reused, elapsed_s=elapsed, eta_s=eta))

    def store(pid: str, metrics: dict[str, Any], wall_s: float) -> None:
        nonlocal computed
        atomic_write_json(_record_path(out, pid), {
            "format": POINT_FORMAT, "version": POINT_FORMAT_VERSION, "point_id": pid,
            "evride_version": __version__, "wall_s": wall_s, "metrics": metrics})
        records[pid] = metrics
        computed += count[pid]
        report()

    pending_points = [p for p in spec.points if p.point_id in pending_ids]
    # one group per distinct point id set (duplicates of a point are computed once)
    seen: set[str] = set()
    unique = [p for p in pending_points if not (p.point_id in seen or seen.add(p.point_id))]
    groups = _make_groups(spec, unique)
    out.mkdir(parents=True, exist_ok=True)
    report()
    if client is None:
        for g in groups:
            tg = time.perf_counter()
            res = _evaluate_group(g)
            wall = (time.perf_counter() - tg) / len(res)
            for pid, _, _ in g.points:
                store(pid, res[pid], wall)
    else:
        _run_on_dask(client, groups, store, numba_threads)

    table = _table(spec, records)
    files = _write_outputs(spec, table, out)
    return SweepResult(table=table, out_dir=out, files=files, n_computed=computed,
                       n_reused=reused, wall_s=time.perf_counter() - t0)


def _run_on_dask(client: Client, groups: list[_Group],
                 store: Callable[[str, dict[str, Any], float], None],
                 numba_threads: int | None) -> None:
    from distributed import as_completed

    futures = {}
    for i, g in enumerate(groups):
        fut = client.submit(_timed_group, g, numba_threads, pure=False,
                            key=f"evride-sweep-{g.points[0][0][:12]}-{i}")
        futures[fut] = g
    try:
        # loop given: the client need not be the default one (set_as_default=False)
        for fut in as_completed(futures, loop=client.loop):
            res, wall = fut.result()
            g = futures[fut]
            for pid, _, _ in g.points:
                store(pid, res[pid], wall / len(res))
    except BaseException:
        client.cancel(list(futures))
        raise


def _timed_group(group: _Group, numba_threads: int | None) -> tuple[dict[str, Any], float]:
    t = time.perf_counter()
    res = _evaluate_group(group, numba_threads)
    return res, time.perf_counter() - t


def _cell(value: Any) -> Any:
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    return value


def _table(spec: SweepSpec, records: Mapping[str, dict[str, Any]]) -> pd.DataFrame:
    import pandas as pd

    rows = []
    extra: list[str] = []
    for p in spec.points:
        m = records[p.point_id]
        row: dict[str, Any] = {"point": p.index, "point_id": p.point_id, "cycle": p.cycle,
                               "seed": p.seed, "controller": p.controller}
        for key in spec.swept_keys:
            if key in p.values:
                row[key] = _cell(p.values[key])
            else:
                # a listed point that does not set a swept key takes the resolved value
                section, _, name = key.partition(".")
                row[key] = _cell(getattr(getattr(p.params, section), name))
        for k in RESULT_METRICS:
            row[k] = m.get(k, math.nan)
        for k, v in m.items():
            if k not in RESULT_METRICS:
                if k not in extra:
                    extra.append(k)
                row[k] = v
        rows.append(row)
    cols = ["point", "point_id", "cycle", "seed", "controller", *spec.swept_keys,
            *RESULT_METRICS, *extra]
    return pd.DataFrame(rows, columns=cols)


def _write_outputs(spec: SweepSpec, table: pd.DataFrame, out: Path) -> list[Path]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = pa.BufferOutputStream()
    pq.write_table(pa.Table.from_pandas(table, preserve_index=False), buf)
    atomic_write_bytes(out / "results.parquet", buf.getvalue().to_pybytes())
    atomic_write_text(out / "results.csv", table.to_csv(index=False, float_format="%.17g"))
    plot_name = f"sweep_{spec.metric}.png"
    atomic_write_bytes(out / plot_name, _plot(spec, table))
    return [Path("results.parquet"), Path("results.csv"), Path(plot_name)]


def _plot(spec: SweepSpec, table: pd.DataFrame) -> bytes:
    """PNG of the metric against the first swept key, a panel per cycle.

    One line per controller and combination of the other swept keys; with several seeds the
    line is the seed mean and the bars span min..max. Without swept keys: bars per controller.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    metric = spec.metric
    cycles = list(dict.fromkeys(table["cycle"]))
    fig = Figure(figsize=(5.0 * len(cycles), 3.8), layout="constrained")
    axes = fig.subplots(1, len(cycles), squeeze=False)[0]
    x_key = spec.swept_keys[0] if spec.swept_keys else None
    others = list(spec.swept_keys[1:])
    for ax, cyc in zip(axes, cycles, strict=True):
        sub = table[table["cycle"] == cyc]
        if x_key is None:
            stats = sub.groupby("controller", sort=False)[metric].agg(["mean", "min", "max"])
            pos = np.arange(len(stats))
            ax.bar(pos, stats["mean"], yerr=[stats["mean"] - stats["min"],
                                             stats["max"] - stats["mean"]], capsize=3)
            ax.set_xticks(pos, list(stats.index))
        else:
            xs = list(dict.fromkeys(sub[x_key]))
            numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xs)
            pos_of = {v: (float(v) if numeric else float(i)) for i, v in enumerate(xs)}
            for label, line in sub.groupby(["controller", *others], sort=False):
                lab = label if isinstance(label, tuple) else (label,)
                stats = line.groupby(x_key, sort=False)[metric].agg(["mean", "min", "max"])
                order = sorted(stats.index, key=lambda v: pos_of[v])
                stats = stats.loc[order]
                x = [pos_of[v] for v in stats.index]
                name = ", ".join([str(lab[0]), *(f"{k}={v}" for k, v in zip(others, lab[1:],
                                                                           strict=True))])
                ax.errorbar(x, stats["mean"], yerr=[stats["mean"] - stats["min"],
                                                    stats["max"] - stats["mean"]],
                            marker="o", capsize=3, label=name)
            if not numeric:
                ax.set_xticks([pos_of[v] for v in xs], [str(v) for v in xs])
            ax.set_xlabel(x_key)
            ax.legend(fontsize="small")
        ax.set_title(str(cyc))
        ax.set_ylabel(metric)
        ax.grid(True, alpha=0.3)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()
