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
loss (Huber, epsilon-SVR) alone does not remove their damage; the filter does (README,
"Noise and outliers").
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from .errors import InputError

MAD_SCALE = 1.4826  # MAD -> standard deviation of Gaussian noise
DEFAULT_WINDOW = 7
DEFAULT_THRESHOLD = 3.0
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


def noise_sigma(x: np.ndarray) -> float:
    """White-noise standard deviation of a sampled channel: 1.4826 x the MAD of its second
    differences / sqrt(6) (noise of variance s^2 gives second differences of variance 6 s^2; a
    smooth signal adds only its curvature x dt^2, and a spike only a few outlying values)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) < 5:
        return 0.0
    d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
    return float(MAD_SCALE * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6.0))


def hampel(
    x: np.ndarray,
    window: int = DEFAULT_WINDOW,
    threshold: float = DEFAULT_THRESHOLD,
    floor: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(filtered copy of ``x``, boolean mask of the replaced samples). ``floor``: the least
    scale (default :func:`noise_sigma` of ``x``; 0 = the window MAD alone)."""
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
    bad = np.abs(x - med) > threshold * mad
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


def despike(result, window: int = DEFAULT_WINDOW, threshold: float = DEFAULT_THRESHOLD):
    """``result`` (a SimResult or a Record) with every channel of :data:`DESPIKE_CHANNELS`
    it holds Hampel-filtered; returns (new result, {channel: samples replaced}). The
    input is not changed."""
    from .dynamics import ACCELERATIONS, STATE_INDEX

    counts: dict[str, int] = {}
    changes: dict[str, Any] = {}
    is_record = hasattr(result, "deflections")
    if is_record:
        from .record import DEFLECTIONS, RECORD_INDEX

        states = result.states.copy()
        defl = result.deflections.copy()
        acc = None if result.accelerations is None else result.accelerations.copy()
        u = np.asarray(result.u, dtype=float).copy()
        for c in DESPIKE_CHANNELS:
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


def is_measured(result) -> bool:
    """True for data that went through a sensor: a log, or a simulated run with a
    measurement model that changes values (noise, bias, spikes ...)."""
    model = getattr(result, "measurement", None)
    if model is not None and getattr(model, "is_noisy", False):
        return True
    if getattr(result, "source", "simulated") != "simulated":
        return True
    meta = getattr(result, "meta", None) or {}
    return bool(meta.get("measured", False) or meta.get("noise"))
