"""Conditioning of measured records before identification: despiking (Hampel filter).

A Hampel filter compares each sample with the median of the ``window`` samples centred on it
and flags it when it lies more than ``threshold`` scales away. The scale is the window's
scaled MAD (median absolute deviation from the median, x 1.4826, which estimates the standard
deviation of Gaussian noise), floored at the channel's white-noise level estimated over the
whole record (:func:`noise_sigma`): the MAD of 7 samples is itself noisy, and without the
floor 3.5 % of pure Gaussian samples were flagged; replacing them by chords made neighbouring
residuals correlated and raised the output-error cost 6 % above the noise floor. With it,
about 0.3 % are (the 3-sigma tail). A flagged sample is replaced by linear interpolation
between its nearest unflagged neighbours (not by the window median, which on a slope is a
neighbour's value, one step's change off). The first and last ``window // 2`` samples are judged
against the first / last full window. Smooth signals pass unchanged: a monotone stretch has
its centre sample as the window median, and a peak's centre deviation stays well inside
3 MADs of its neighbours; a rate-gyro spike of 10 signal stds does not.

Rate spikes enter both the regressors and the target of the equation-error fit, so a robust
loss (Huber, epsilon-SVR) alone does not remove their damage; the filter does (docs/measurement.md,
"Noise and outliers").
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ..errors import InputError
from .order import median
from .record import is_measured  # noqa: F401 - re-exported: the one "is this measured" rule
from .resample import resample

MAD_SCALE = 1.4826  # MAD -> standard deviation of Gaussian noise
DEFAULT_WINDOW = 7
DEFAULT_THRESHOLD = 3.0
#: on a quantized channel a flagged sample is more than this many steps off its window median
RESOLUTION_STEPS = 1.5
#: the channels despiked: every measured channel identification uses
DESPIKE_CHANNELS = (
    "u",
    "v",
    "w",
    "p",
    "q",
    "r",
    "phi",
    "theta",
    "psi",
    "dr",
    "ds",
    "db",
    "v_dot",
    "w_dot",
    "p_dot",
    "q_dot",
    "r_dot",
)


def resolution(x: np.ndarray) -> float:
    """The quantization step of a channel logged on a grid of values, else 0: the least
    non-zero change q between consecutive samples when the channel moves by exactly q at least
    10 times, 99 % of its changes are multiples of q and its values span at least 3 q (a flat
    channel with a few equal spikes is not read as quantized). Continuous data (noise, a
    smooth signal, a polynomial whose least change is one pair of samples) give 0."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    d = np.abs(np.diff(x))
    d = d[d > 0]
    if len(d) < 10:
        return 0.0
    q = float(d.min())
    with np.errstate(over="ignore", invalid="ignore"):  # a change 1e300 q is off the grid
        k = d / q
        on_grid = np.isfinite(k) & (np.abs(k - np.round(k)) < 1e-3)
    if (
        np.count_nonzero(on_grid & (k < 1.5)) < 10
        or np.mean(on_grid) < 0.99
        or float(x.max()) - float(x.min()) < 3 * q * (1 - 1e-6)
    ):
        return 0.0
    return q


def noise_sigma(x: np.ndarray) -> float:
    """White-noise standard deviation of a sampled channel: 1.4826 x the MAD of its second
    differences / sqrt(6) (noise of variance s^2 gives second differences of variance 6 s^2; a
    smooth signal adds only its curvature x dt^2, and a spike only a few outlying values),
    at least the rounding error q / sqrt(12) of a quantized channel (:func:`resolution`),
    whose second differences are mostly exact zeros. 0 for fewer than 5 finite samples, and
    about 0 for noise-free or bias-only data: callers floor it."""
    x = _finite(np.asarray(x, dtype=float))
    if len(x) < 5:
        return 0.0
    x = _spread_blocks(x)
    with np.errstate(over="ignore", invalid="ignore"):
        d2 = x[..., 2:] - 2.0 * x[..., 1:-1] + x[..., :-2]
    d2 = _finite(d2.ravel())  # a difference that overflows is a spike: the MAD ignores it
    if len(d2) < 3:
        return 0.0
    mad = float(MAD_SCALE * median(np.abs(d2 - median(d2))) / np.sqrt(6.0))
    # resolution() is 0 or the least non-zero change q: when q / sqrt(12) is below the MAD
    # already, its other tests cannot change the answer
    flat = x.ravel()
    d = np.abs(np.diff(flat))
    q = float(np.min(d, where=d > 0, initial=np.inf))
    if mad >= q / float(np.sqrt(12.0)):
        return mad
    return max(mad, resolution(flat) / float(np.sqrt(12.0)))


def _finite(x: np.ndarray) -> np.ndarray:
    """The finite values of 1-D ``x``: ``x`` itself when its sum is finite (then so is every
    value: one pass and no copy), else a copy without NaN and inf."""
    with np.errstate(over="ignore", invalid="ignore"):
        if np.isfinite(np.add.reduce(x)):
            return x
    return x[np.isfinite(x)]


#: noise_sigma looks at no more samples than this (blocks spread over a longer channel): the
#: MAD of 2**18 second differences is within 0.5 % of that of a million
NOISE_SAMPLES = 1 << 18
NOISE_BLOCK = 1024


def _spread_blocks(x: np.ndarray) -> np.ndarray:
    """``x`` itself, or for a long channel NOISE_SAMPLES of it in contiguous blocks of
    NOISE_BLOCK spread evenly over it, as a (blocks, NOISE_BLOCK) array (differences are taken
    within each block)."""
    if x.size <= NOISE_SAMPLES:
        return x
    n_blocks = NOISE_SAMPLES // NOISE_BLOCK
    starts = np.linspace(0, x.size - NOISE_BLOCK, n_blocks).astype(np.intp)
    return sliding_window_view(x, NOISE_BLOCK)[starts]  # row k: x[starts[k] :][:NOISE_BLOCK]


def hampel(
    x: np.ndarray,
    window: int = DEFAULT_WINDOW,
    threshold: float = DEFAULT_THRESHOLD,
    floor: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(filtered copy of ``x``, boolean mask of the replaced samples). ``floor``: the least
    scale (default :func:`noise_sigma` of ``x``; 0 = the window MAD alone). On a quantized
    channel (:func:`resolution` q > 0) a sample is flagged only when it is more than
    :data:`RESOLUTION_STEPS` steps off: where the signal turns, 4 of 7 samples share a level,
    the window MAD is 0 and a sample one step off is rounding, not a spike."""
    if window < 3 or window % 2 == 0:
        raise InputError(
            f"window of {window} samples",
            field="identification.despike_window",
            allowed="an odd number of samples >= 3",
        )
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n < window:
        return x.copy(), np.zeros(n, dtype=bool)
    h = window // 2
    W = sliding_window_view(x, window)  # (n - 2h, window)
    med = np.median(W, axis=1)
    mad = MAD_SCALE * np.median(np.abs(W - med[:, None]), axis=1)
    mad = np.maximum(mad, noise_sigma(x) if floor is None else floor)
    med = np.concatenate([np.full(h, med[0]), med, np.full(h, med[-1])])
    mad = np.concatenate([np.full(h, mad[0]), mad, np.full(h, mad[-1])])
    bad = np.abs(x - med) > np.maximum(threshold * mad, RESOLUTION_STEPS * resolution(x))
    bad &= np.isfinite(x)
    out = x.copy()
    if bad.any():
        good = ~bad & np.isfinite(x)
        if good.sum() >= 2:
            # on a slope the window median is a neighbour's value (an error of one step's
            # change); the chord between the nearest good neighbours is not
            idx = np.arange(n)
            out[bad] = np.interp(idx[bad], idx[good], x[good])
        else:
            out[bad] = med[bad]
    return out, bad


def logged_sigma(record: Any, name: str) -> tuple[float, str] | None:
    """(1-sigma noise of the record's values, ``given`` or ``estimated``) of a channel as the log
    reader found it on the channel's own samples (``record.meta["sigma"]``, :mod:`auvtui.logs`),
    or None for a record without it (a simulated run): estimate from the record then. A
    channel logged more slowly than the record's grid is interpolated, and its grid samples
    look smoother than the sensor was: this is the sensor's noise, and the fits count the
    channel at its own samples only (:func:`auvtui.data.record.sampled_at`); one logged faster
    (averaged onto an explicit coarser grid) keeps the sensor's noise too, not the averages'."""
    meta = getattr(record, "meta", None) or {}
    sigma = meta.get("sigma") or {}
    if name not in sigma:
        return None
    return float(sigma[name]), str((meta.get("sigma_source") or {}).get(name, "estimated"))


def _despike_native(
    record: Any, name: str, window: int, threshold: float
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]] | None:
    """A channel the log reader interpolated onto the grid, Hampel-filtered on its own samples
    (``record.meta["native"]``) and interpolated again: (grid values, flags of the own samples,
    the new own samples). None when the record has no own samples of it."""
    native = (getattr(record, "meta", None) or {}).get("native") or {}
    if name not in native:
        return None
    t, x = native[name]
    clean, bad = hampel(x, window, threshold)
    own_dt = float((record.meta.get("log_dt") or {}).get(name, record.dt))
    return resample(t, clean, np.asarray(record.t), float(record.dt), own_dt), bad, (t, clean)


_R = TypeVar("_R")


def despike(
    sampled: _R, window: int = DEFAULT_WINDOW, threshold: float = DEFAULT_THRESHOLD
) -> tuple[_R, dict[str, int]]:
    """``sampled`` (a SimResult or a Record) with every channel of :data:`DESPIKE_CHANNELS`
    it holds Hampel-filtered; returns (new result, {channel: samples replaced}). The
    input is not changed. A log's channel logged more slowly than the grid is filtered on its
    own samples (the count is of those), not on the interpolated ones: between two samples
    the interpolation is a straight line, whose neighbours a Hampel window would flag."""
    from ..model.dynamics import ACCELERATIONS, STATE_INDEX

    result: Any = sampled  # a Record or a SimResult (a layer above: read by its fields)

    counts: dict[str, int] = {}
    changes: dict[str, Any] = {}
    is_record = hasattr(result, "deflections")
    if is_record:
        from .record import DEFLECTIONS, RECORD_INDEX

        states = result.states.copy()
        defl = result.deflections.copy()
        acc = None if result.accelerations is None else result.accelerations.copy()
        u = np.asarray(result.u, dtype=float).copy()
        native = dict((result.meta or {}).get("native") or {})
        for c in DESPIKE_CHANNELS:
            own = _despike_native(result, c, window, threshold) if c in native else None
            if own is not None:
                values, bad, native[c] = own
                if c == "u":
                    u = values
                elif c in RECORD_INDEX:
                    states[:, RECORD_INDEX[c]] = values
                elif c in DEFLECTIONS:
                    defl[:, DEFLECTIONS.index(c)] = values
                elif acc is not None:
                    acc[:, ACCELERATIONS.index(c)] = values
                counts[c] = int(bad.sum())
                continue
            if c == "u":
                u, bad = hampel(u, window, threshold)
            elif c in RECORD_INDEX:
                states[:, RECORD_INDEX[c]], bad = hampel(states[:, RECORD_INDEX[c]], window, threshold)
            elif c in DEFLECTIONS:
                k = DEFLECTIONS.index(c)
                defl[:, k], bad = hampel(defl[:, k], window, threshold)
            elif acc is not None:
                k = ACCELERATIONS.index(c)
                acc[:, k], bad = hampel(acc[:, k], window, threshold)
            else:
                continue
            counts[c] = int(bad.sum())
        changes = {"states": states, "deflections": defl, "accelerations": acc, "u": u}
        if native:
            changes["meta"] = {**result.meta, "native": native}
    else:
        states = result.states.copy()
        acc = result.accelerations.copy()
        u = None
        for c in DESPIKE_CHANNELS:
            if c == "u":
                if result.u is None:
                    continue
                u, bad = hampel(result.u, window, threshold)
            elif c in STATE_INDEX:
                states[:, STATE_INDEX[c]], bad = hampel(states[:, STATE_INDEX[c]], window, threshold)
            else:
                k = ACCELERATIONS.index(c)
                acc[:, k], bad = hampel(acc[:, k], window, threshold)
            counts[c] = int(bad.sum())
        changes = {"states": states, "accelerations": acc, "u": u}
    return dataclasses.replace(result, **changes), counts
