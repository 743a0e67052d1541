"""ISO 2631-1 frequency weightings and the ride index (paper Eqs. 15–16; docs/model_facts.md §1).

The weightings of ISO 2631-1:1997 Annex A (parameters of ISO 8041) are built as a cascade of
analog blocks, each at most second order::

    W(s) = K · H_h(s) · H_l(s) · H_t(s) · H_s(s)

    H_h = s² / (s² + ω1/Q1·s + ω1²)                      band-limit high-pass
    H_l = ω2² / (s² + ω2/Q2·s + ω2²)                     band-limit low-pass
    H_t = (1 + s/ω3) / (1 + s/(Q4·ω4) + s²/ω4²)          acceleration–velocity transition
    H_s = (ω5/ω6)² (1 + s/(Q5ω5) + s²/ω5²) / (1 + s/(Q6ω6) + s²/ω6²)   upward step

A block whose frequency is infinite in the table is omitted (f3 = ∞ leaves the numerator of H_t
equal to 1). Each analog block becomes one second-order section of the digital filter through
the bilinear (Tustin) transform at the simulation step, as design.md §4 prescribes, so the kernel
can run the filter sample by sample with ``scipy.signal.sosfilt``-compatible coefficients.

Examples
--------
>>> from evride import comfort
>>> sos = comfort.weighting_sos("Wk", 0.002)
>>> sos.shape
(4, 6)
>>> round(float(comfort.weighting_frequency_response("Wk", 6.3)), 3)
1.054
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.typing as npt
import scipy.signal

from ._reference import read_reference_rows
from .errors import DataError, ParameterError
from .params._checks import check_time_step

__all__ = [
    "K_PITCH_M_PER_RAD",
    "K_ROLL_M_PER_RAD",
    "WEIGHTINGS",
    "WeightingParams",
    "analog_sections",
    "digital_frequency_response",
    "ride_index",
    "weighted_rms",
    "weighting_frequency_response",
    "weighting_params",
    "weighting_sos",
]

#: ISO 2631-1 multiplying factor for pitch (seat rotation ry, We), m/rad (docs/model_facts.md §1.4).
K_PITCH_M_PER_RAD = 0.40
#: ISO 2631-1 multiplying factor for roll (seat rotation rx, We), m/rad (docs/model_facts.md §1.4).
K_ROLL_M_PER_RAD = 0.63

#: Weightings available (rows of ``iso2631_filter_parameters.csv``).
WEIGHTINGS = ("Wk", "Wd", "We", "Wc", "Wj", "Wf")

_TABLE = "iso2631_filter_parameters.csv"


@dataclass(frozen=True)
class WeightingParams:
    """Annex A parameters of one ISO 2631-1 weighting (Hz and dimensionless).

    Attributes
    ----------
    name : str
        Weighting name, e.g. ``"Wk"``.
    f1_Hz, Q1 : float
        High-pass band limit (``inf`` = omitted).
    f2_Hz, Q2 : float
        Low-pass band limit (``inf`` = omitted).
    f3_Hz, f4_Hz, Q4 : float
        Acceleration–velocity transition (f4 = ``inf`` omits the block, f3 = ``inf`` its zero).
    f5_Hz, Q5, f6_Hz, Q6 : float
        Upward step (f5 or f6 = ``inf`` omits the block).
    K : float
        Overall gain.
    """

    name: str
    f1_Hz: float
    Q1: float
    f2_Hz: float
    Q2: float
    f3_Hz: float
    f4_Hz: float
    Q4: float
    f5_Hz: float
    Q5: float
    f6_Hz: float
    Q6: float
    K: float

    def finite_frequencies_Hz(self) -> tuple[float, ...]:
        """Return the finite corner frequencies of the filter (Hz)."""
        fs = (self.f1_Hz, self.f2_Hz, self.f3_Hz, self.f4_Hz, self.f5_Hz, self.f6_Hz)
        return tuple(f for f in fs if math.isfinite(f))


def _parse_float(text: str) -> float:
    # Empty cells sit next to an omitted (infinite) frequency: their Q is never used.
    text = text.strip()
    return math.nan if text == "" else float(text)


@lru_cache(maxsize=1)
def _load_table() -> dict[str, WeightingParams]:
    out: dict[str, WeightingParams] = {}
    for row in read_reference_rows(_TABLE):
        try:
            out[row["weighting"]] = WeightingParams(
                name=row["weighting"],
                f1_Hz=_parse_float(row["f1_Hz"]), Q1=_parse_float(row["Q1"]),
                f2_Hz=_parse_float(row["f2_Hz"]), Q2=_parse_float(row["Q2"]),
                f3_Hz=_parse_float(row["f3_Hz"]), f4_Hz=_parse_float(row["f4_Hz"]),
                Q4=_parse_float(row["Q4"]),
                f5_Hz=_parse_float(row["f5_Hz"]), Q5=_parse_float(row["Q5"]),
                f6_Hz=_parse_float(row["f6_Hz"]), Q6=_parse_float(row["Q6"]),
                K=_parse_float(row["K"]),
            )
        except (KeyError, ValueError) as exc:  # a packaging error, not a user error
            raise DataError(f"bundled table {_TABLE} is malformed: {exc}") from exc
    return out


def weighting_params(name: str) -> WeightingParams:
    """Return the Annex A parameters of weighting ``name`` (case-insensitive).

    Parameters
    ----------
    name : str
        One of ``"Wk"``, ``"Wd"``, ``"We"``, ``"Wc"``, ``"Wj"``, ``"Wf"``.

    Returns
    -------
    WeightingParams

    Raises
    ------
    ParameterError
        If the name is unknown (the message lists the valid names and close matches).
    """
    table = _load_table()
    key = str(name).strip().capitalize()
    if key not in table:
        close = difflib.get_close_matches(str(name), list(table), n=2, cutoff=0.5)
        hint = f" (did you mean {' or '.join(close)}?)" if close else ""
        raise ParameterError(
            f"unknown ISO 2631-1 weighting {name!r}{hint}; choose one of {', '.join(table)}"
        )
    return table[key]


def analog_sections(name: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """Return the analog blocks of a weighting as ``(b, a)`` polynomials in s (rad/s).

    Each block has a denominator of degree 2 (monic) and a numerator of degree ≤ 2, highest
    power first, as ``scipy.signal.freqs`` expects. The gain K is folded into the first block.

    Parameters
    ----------
    name : str
        Weighting name (see :func:`weighting_params`).

    Returns
    -------
    list of (numpy.ndarray, numpy.ndarray)
        ``[(b, a), ...]`` whose product is W(s).
    """
    p = weighting_params(name)
    sections: list[tuple[np.ndarray, np.ndarray]] = []
    if math.isfinite(p.f1_Hz):
        w1 = 2.0 * math.pi * p.f1_Hz
        sections.append((np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / p.Q1, w1**2])))
    if math.isfinite(p.f2_Hz):
        w2 = 2.0 * math.pi * p.f2_Hz
        sections.append((np.array([w2**2]), np.array([1.0, w2 / p.Q2, w2**2])))
    if math.isfinite(p.f4_Hz):
        w4 = 2.0 * math.pi * p.f4_Hz
        # (1 + s/ω3)/(1 + s/(Q4ω4) + s²/ω4²), numerator and denominator multiplied by ω4².
        if math.isfinite(p.f3_Hz):
            w3 = 2.0 * math.pi * p.f3_Hz
            b = np.array([w4**2 / w3, w4**2])
        else:
            b = np.array([w4**2])
        sections.append((b, np.array([1.0, w4 / p.Q4, w4**2])))
    if math.isfinite(p.f5_Hz) and math.isfinite(p.f6_Hz):
        w5 = 2.0 * math.pi * p.f5_Hz
        w6 = 2.0 * math.pi * p.f6_Hz
        # (ω5/ω6)²·(1 + s/(Q5ω5) + s²/ω5²)/(1 + s/(Q6ω6) + s²/ω6²) simplifies to the ratio of
        # the two monic quadratics: the (ω5/ω6)² factor cancels the normalisations exactly.
        sections.append(
            (np.array([1.0, w5 / p.Q5, w5**2]), np.array([1.0, w6 / p.Q6, w6**2]))
        )
    if not sections:  # no table row is like this, but keep W = K well defined
        sections.append((np.array([1.0]), np.array([1.0])))
    b0, a0 = sections[0]
    sections[0] = (b0 * p.K, a0)
    return sections




def _as_frequencies(f_Hz: npt.ArrayLike) -> np.ndarray:
    f = np.asarray(f_Hz, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0.0):
        raise ParameterError("f_Hz must contain finite frequencies >= 0 Hz")
    return f


def weighting_sos(name: str, dt_s: float, prewarp_Hz: float | None = None) -> np.ndarray:
    """Digital ISO 2631-1 weighting as second-order sections (bilinear transform at ``dt_s``).

    Parameters
    ----------
    name : str
        Weighting name: ``"Wk"`` (vertical), ``"We"`` (rotational), also ``"Wd"``, ``"Wc"``,
        ``"Wj"``, ``"Wf"`` (case-insensitive).
    dt_s : float
        Sampling step, s (the simulation step; fs = 1/dt).
    prewarp_Hz : float, optional
        If given, frequency (Hz, below fs/2) at which the bilinear transform is pre-warped so
        the digital response equals the analog one exactly there. Default: no pre-warping
        (docs/design.md §4: plain bilinear transform at the simulation step).

    Returns
    -------
    numpy.ndarray
        Shape (n_sections, 6), C-contiguous float64, rows ``[b0, b1, b2, 1, a1, a2]`` in
        :func:`scipy.signal.sosfilt` layout; one section per analog block (Wk: 4, We: 3).

    Raises
    ------
    ParameterError
        Unknown name, non-positive ``dt_s``, a corner frequency of the weighting above the
        Nyquist frequency 1/(2·dt) (for Wk and We: the 100 Hz low-pass, so dt > 5 ms), or
        ``prewarp_Hz`` outside (0, fs/2).

    Notes
    -----
    The bilinear transform maps analog frequency f_a to digital frequency
    f = (fs/π)·arctan(π f_a/fs), so without pre-warping the digital magnitude at f equals the
    analog one at f_a = (fs/π)·tan(π f/fs): at dt = 2 ms this is +0.2 % in frequency at
    12.5 Hz, +9 % at 80 Hz. Below ~30 Hz, where vehicle body motion lives, the effect on
    |W| is well under 2 % (validated in ``tests/validation/test_iso2631_weighting.py``).
    The filter assumes zero initial state: signals that are deviations from equilibrium.
    """
    dt = check_time_step(dt_s)
    params = weighting_params(name)
    fs = 1.0 / dt
    nyquist = 0.5 * fs
    # Tiny relative slack so dt = 5 ms (fs/2 = 100 Hz exactly) is accepted despite rounding.
    too_high = [f for f in params.finite_frequencies_Hz() if f > nyquist * (1.0 + 1e-12)]
    if too_high:
        raise ParameterError(
            f"dt_s={dt} s gives a Nyquist frequency of {nyquist:g} Hz, below the "
            f"{max(too_high):g} Hz corner of weighting {params.name}; the bilinear transform "
            f"cannot represent it: use dt_s <= {0.5 / max(too_high):g} s"
        )
    fs_map = fs
    if prewarp_Hz is not None:
        fp = float(prewarp_Hz)
        if not math.isfinite(fp) or fp <= 0.0 or fp >= nyquist:
            raise ParameterError(
                f"prewarp_Hz={prewarp_Hz!r} must be in (0, {nyquist:g}) Hz for dt_s={dt} s"
            )
        # scipy's bilinear uses s = 2·fs_map·(z−1)/(z+1); choosing fs_map so that
        # 2·fs_map·tan(ωp/(2fs)) = ωp makes the mapping exact at ωp.
        wp = 2.0 * math.pi * fp
        fs_map = wp / (2.0 * math.tan(wp / (2.0 * fs)))
    rows = []
    for b, a in analog_sections(params.name):
        bz, az = scipy.signal.bilinear(b, a, fs=fs_map)
        bz = np.concatenate([np.zeros(3 - bz.size), bz]) if bz.size < 3 else bz
        az = np.concatenate([az, np.zeros(3 - az.size)]) if az.size < 3 else az
        rows.append(np.concatenate([bz / az[0], az / az[0]]))
    return np.ascontiguousarray(np.array(rows, dtype=np.float64))


def weighting_frequency_response(name: str, f_Hz: npt.ArrayLike) -> np.ndarray:
    """Analog weighting magnitude |W(j2πf)| (ISO 2631-1 Annex A).

    Parameters
    ----------
    name : str
        Weighting name (see :func:`weighting_sos`).
    f_Hz : array_like
        Frequencies, Hz (≥ 0).

    Returns
    -------
    numpy.ndarray
        |W| with the shape of ``f_Hz`` (dimensionless).
    """
    f = _as_frequencies(f_Hz)
    s = 1j * 2.0 * math.pi * f
    h = np.ones_like(s)
    for b, a in analog_sections(name):
        h = h * np.polyval(b, s) / np.polyval(a, s)
    return np.abs(h)


def digital_frequency_response(
    name: str, dt_s: float, f_Hz: npt.ArrayLike, prewarp_Hz: float | None = None
) -> np.ndarray:
    """Magnitude |H(e^{j2πf·dt})| of the digital weighting of :func:`weighting_sos`.

    Parameters
    ----------
    name : str
        Weighting name.
    dt_s : float
        Sampling step, s.
    f_Hz : array_like
        Frequencies, Hz, in [0, 1/(2·dt)].
    prewarp_Hz : float, optional
        As in :func:`weighting_sos`.

    Returns
    -------
    numpy.ndarray
        Magnitude with the shape of ``f_Hz``.
    """
    sos = weighting_sos(name, dt_s, prewarp_Hz=prewarp_Hz)
    f = _as_frequencies(f_Hz)
    fs = 1.0 / float(dt_s)
    if np.any(f > 0.5 * fs):
        raise ParameterError(f"f_Hz must be <= the Nyquist frequency {0.5 * fs:g} Hz")
    flat = np.atleast_1d(f).ravel()
    _, h = scipy.signal.freqz_sos(sos, worN=flat, fs=fs)
    return np.abs(h).reshape(f.shape)


def weighted_rms(
    signal: npt.ArrayLike, dt_s: float, name: str, settle_s: float = 0.0
) -> float | np.ndarray:
    """RMS of a signal after ISO 2631-1 weighting (reference implementation).

    Parameters
    ----------
    signal : array_like
        Samples at step ``dt_s`` along the last axis (e.g. body acceleration, m/s² or rad/s²),
        starting from rest (the filter state starts at zero).
    dt_s : float
        Sampling step, s.
    name : str
        Weighting name (``"Wk"`` for bounce, ``"We"`` for pitch and roll).
    settle_s : float, optional
        Leading time excluded from the RMS (the filter still runs over it). Default 0:
        RMS over the whole cycle, as docs/design.md §4 prescribes.

    Returns
    -------
    float or numpy.ndarray
        a_w = sqrt(mean(a_w(t)²)) over the retained samples; a float for 1-D input, otherwise
        an array of the leading shape.

    Raises
    ------
    ParameterError
        Empty or non-finite signal, bad ``dt_s``, or ``settle_s`` not leaving any sample.
    """
    x = np.asarray(signal, dtype=float)
    if x.ndim == 0 or x.shape[-1] == 0:
        raise ParameterError("signal must hold at least one sample along its last axis")
    if not np.all(np.isfinite(x)):
        raise ParameterError("signal must contain only finite values")
    dt = check_time_step(dt_s)
    sos = weighting_sos(name, dt)
    settle = float(settle_s)
    n = x.shape[-1]
    # Sample k is at t = k·dt; keep samples with t >= settle_s.
    start = math.ceil(settle / dt - 1e-9) if settle > 0.0 else 0
    if not math.isfinite(settle) or settle < 0.0 or start >= n:
        raise ParameterError(
            f"settle_s={settle_s!r} must be >= 0 s and shorter than the signal ({n * dt:g} s)"
        )
    y = scipy.signal.sosfilt(sos, x, axis=-1)[..., start:]
    rms = np.sqrt(np.mean(y * y, axis=-1))
    return float(rms) if rms.ndim == 0 else rms


def ride_index(
    az_w_rms: npt.ArrayLike, apitch_w_rms: npt.ArrayLike, aroll_w_rms: npt.ArrayLike
) -> float | np.ndarray:
    """Ride index RI = sqrt(a_wz² + (0.40·a_wθ)² + (0.63·a_wφ)²), m/s² (ISO 2631-1 §8.2).

    Parameters
    ----------
    az_w_rms : array_like
        Wk-weighted RMS vertical body acceleration, m/s².
    apitch_w_rms : array_like
        We-weighted RMS pitch acceleration, rad/s².
    aroll_w_rms : array_like
        We-weighted RMS roll acceleration, rad/s².

    Returns
    -------
    float or numpy.ndarray
        RI, m/s² (broadcast shape; a float if all inputs are scalars). NaN inputs (a diverged
        candidate) propagate; flagging them is the caller's job.

    Raises
    ------
    ParameterError
        If any RMS value is negative.

    Notes
    -----
    The paper's Eq. 16 writes RI as the root sum of squares of the three weighted RMS values
    without factors, but its text states the ISO 2631-1 multiplying factors k = 0.40 m/rad
    (pitch) and 0.63 m/rad (roll) (model_facts.md §1.4); they are applied here, which also makes
    the units consistent (rad/s² × m/rad = m/s²).
    """
    az = np.asarray(az_w_rms, dtype=float)
    ap = np.asarray(apitch_w_rms, dtype=float)
    ar = np.asarray(aroll_w_rms, dtype=float)
    for label, v in (("az_w_rms", az), ("apitch_w_rms", ap), ("aroll_w_rms", ar)):
        if np.any(v < 0.0):
            raise ParameterError(f"{label} must be >= 0 (an RMS value); got min {np.min(v)!r}")
    ri = np.sqrt(az**2 + (K_PITCH_M_PER_RAD * ap) ** 2 + (K_ROLL_M_PER_RAD * ar) ** 2)
    return float(ri) if ri.ndim == 0 else ri
