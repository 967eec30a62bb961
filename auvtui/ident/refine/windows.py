"""The refinement's data: shooting windows cut from the training records, each with its
smoothed start state and weights, and the channel noise levels (given or estimated)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from ...data.conditioning import logged_sigma, noise_sigma
from ...data.record import Record, sampled_at
from ...errors import InputError
from ...model.dynamics import ACCELERATIONS
from ...model.vehicle import Vehicle
from ...sim.inputs import input_arrays
from .options import RefineOptions


@dataclass
class Window:
    record: Record
    x0: np.ndarray  # (12,) the smoothed start: 11 states, then u
    y: np.ndarray  # (m, n_channels) measured outputs (NaN: absent)
    weight: np.ndarray  # (n_channels,) 1 / sigma_c
    label: str
    # the replay's inputs at the samples and their reconstruction at the midpoints
    # (auvtui.sim.inputs.input_arrays of the whole record, cut to the window)
    inputs: np.ndarray | None = None
    mids: np.ndarray | None = None
    source: int = 0  # index of the training record the window was cut from


def estimate_sigma(y: np.ndarray) -> float:
    """White-noise standard deviation of a sampled signal (:func:`auvtui.data.conditioning.noise_sigma`,
    the MAD of its second differences); NaN for fewer than 5 finite samples."""
    y = np.asarray(y, float)
    return noise_sigma(y) if np.count_nonzero(np.isfinite(y)) >= 5 else math.nan


def channel_sigmas(
    records: Sequence[Record], channels: Sequence[str], given: Mapping[str, float] | None = None
) -> tuple[dict[str, float], dict[str, str]]:
    """sigma_c per channel: ``given[c]`` when > 0, else each record's own (a log's noise as its
    reader found it on the channel's own samples, or given in the log entry:
    :func:`auvtui.data.conditioning.logged_sigma`) or estimated from the record; the median
    over records, floored at 1e-6 of the channel's RMS (noise-free data)."""
    given = dict(given or {})
    sig: dict[str, float] = {}
    src: dict[str, str] = {}
    for c in channels:
        if given.get(c, 0.0) > 0.0:
            sig[c] = float(given[c])
            src[c] = "given"
            continue
        ests, kinds, logged = [], set(), []
        for r in records:
            x = measured_channel(r, c)
            if not np.any(np.isfinite(x)):
                continue
            logged.append(x)
            own = logged_sigma(r, c)
            ests.append(own[0] if own else estimate_sigma(x))
            kinds.add(own[1] if own else "estimated")
        ests = [e for e in ests if math.isfinite(e)]
        rms = [float(np.sqrt(np.nanmean(x**2))) for x in logged]
        floor = 1e-6 * max([x for x in rms if math.isfinite(x)] + [1e-6])
        sig[c] = max(float(np.median(ests)) if ests else floor, floor)
        src[c] = "given" if kinds == {"given"} else "estimated"
    return sig, src


def measured_channel(record: Record, name: str) -> np.ndarray:
    """The record's samples of channel ``name`` (a state, u or an acceleration), NaN when
    it was not logged, and NaN at the grid instants between a multi-rate log's own samples
    of a channel logged more slowly than the grid (:func:`auvtui.data.record.sampled_at`:
    its interpolated values are no measurements)."""
    if not record.has(name) or (name in ACCELERATIONS and record.accelerations is None):
        return np.full(record.n, np.nan)
    x = np.array(record[name], dtype=float)
    mask = sampled_at(record, name)
    if mask is not None:
        x[~mask] = np.nan
    return x


def smoothed_channel(record: Record, name: str, smooth_s: float) -> np.ndarray:
    """One channel smoothed as :func:`smoothed_states` smooths the states (NaN -> 0)."""
    x = np.array(record[name], dtype=float)
    win = round(smooth_s / record.dt) | 1
    if win >= 5 and record.n > win and np.all(np.isfinite(x)):
        x = savgol_filter(x, win, 3, mode="interp")
    x[~np.isfinite(x)] = 0.0
    return x


def smoothed_states(record: Record, smooth_s: float) -> np.ndarray:
    """The record's states smoothed (savgol, order 3) for window start states; NaN -> 0."""
    X = np.array(record.states, dtype=float)
    win = round(smooth_s / record.dt) | 1
    if win >= 5 and record.n > win:
        ok = np.all(np.isfinite(X), axis=0)
        X[:, ok] = savgol_filter(X[:, ok], win, 3, axis=0, mode="interp")
    X[~np.isfinite(X)] = 0.0
    return X


INPUT_NOISE_FLOOR = {"u": 1e-4, "dr": 1e-5, "ds": 1e-5, "db": 1e-5}  # below: taken as clean


def smoothed_inputs(record: Record, smooth_s: float, given: Mapping[str, float] | None = None) -> Record:
    """The record with its noisy inputs (u, dr, ds, db) smoothed (savgol, order 3,
    ``smooth_s``): the model is flown on them, and white noise on an input is an error
    in the variables that biases output error. An input is noisy when its given sigma
    is > 0, else when its estimated noise (:func:`estimate_sigma`) is above
    :data:`INPUT_NOISE_FLOOR`; clean inputs are left exactly as they are."""
    given = dict(given or {})
    win = max(round(smooth_s / record.dt) | 1, 5)
    if record.n <= win:
        return record
    u = np.array(record.u, dtype=float)
    D = np.array(record.deflections, dtype=float)
    changed = False
    for name in ("u", "dr", "ds", "db"):
        x = u if name == "u" else D[:, ("dr", "ds", "db").index(name)]
        if not np.all(np.isfinite(x)):
            continue
        logged = logged_sigma(record, name)
        level = logged[0] if logged else estimate_sigma(x)
        noisy = given.get(name, 0.0) > 0 if name in given else level > INPUT_NOISE_FLOOR[name]
        if noisy:
            x[:] = savgol_filter(x, win, 3, mode="interp")
            changed = True
    return dataclasses.replace(record, u=u, deflections=D) if changed else record


def input_noise_sigmas(records: Sequence[Record], given: Mapping[str, float] | None = None) -> np.ndarray:
    """Noise std of the logged deflections dr, ds, db: given (> 0), else estimated
    (median over records), 0 when below :data:`INPUT_NOISE_FLOOR` (clean inputs)."""
    given = dict(given or {})
    out = np.zeros(3)
    for j, name in enumerate(("dr", "ds", "db")):
        if name in given:
            out[j] = max(float(given[name]), 0.0)
            continue
        ests = []
        for r in records:
            logged = logged_sigma(r, name)
            ests.append(logged[0] if logged else estimate_sigma(r[name]))
        ests = [e for e in ests if math.isfinite(e)]
        est = float(np.median(ests)) if ests else 0.0
        out[j] = est if est > INPUT_NOISE_FLOOR[name] else 0.0
    return out


def make_windows(
    records: Sequence[Record],
    sigmas: Mapping[str, float],
    options: RefineOptions,
    input_sigmas: Mapping[str, float] | None = None,
    vehicle: Vehicle | None = None,
) -> list[Window]:
    """Cut each record into shooting windows of about ``window_s`` (the last one
    takes a short tail), each with its smoothed start state and its inputs (reconstructed
    between samples as ``options.reconstruction`` says, with ``vehicle``'s servo)."""
    out: list[Window] = []
    weight = np.array([1.0 / sigmas[c] for c in options.channels])
    for index, rec in enumerate(records):
        rec = smoothed_inputs(rec, options.smooth_s, input_sigmas)
        n = rec.n
        m = max(round(options.window_s / rec.dt), 10)
        starts = list(range(0, max(n - 1, 1), m))
        if len(starts) > 1 and n - starts[-1] < m // 2:
            starts.pop()
        smooth = smoothed_states(rec, options.smooth_s)
        smooth = np.column_stack([smooth, smoothed_channel(rec, "u", options.smooth_s)])
        IN, INM = input_arrays(rec, options.reconstruction, vehicle)
        Y = np.column_stack([measured_channel(rec, c) for c in options.channels])
        for k, s in enumerate(starts):
            e = starts[k + 1] + 1 if k + 1 < len(starts) else n
            if e - s < 3:
                continue
            sub = rec.slice(s, e, label=f"{rec.label} [{rec.t[s]:.1f}, {rec.t[e - 1]:.1f}] s")
            mids = INM[s:e].copy()  # empty for linear inputs
            if len(mids):
                mids[-1] = IN[e - 1]  # the window's last row (past its end: unused)
            out.append(Window(sub, smooth[s].copy(), Y[s:e], weight, sub.label, IN[s:e].copy(), mids, index))
    if not out:
        raise InputError(
            "no training record is long enough for output-error refinement",
            field="identification.refine",
            allowed="records of at least 3 samples",
        )
    return out
