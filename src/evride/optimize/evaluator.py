"""Batched evaluation of candidate controllers on one cycle and road (DESIGN §1).

:class:`StudyEvaluator` prepares, once, everything that does not depend on the controller
(traction power of the cycle, road wheel inputs and discretised plant in the
:class:`~evride.suspension.RideSetup`) and then evaluates a whole population per call: one
batched suspension kernel call, then one batched battery run with the actuators' electric
power added to the traction power, then capacity fade.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..control.base import ControllerBatch
from ..cycles import DriveCycle
from ..errors import ParameterError
from ..params import Parameters

__all__ = [
    "METRIC_KEYS",
    "GeneEvaluator",
    "StudyEvaluator",
    "coupled_battery",
    "ride_metrics_dict",
]

#: DESIGN §6 metric keys produced by every evaluation (``objective`` is added by the optimiser).
METRIC_KEYS = (
    "distance_km", "duration_s", "max_speed_kmh",
    "battery_energy_out_kwh", "battery_energy_in_kwh", "net_battery_energy_kwh", "wh_per_km",
    "soc_init", "soc_end", "ah_throughput", "q_loss_pct",
    "ride_index_m_s2", "max_travel_front_mm", "max_travel_rear_mm",
    "avg_power_consumed_w", "avg_power_regenerated_w",
)

#: RideMetrics fields copied into the metric dict besides the DESIGN §6 ones (if present).
_EXTRA_RIDE_KEYS = (
    "a_z_w_rms_m_s2", "a_pitch_w_rms_rad_s2", "a_roll_w_rms_rad_s2",
    "actuator_energy_mech_J", "actuator_energy_electric_J", "airborne_fraction",
    "tyre_load_rms_N", "diverged", "divergence_time_s",
)


@runtime_checkable
class GeneEvaluator(Protocol):
    """What the optimiser needs from an evaluator (a fake one in tests implements it too).

    Methods
    -------
    evaluate_genes(genes)
        Metrics of P gene vectors, ``genes`` of shape (P, n_genes) → dict of arrays (P,) that
        contains at least the keys read by :func:`evride.objective.objective_terms`.
    gene_bounds()
        ``(lo, hi)``, each of shape (n_genes,): the box of the decision space.
    default_genes()
        The non-optimised gene vector (n_genes,): the reference of the objective.
    fingerprint()
        A string that changes whenever the evaluated function changes (model parameters, cycle,
        road, seed), so a checkpoint made with other settings can be refused.
    """

    def evaluate_genes(self, genes: np.ndarray) -> dict[str, np.ndarray]: ...

    def gene_bounds(self) -> tuple[np.ndarray, np.ndarray]: ...

    def default_genes(self) -> np.ndarray: ...

    def fingerprint(self) -> str: ...


def ride_metrics_dict(ride: Any) -> dict[str, np.ndarray]:
    """The ride part of the metric dict from a ``RideMetrics`` (arrays (P,)).

    Parameters
    ----------
    ride : RideMetrics or mapping
        Output of :func:`evride.suspension.run_ride_batch` (or the metrics of a single run).
    """
    get = ride.get if isinstance(ride, Mapping) else (lambda k, d=None: getattr(ride, k, d))
    out: dict[str, np.ndarray] = {}
    for key in ("ride_index_m_s2", "max_travel_front_mm", "max_travel_rear_mm",
                "avg_power_consumed_w", "avg_power_regenerated_w", *_EXTRA_RIDE_KEYS):
        val = get(key, None)
        if val is None:
            continue
        arr = np.atleast_1d(np.asarray(val))
        out[key] = arr.astype(bool) if key == "diverged" else arr.astype(float)
    return out


def coupled_battery(traction: Any, actuator_power_W: np.ndarray | None, params: Parameters,
                    cycle: DriveCycle) -> tuple[Any, dict[str, np.ndarray]]:
    """Battery and fade of P candidates: P_batt = P_traction + P_aux + P_actuator,electric.

    Parameters
    ----------
    traction : TractionTrace
        :func:`~evride.powertrain.traction_power` of the cycle, shared by all candidates.
    actuator_power_W : numpy.ndarray, shape (P, N−1), or None
        Mean actuator electric power per cycle interval (W, + drawn). None = actuators
        electrically off (one candidate: the battery sees traction and aux only).
    params : Parameters
        Battery, aging and ``vehicle.aux_power_W``.
    cycle : DriveCycle
        The cycle (for distance-based metrics).

    Returns
    -------
    drive : DriveResult
        Battery trace (P, ...) and fade, as :func:`~evride.powertrain.simulate_drive` returns.
    metrics : dict of str to numpy.ndarray (P,)
        ``DriveResult.metrics_arrays()``: the DESIGN §6 energy keys (``soc_init``, ``soc_end``,
        ``ah_throughput``, ``q_loss_pct``, ``battery_energy_*``, ``net_battery_energy_kwh``,
        ``wh_per_km``, ``distance_km``, ``duration_s``, ``max_speed_kmh``) and the powertrain
        extras.

    Notes
    -----
    The demand is formed exactly as :func:`~evride.powertrain.simulate_drive` forms it with
    ``extra_power_W`` (aux added to the traction power once, then the actuator power), so the
    coupled metrics of one candidate equal ``simulate_drive(cycle, params,
    extra_power_W=actuator_power)`` bit for bit, and the aux load is never counted twice
    (:func:`~evride.powertrain.simulate_battery` takes the terminal power as given).
    """
    from ..powertrain import DriveResult, capacity_fade, simulate_battery

    demand = np.asarray(traction.power_electric_W, dtype=float) + params.vehicle.aux_power_W
    if actuator_power_W is None:
        power = demand[None, :]
    else:
        act = np.asarray(actuator_power_W, dtype=float)
        if act.ndim != 2 or act.shape[1] != demand.shape[0]:
            raise ParameterError(
                f"actuator electric power of shape {act.shape} does not match the "
                f"{demand.shape[0]} cycle intervals; expected (P, {demand.shape[0]})"
            )
        # A diverged candidate may report non-finite actuator power; the battery must still run
        # (its J is replaced by the penalty anyway), so it sees the traction power only.
        act = np.where(np.isfinite(act), act, 0.0)
        power = demand[None, :] + act
    bt = simulate_battery(power, traction.dt_s, params)
    q = np.atleast_1d(capacity_fade(bt.ah_throughput, bt.soc_min, params, c_rate=bt.mean_c_rate))
    drive = DriveResult(cycle=cycle, params=params, traction=traction, battery=bt, q_loss_pct=q)
    metrics = {k: np.asarray(v, dtype=float) for k, v in drive.metrics_arrays().items()}
    return drive, metrics


class StudyEvaluator:
    """Evaluates populations of controllers on one cycle and one road.

    Parameters
    ----------
    cycle : DriveCycle
        The drive cycle.
    params : Parameters
        Model parameters (all sections used by the powertrain, battery, suspension, control).
    seed : int
        Seed of the ISO 8608 road profile (ignored when ``profile`` is given).
    profile : RoadProfile, optional
        A given road profile instead of the generated one.

    Notes
    -----
    The prepared state (traction trace, :class:`~evride.suspension.RideSetup`) is built lazily
    and is **not** pickled: a pickled evaluator carries only the cycle, the parameters, the seed
    and the profile (kilobytes instead of the tens of MB of wheel inputs of a long cycle), and
    a worker rebuilds the same state on its first call (the preparation is deterministic given
    the seed). Ship it to each worker once.
    """

    def __init__(self, cycle: DriveCycle, params: Parameters, *, seed: int = 1,
                 profile: Any = None) -> None:
        if not isinstance(cycle, DriveCycle):
            raise ParameterError(f"StudyEvaluator: cycle must be a DriveCycle, got {type(cycle)}")
        if not isinstance(params, Parameters):
            raise ParameterError(f"StudyEvaluator: params must be Parameters, got {type(params)}")
        if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
            raise ParameterError(f"StudyEvaluator: seed={seed!r} must be an integer >= 0")
        self.cycle = cycle
        self.params = params
        self.seed = int(seed)
        self.profile = profile
        self._traction: Any = None
        self._setup: Any = None

    # -- pickling: ship the recipe, not the prepared arrays ---------------------------------
    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_traction"] = None
        state["_setup"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    # -- prepared, controller-independent state ----------------------------------------------
    @property
    def traction(self) -> Any:
        """The :class:`~evride.powertrain.TractionTrace` of the cycle (computed once)."""
        if self._traction is None:
            from ..powertrain import traction_power

            self._traction = traction_power(self.cycle, self.params)
        return self._traction

    @property
    def setup(self) -> Any:
        """The shared :class:`~evride.suspension.RideSetup` (computed once)."""
        if self._setup is None:
            from ..suspension import prepare_ride

            self._setup = prepare_ride(self.cycle, self.params, seed=self.seed,
                                       profile=self.profile)
        return self._setup

    # -- GeneEvaluator protocol -------------------------------------------------------------
    def gene_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Box bounds of the 15 fuzzy genes (:func:`evride.control.fuzzy.gene_bounds`)."""
        from ..control.fuzzy import gene_bounds

        lo, hi = gene_bounds()
        return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)

    def default_genes(self) -> np.ndarray:
        """Genes of the non-optimised controller (the parameters' membership functions)."""
        from ..control.fuzzy import default_genes

        return np.asarray(default_genes(self.params.control), dtype=float)

    def fingerprint(self) -> str:
        """SHA-256 of everything the evaluated function depends on.

        Model parameters, cycle samples, road seed and (given) profile; the optimizer section is
        excluded (the runner hashes its own settings).
        """
        h = hashlib.sha256()
        pd = self.params.to_dict()
        pd.pop("optimizer", None)
        pd.pop("objective", None)
        h.update(json.dumps(pd, sort_keys=True, default=str).encode())
        h.update(np.ascontiguousarray(self.cycle.time_s).tobytes())
        h.update(np.ascontiguousarray(self.cycle.speed_m_per_s).tobytes())
        h.update(f"seed={self.seed}".encode())
        if self.profile is not None:
            for name in ("distance_m", "left_m", "right_m"):
                arr = getattr(self.profile, name, None)
                if arr is not None:
                    h.update(np.ascontiguousarray(arr, dtype=float).tobytes())
        return h.hexdigest()

    def evaluate_genes(self, genes: np.ndarray) -> dict[str, np.ndarray]:
        """Metrics of P fuzzy gene vectors.

        Parameters
        ----------
        genes : numpy.ndarray, shape (P, 15) or (15,)
            GA genes (:mod:`evride.control.fuzzy`), inside :meth:`gene_bounds`.
        """
        from ..control.fuzzy import fuzzy_batch

        g = np.atleast_2d(np.asarray(genes, dtype=float))
        lo, _ = self.gene_bounds()
        if g.ndim != 2 or g.shape[1] != lo.size:
            raise ParameterError(f"genes of shape {np.shape(genes)} must be (P, {lo.size})")
        if not np.all(np.isfinite(g)):
            raise ParameterError("genes must be finite")
        return self.evaluate(fuzzy_batch(g, self.params.control))

    def evaluate(self, batch: ControllerBatch) -> dict[str, np.ndarray]:
        """Metrics of a batch of P controllers (dict of arrays of shape (P,)).

        Returns the DESIGN §6 keys (:data:`METRIC_KEYS`), ``diverged`` and the extra ride keys
        (weighted RMS components, actuator energies, airborne fraction, tyre load RMS).
        """
        from ..suspension import run_ride_batch

        if not isinstance(batch, ControllerBatch):
            raise ParameterError(f"evaluate: expected a ControllerBatch, got {type(batch)}")
        ride = run_ride_batch(self.setup, batch)
        act = np.asarray(ride.actuator_electric_power_interval_W, dtype=float)
        _, metrics = coupled_battery(self.traction, act, self.params, self.cycle)
        metrics.update(ride_metrics_dict(ride))
        if "diverged" not in metrics:
            metrics["diverged"] = np.zeros(batch.size, dtype=bool)
        return metrics
