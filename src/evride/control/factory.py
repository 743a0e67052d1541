"""One factory for every controller: :func:`make`.

Every place that turns a controller *name* into a :class:`~evride.control.ControllerBatch`
(``evride simulate``, :class:`evride.Simulation`, :class:`evride.optimize.StudyEvaluator`,
``evride sweep``) calls :func:`make`, so that "the non-optimised fuzzy controller" or "the
skyhook controller of these parameters" is built in one place and means the same everywhere.

>>> from evride.control import make
>>> from evride.params import get_parameter_set
>>> params = get_parameter_set("paper")
>>> make("skyhook", params, size=3).skyhook_damping_Ns_per_m.shape
(3,)
"""

from __future__ import annotations

import difflib
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..params import Parameters
from .base import CONTROLLER_NAMES, ControllerBatch

__all__ = ["canonical_name", "make"]


def canonical_name(name: str) -> str:
    """The controller name in :data:`~evride.control.CONTROLLER_NAMES` that ``name`` denotes.

    Case and surrounding blanks are ignored.

    Raises
    ------
    ParameterError
        Unknown name, in one line with the close matches and the allowed names.
    """
    key = str(name).strip().lower()
    if key not in CONTROLLER_NAMES:
        close = difflib.get_close_matches(key, CONTROLLER_NAMES, n=2)
        hint = f" (did you mean {' or '.join(close)}?)" if close else ""
        raise ParameterError(
            f"unknown controller {name!r}{hint}; allowed: {', '.join(CONTROLLER_NAMES)}"
        )
    return key


def make(name: str, params: Parameters, size: int = 1, genes: Any = None) -> ControllerBatch:
    """A batch of controllers by name, from the parameters.

    Parameters
    ----------
    name : {"passive", "skyhook", "fuzzy", "lqr"}
        Controller kind (case-insensitive). ``"passive"``: the nominal spring and damper, no
        actuator. ``"skyhook"``: F = −c_sh·ż_s with ``params.control.skyhook_damping_Ns_per_m``
        (paper Eq. 9). ``"lqr"``: full-state feedback with the weights
        ``params.control.lqr_weight_*`` (:mod:`evride.control.lqr`, docs/lqr.md).
        ``"fuzzy"``: without ``genes`` the non-optimised controller
        (:func:`~evride.control.fuzzy.default_fuzzy_batch`, ``params.control.fuzzy_mf_*``),
        with ``genes`` the controllers those genes encode
        (:func:`~evride.control.fuzzy.fuzzy_batch`).
    params : Parameters
        Full parameter set (``params.control`` gives the gains, scales and table size).
    size : int
        Number of identical candidates (>= 1). With ``genes`` of P > 1 rows the batch has the
        P candidates of the genes, and ``size`` must be 1 or P.
    genes : array_like, shape (15,) or (P, 15), optional
        Fuzzy genes (only with ``name="fuzzy"``).

    Returns
    -------
    ControllerBatch

    Raises
    ------
    ParameterError
        Unknown name (one line, with close matches), bad ``size``, ``genes`` with another
        controller than fuzzy, or genes of the wrong shape or outside their bounds.
    """
    key = canonical_name(name)
    if not isinstance(params, Parameters):
        raise ParameterError(f"make: params must be Parameters, got {type(params).__name__}")
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
        raise ParameterError(f"size={size!r} must be an integer >= 1")
    n = int(size)
    if genes is not None and key != "fuzzy":
        raise ParameterError(f"genes are only used with controller='fuzzy', not {name!r}")
    if key == "passive":
        return ControllerBatch.passive(n)
    if key == "skyhook":
        return ControllerBatch.skyhook(np.full(n, params.control.skyhook_damping_Ns_per_m))
    if key == "lqr":
        from .lqr import lqr_batch

        one = lqr_batch(params, 1)
        return one if n == 1 else one.select(np.zeros(n, dtype=np.int64))

    from .fuzzy import default_fuzzy_batch, fuzzy_batch

    if genes is None:
        batch = default_fuzzy_batch(params.control)
    else:
        batch = fuzzy_batch(genes, params.control)
        if batch.size > 1:
            if n not in (1, batch.size):
                raise ParameterError(
                    f"size={n} does not match the {batch.size} gene vectors given; leave size "
                    f"at 1 or give {batch.size}"
                )
            return batch
    # Copies of one controller share its tables (built once, not `size` times).
    return batch if n == 1 else batch.select(np.zeros(n, dtype=np.int64))
