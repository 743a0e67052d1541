"""``evride simulate``: one closed-loop ride over a drive cycle (passive, skyhook or fuzzy).

The run is the coupled :class:`evride.Simulation`: ride metrics and, through
:func:`evride.coupling.couple`, the battery and fade of the same run (traction + aux +
actuator electric power).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from .. import cycles as _cycles
from ..control.base import CONTROLLER_NAMES
from ..params.road import ISO_CLASSES, STOP_HANDLING
from ._common import (
    add_config_option,
    add_output_options,
    add_seed_option,
    params_from_args,
    positive_float,
    print_json,
    print_table,
)

# (metric key, table label)
_ROWS: tuple[tuple[str, str], ...] = (
    ("ride_index_m_s2", "ride index RI (m/s²)"),
    ("a_z_w_rms_m_s2", "Wk-weighted heave RMS (m/s²)"),
    ("a_pitch_w_rms_rad_s2", "We-weighted pitch RMS (rad/s²)"),
    ("a_roll_w_rms_rad_s2", "We-weighted roll RMS (rad/s²)"),
    ("max_travel_front_mm", "max suspension travel, front (mm)"),
    ("max_travel_rear_mm", "max suspension travel, rear (mm)"),
    ("avg_power_consumed_w", "actuator power consumed, mean (W)"),
    ("avg_power_regenerated_w", "actuator power regenerated, mean (W)"),
    ("actuator_energy_electric_J", "actuator electric energy, net (J)"),
    ("airborne_fraction", "time with a wheel airborne (fraction)"),
    ("tyre_load_rms_N", "dynamic tyre load RMS (N)"),
    ("diverged", "diverged"),
    ("net_battery_energy_kwh", "net battery energy, incl. actuators (kWh)"),
    ("soc_end", "SOC end"),
    ("ah_throughput", "Ah throughput (Ah)"),
    ("q_loss_pct", "Q_loss, this cycle (%)"),
)


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``simulate`` sub-command."""
    p = sub.add_parser(
        "simulate", help="closed-loop full-car ride over a drive cycle",
        description="Simulate the 7-DOF full car with the chosen corner controllers over a "
                    "drive cycle on an ISO 8608 road and report ride comfort (ISO 2631-1 "
                    "ride index), suspension travel and actuator power (paper section 3).")
    p.add_argument("--cycle", default="udds", metavar="CYCLE",
                   help="one of " + ", ".join(_cycles.builtin_names())
                        + " (aliases allowed) or a CSV file (default udds)")
    p.add_argument("--controller", default="fuzzy", choices=CONTROLLER_NAMES,
                   help="corner controller (default fuzzy, the non-optimised one)")
    p.add_argument("--road-class", default=None, metavar="CLASS",
                   type=lambda s: s.strip().upper(),
                   help=f"ISO 8608 road class, one of {', '.join(ISO_CLASSES)} "
                        "(default from the parameters, A)")
    p.add_argument("--stop-handling", default=None, choices=STOP_HANDLING,
                   help="road input while stopped: 'zero' (paper) or 'hold' (default from "
                        "the parameters)")
    p.add_argument("--dt", type=positive_float, default=None, metavar="SECONDS",
                   help="simulation step in s (default from the parameters, 0.002)")
    p.add_argument("--output-dt", type=positive_float, default=None, metavar="SECONDS",
                   help="interval of the time series written by --out, a multiple of the step "
                        "(default from the parameters, 0.02)")
    p.add_argument("--duration", type=positive_float, default=None, metavar="SECONDS",
                   help="simulate only the first SECONDS of the cycle")
    add_seed_option(p)
    add_config_option(p)
    add_output_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``evride simulate``."""
    from ._common import check_out_dir
    check_out_dir(args.out)  # a bad --out fails before any work
    from ..simulation import Simulation
    from ..suspension import RIDE_METRIC_KEYS as RIDE_KEYS

    params = params_from_args(args)
    road: dict[str, Any] = {}
    if args.road_class is not None:
        road["iso_class"] = args.road_class
    if args.stop_handling is not None:
        road["stop_handling"] = args.stop_handling
    sim: dict[str, Any] = {}
    if args.dt is not None:
        sim["dt_s"] = args.dt
        # Keep the default output interval valid for any step: the nearest whole multiple.
        if args.output_dt is None:
            out_dt = params.simulation.output_dt_s
            sim["output_dt_s"] = max(1, round(out_dt / args.dt)) * args.dt
    if args.output_dt is not None:
        sim["output_dt_s"] = args.output_dt
    sections: dict[str, dict[str, Any]] = {}
    if road:
        sections["road"] = road
    if sim:
        sections["simulation"] = sim
    if sections:
        params = params.replace(**sections)  # ParameterError → one line, exit 2

    cycle = _cycles.load(args.cycle)
    if args.duration is not None:
        cycle = cycle.head(args.duration)
    simulation = Simulation(params, cycle, controller=args.controller, seed=args.seed)
    result = simulation.run()
    # the ride keys first (in their order, as before the run was coupled), then the battery's
    metrics = {k: result.metrics[k] for k in RIDE_KEYS if k in result.metrics}
    metrics.update((k, v) for k, v in result.metrics.items() if k not in metrics)
    summary = {
        "cycle": cycle.name, "controller": args.controller, "seed": args.seed,
        "road_class": params.road.iso_class, "stop_handling": params.road.stop_handling,
        "dt_s": params.simulation.dt_s, "duration_s": simulation.ride_setup().duration_s,
        "metrics": _json_ready(metrics),
    }

    if args.out is not None:
        from ..io import atomic_write_json, staged_dir

        with staged_dir(args.out) as stage:
            result.to_dataframe("ride").to_csv(
                stage / f"{cycle.name}_{args.controller}_ride.csv", index=False)
            atomic_write_json(stage / f"{cycle.name}_{args.controller}_summary.json",
                              {**summary, "parameters": params.to_dict()})

    if args.json:
        print_json(summary["metrics"])
        return 0
    print_table(
        f"evride simulate: {cycle.name}, {args.controller}, ISO class {params.road.iso_class}, "
        f"seed {args.seed}",
        [(label, metrics[key]) for key, label in _ROWS],
    )
    if args.out is not None:
        print(f"wrote 2 files to {args.out}")
    return 0


def _json_ready(obj: dict[str, Any]) -> dict[str, Any]:
    """NaN (a diverged run) is not JSON: write null."""
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in obj.items()}
