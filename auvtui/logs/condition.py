"""From a raw log to uniform-grid Records: units, frame, checks, noise, gaps, resampling.

Steps, in order (each refusal is an :class:`InputError` naming the file, the row or channel):

1. every required channel is there (t, u, v, w, p, q, r, phi, theta, psi, and the deflection of
   each surface the vehicle has);
2. time stamps converted to s, finite and strictly increasing (the row of the first offender);
   each time axis sampled between 1 kHz and 5 Hz (:mod:`auvtui.logs.grid`, rule 1);
3. the ``start_s``/``end_s`` window (seconds after the log's first sample) is cut out;
4. values converted to SI with the declared units, times ``scale``; NaN/inf and corrupt
   magnitudes refused (row and channel); then turned from the log's ``frame`` into NED/FRD
   (:mod:`auvtui.logs.frames`); magnitudes no AUV reaches refused, naming the unit probably
   meant;
5. psi unwrapped, and each channel's sensor noise taken (``noise:``, in the file's units) or
   estimated, all on each channel's own samples (before any interpolation);
6. the grid chosen from the channels' rates (:mod:`auvtui.logs.grid`, rules 2 and 3);
7. a gap (an interval longer than ``max_gap`` times the channel's median interval) splits the
   log; gaps are never bridged; stretches shorter than ``min_duration`` are dropped (and named
   in the summary);
8. each stretch is resampled onto one uniform grid ``t0 + k dt``: a channel already sampled on
   that grid is copied, a faster one averaged, a slower one interpolated, the grid instants of
   its own samples kept (``meta["sampled_at"]``);
9. the channels checked against each other (:mod:`auvtui.logs.kinematics`).

What each Record carries for later steps, in ``meta``: ``sigma`` (channel -> 1-sigma noise at
the logged rate, SI) and ``sigma_source`` (``given`` or ``estimated``), ``log_dt`` (channel ->
its own median interval) and ``native`` (channel -> (t, values) of its own samples, for the
channels that were interpolated onto the grid: despiking works on those) and ``sampled_at``
(channel -> the grid instants of its own samples, for the channels slower than the grid:
fits count those channels there only, :func:`auvtui.data.record.sampled_at`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..data.conditioning import noise_sigma
from ..data.order import exceeds_quantile, median
from ..data.record import SAMPLED_AT, Record
from ..data.resample import averages, resample
from ..errors import InputError
from .channels import (
    ACCEL_CHANNELS,
    KIND,
    REQUIRED,
    STATE_CHANNELS,
    SURFACE_CHANNELS,
    SURFACE_OF,
    check_plausible,
    corrupt_limit,
    si_unit,
)
from .frames import DEFAULT_FRAME, source_channel, to_ned_frd
from .grid import GRID_CHANNELS, MAX_DT_S, MIN_DT_S, Grid, check_interval, choose_grid
from .kinematics import check_kinematics
from .raw import RawLog, Series
from .summary import Gap, LogData, LogSummary

__all__ = [
    "DEFAULT_MAX_GAP",
    "MIN_DURATION_S",
    "Gap",
    "LogData",
    "LogSummary",
    "condition",
    "required_channels",
]

MIN_DURATION_S = 5.0  # shortest log (and segment) used
DEFAULT_MAX_GAP = 3.0  # an interval longer than this many median intervals is a gap
RATE_BOUND = math.pi  # rad/s, for the heading's own rate check
SURGE_VARIATION_PCT = 10.0  # the summary warns above this variation of the smoothed surge
SURGE_SMOOTH_S = 2.0  # the surge is smoothed over this long for its range


def required_channels(vehicle: Any) -> tuple[str, ...]:
    """The channels a log must have for ``vehicle`` (surfaces it cannot move may be absent);
    with no vehicle the deflections are all optional (absent ones read as 0)."""
    if vehicle is None:
        return REQUIRED
    surfaces = tuple(ch for ch in SURFACE_CHANNELS if vehicle.surface_can_move(SURFACE_OF[ch]))
    return REQUIRED + surfaces


def _number(value: Any, name: str, source: str, allowed: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"must be a number, got {value!r}", source=source, field=name, allowed=allowed)
    return float(value)


def condition(
    raw: RawLog,
    *,
    units: Mapping[str, tuple[str, float]],
    scale: Mapping[str, float],
    noise: Mapping[str, float] | None = None,
    frame: str = DEFAULT_FRAME,
    start_s: float | None = None,
    end_s: float | None = None,
    dt: float | None = None,
    label: str | None = None,
    vehicle: Any = None,
    max_gap: float = DEFAULT_MAX_GAP,
    min_duration: float = MIN_DURATION_S,
) -> LogData:
    """Check, trim, convert, segment and resample ``raw`` (see the module docstring).

    ``units``, ``scale`` and ``noise`` name the file's channels in the file's ``frame``."""
    src = raw.source
    _check_required(raw, vehicle)
    start, end, grid_dt = _check_options(start_s, end_s, dt, src)
    t_unit, t_factor = units["t"]
    if raw.time_in_seconds and t_unit != "s":
        raise InputError(
            "a bag's time stamps are read from the messages, not in a declared unit",
            source=src,
            field="units.t",
            allowed="leave units.t out for bags",
        )
    # 2. the time axes and their rates (before any value is judged: a wrong time unit would
    # make every rate look wrong)
    axes = _time_axes(raw, t_factor, t_unit, grid_dt, min_duration)
    t_first = min(float(t[0]) for t in axes.times.values())
    t_last = max(float(t[-1]) for t in axes.times.values())
    lo = t_first + (start or 0.0)
    hi = t_first + end if end is not None else math.inf
    if lo >= t_last:
        raise InputError(
            f"start_s {start or 0.0:g} is beyond the log's end ({t_last - t_first:.6g} s)",
            source=src,
            field="start_s",
            allowed=f"0 <= start_s < {t_last - t_first:.6g}",
        )
    # 3.-5. window, units, corrupt values, frame, plausibility, unwrap, noise
    file_values = _window_values(raw, axes.times, lo, hi, units, scale)
    channels, where, cunits = _to_ned_frd(file_values, units, frame, src)
    sigma, sigma_source = _noise(channels, noise or {}, units, scale, frame)
    # 6. the grid
    log_dt = {ch: axes.intervals[id(raw.series[source_channel(ch, frame)].t)] for ch in channels}
    grid = choose_grid(log_dt, GRID_CHANNELS, grid_dt, src)
    # 7. gaps and segments
    span0 = max(float(tw[0]) for tw, _ in channels.values())
    span1 = min(float(tw[-1]) for tw, _ in channels.values())
    if span1 - span0 < min_duration:
        raise InputError(
            _short_log_text(
                span1 - span0, channels, raw, frame, t_first, start is not None or end is not None
            ),
            source=src,
            allowed=f"logs of at least {min_duration:g} s",
        )
    gaps = _find_gaps(channels, log_dt, max_gap)
    stretches = _stretches(span0, span1, gaps)
    kept = [(a, b) for a, b in stretches if b - a >= min_duration]
    dropped = [(a, b) for a, b in stretches if b - a < min_duration]
    if not kept:
        raise InputError(
            f"no stretch of at least {min_duration:g} s without a gap "
            f"({len(gaps)} gap(s), the longest {max(g.length_s for g in gaps):.3g} s)",
            source=src,
            allowed=f"logs with at least {min_duration:g} s between gaps longer than {max_gap:g} samples",
        )
    surge = _surge(channels["u"], kept, where.get("u", "u"), src)
    # 8. resample each segment
    name = label or raw.source
    meta = {
        "file": raw.source,
        "format": raw.format,
        "frame": frame,
        "rate_hz": 1.0 / grid.dt,
        "gaps": len(gaps),
        "units": {ch: cunits[ch][0] for ch in ("t", *channels)},
        "columns": dict(raw.columns),
        "log_label": name,
        "sigma": dict(sigma),
        "sigma_source": dict(sigma_source),
        "log_dt": dict(log_dt),
    }
    records = [
        _resample(
            channels,
            log_dt,
            a,
            b,
            grid.dt,
            name if len(kept) == 1 else f"{name} [segment {k + 1}/{len(kept)}]",
            {**meta, "segment": k + 1, "segments": len(kept)},
            raw.source,
            vehicle,
        )
        for k, (a, b) in enumerate(kept)
    ]
    # 9. the channels against each other
    check_kinematics(records, where, cunits, frame, src)
    return LogData(
        records=tuple(records),
        summary=_summary(
            raw,
            name,
            grid,
            log_dt if len(axes.channels) > 1 else {"t": min(log_dt.values())},
            records,
            dropped,
            gaps,
            cunits,
            scale,
            frame,
            surge,
            (sigma, sigma_source),
            t_first,
            (start or 0.0, end),
            min_duration,
        ),
    )


def _check_options(
    start_s: float | None, end_s: float | None, dt: float | None, src: str
) -> tuple[float | None, float | None, float | None]:
    start = _number(start_s, "start_s", src, "seconds after the log's first sample, >= 0")
    end = _number(end_s, "end_s", src, "seconds after the log's first sample, > start_s")
    grid_dt = _number(dt, "dt", src, f"a time step of {MIN_DT_S:g} to {MAX_DT_S:g} s")
    if start is not None and start < 0:
        raise InputError(
            f"start_s {start:g} is negative",
            source=src,
            field="start_s",
            allowed="seconds after the log's first sample, >= 0",
        )
    if end is not None and end <= (start or 0.0):
        raise InputError(
            f"end_s {end:g} is not after start_s {start or 0.0:g}",
            source=src,
            field="end_s",
            allowed="end_s > start_s",
        )
    if grid_dt is not None and not MIN_DT_S <= grid_dt <= MAX_DT_S * (1 + 1e-9):
        raise InputError(
            f"dt {grid_dt:g} s is {'finer' if grid_dt < MIN_DT_S else 'coarser'} than the "
            "identification allows",
            source=src,
            field="dt",
            allowed=f"{MIN_DT_S:g} s <= dt <= {MAX_DT_S:g} s",
        )
    return start, end, grid_dt


@dataclass
class _Axes:
    times: dict[int, np.ndarray]  # id of the raw time array -> stamps in s
    channels: dict[int, list[str]]  # -> the channels on it
    intervals: dict[int, float]  # -> its median interval, s


def _time_axes(
    raw: RawLog, t_factor: float, t_unit: str, grid_dt: float | None, min_duration: float
) -> _Axes:
    """Each distinct time axis once: converted, checked increasing, its rate checked."""
    src = raw.source
    times: dict[int, np.ndarray] = {}
    axis_channels: dict[int, list[str]] = {}
    for ch, s in raw.series.items():
        if id(s.t) not in times:
            times[id(s.t)] = _check_time(s, t_factor, t_unit, src)
        if ch != "t":
            axis_channels.setdefault(id(s.t), []).append(ch)
    if not axis_channels:
        raise InputError("no channel besides the time stamps", source=src, allowed="the log's channels")
    intervals: dict[int, float] = {}
    for axis, chans in axis_channels.items():
        s = raw.series[chans[0]]
        t = times[axis]
        named = "" if len(axis_channels) == 1 else ", ".join(chans)
        of = f" of {named}" if named else " in the log"
        where = raw.time_where if len(axis_channels) == 1 else s.where
        if t.size < 2:
            raise InputError(
                f"only {t.size} sample{of}" if t.size else f"no samples{of} (empty channels)",
                source=src,
                field=f"t ({where})",
                allowed=f"a log of at least {min_duration:g} s, sampled at 5 Hz or faster",
            )
        intervals[axis] = _interval(t)
        check_interval(intervals[axis], named, where, t_unit, grid_dt, src)
    return _Axes(times, axis_channels, intervals)


def _window_values(
    raw: RawLog,
    times: Mapping[int, np.ndarray],
    lo: float,
    hi: float,
    units: Mapping[str, tuple[str, float]],
    scale: Mapping[str, float],
) -> dict[str, tuple[np.ndarray, np.ndarray, Series, int]]:
    """file channel -> (window stamps, values in SI times scale, its series, first index):
    NaN, inf and corrupt values refused."""
    src = raw.source
    out: dict[str, tuple[np.ndarray, np.ndarray, Series, int]] = {}
    windows: dict[tuple[int, int, int], np.ndarray] = {}  # one window view per time axis
    for ch, s in raw.series.items():
        if ch == "t":
            continue
        t = times[id(s.t)]
        i0 = int(np.searchsorted(t, lo, side="left"))
        i1 = int(np.searchsorted(t, hi, side="right"))
        if i1 - i0 < 2:
            raise InputError(
                f"fewer than 2 samples of {ch} in the window",
                source=src,
                field=f"{ch} ({s.where})",
                allowed="a window holding the channel's samples",
            )
        tw = windows.setdefault((id(t), i0, i1), t[i0:i1])
        values = s.values[i0:i1]
        lo_v, hi_v = float(values.min()), float(values.max())  # NaN and inf show here too
        if not (math.isfinite(lo_v) and math.isfinite(hi_v)):
            k = int(np.argmax(~np.isfinite(values)))
            raise InputError(
                f"{'NaN' if np.isnan(values[k]) else 'infinite'} value at {s.locate(i0 + k)}",
                source=src,
                field=f"{ch} ({s.where})",
                allowed="finite numbers; cut bad stretches with start_s/end_s",
            )
        unit, factor = units[ch]
        gain = factor * scale.get(ch, 1.0)
        limit = corrupt_limit(ch)
        if max(abs(lo_v), abs(hi_v)) * abs(gain) > limit:
            k = int(np.argmax(np.abs(values) * abs(gain) > limit))
            raise InputError(
                f"value {float(values[k]):.6g} {unit} at {s.locate(i0 + k)} is no {ch} reading "
                f"(a corrupt record): fix the file or cut it out with start_s/end_s",
                source=src,
                field=f"{ch} ({s.where})",
                allowed=f"|{ch}| below {limit:.3g} {si_unit(ch)}",
            )
        values = values * gain if gain != 1.0 else values  # a view when nothing changes
        out[ch] = (tw, values, s, i0)
    return out


def _to_ned_frd(
    file_values: Mapping[str, tuple[np.ndarray, np.ndarray, Series, int]],
    units: Mapping[str, tuple[str, float]],
    frame: str,
    src: str,
) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict[str, str], dict[str, tuple[str, float]]]:
    """(canonical channel -> (stamps, NED/FRD values), -> where in the file, -> its unit):
    magnitudes checked, psi checked and unwrapped."""
    channels: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    where: dict[str, str] = {}
    cunits: dict[str, tuple[str, float]] = {"t": units["t"]}
    for ch in CANONICAL_ORDER:
        fc = source_channel(ch, frame)
        cunits[ch] = units[fc]
        if fc not in file_values:
            continue
        tw, values, s, i0 = file_values[fc]
        values = to_ned_frd(ch, values, frame)
        unit, factor = units[fc]
        where[ch] = s.where
        if ch == "psi":
            values = _check_heading(values, tw, unit, s, i0, src)
        else:
            extent = max(abs(float(values.min())), abs(float(values.max())))
            check_plausible(
                ch, values, unit, factor, s.where, src, lambda k, s=s, i0=i0: s.locate(i0 + k), extent=extent
            )
        channels[ch] = (tw, values)
    return channels, where, cunits


def _noise(
    channels: Mapping[str, tuple[np.ndarray, np.ndarray]],
    given: Mapping[str, float],
    units: Mapping[str, tuple[str, float]],
    scale: Mapping[str, float],
    frame: str,
) -> tuple[dict[str, float], dict[str, str]]:
    """Each channel's 1-sigma noise (SI): given (file units, the file's channel) or estimated
    on the channel's own samples (:func:`auvtui.data.conditioning.noise_sigma`)."""
    sigma: dict[str, float] = {}
    source: dict[str, str] = {}
    for ch in sorted(channels, key=list(KIND).index):
        fc = source_channel(ch, frame)
        if fc in given:
            sigma[ch] = given[fc] * units[fc][1] * abs(scale.get(fc, 1.0))
            source[ch] = "given"
        else:
            sigma[ch] = noise_sigma(channels[ch][1])
            source[ch] = "estimated"
    return sigma, source


def _resample(
    channels: Mapping[str, tuple[np.ndarray, np.ndarray]],
    log_dt: Mapping[str, float],
    a: float,
    b: float,
    step: float,
    label: str,
    meta: dict[str, Any],
    source: str,
    vehicle: Any,
) -> Record:
    """The stretch [a, b] on the grid ``a + k step``: a channel whose samples sit on it copied,
    the others averaged (faster than the grid) or interpolated (slower) by
    :func:`auvtui.data.resample.resample`, their own samples kept in ``meta["native"]``."""
    n = math.floor((b - a) / step * (1 + 1e-12) + 1e-9) + 1
    grid_t = a + step * np.arange(n)
    on_grid: dict[int, slice | None] = {}
    native: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    sampled: dict[str, np.ndarray] = {}

    def sample(ch: str, out: np.ndarray, tw: np.ndarray, vals: np.ndarray) -> None:
        if id(tw) not in on_grid:
            on_grid[id(tw)] = _grid_slice(tw, grid_t, step)
        there = on_grid[id(tw)]
        if there is not None:
            out[:] = vals[there]
            return
        j0 = max(int(np.searchsorted(tw, grid_t[0] - step, side="right")) - 1, 0)
        j1 = min(int(np.searchsorted(tw, grid_t[-1] + step, side="left")) + 1, tw.size)
        native[ch] = (tw[j0:j1], vals[j0:j1])
        out[:] = resample(tw[j0:j1], vals[j0:j1], grid_t, step, log_dt[ch])
        if not averages(log_dt[ch], step):
            sampled[ch] = sample_instants(tw[j0:j1], grid_t, step)

    u = np.empty(n)
    sample("u", u, *channels["u"])
    states = _block(channels, STATE_CHANNELS, n, np.nan, sample)
    defl = _block(channels, SURFACE_CHANNELS, n, 0.0, sample)
    acc = (
        _block(channels, ACCEL_CHANNELS, n, np.nan, sample)
        if any(ch in channels for ch in ACCEL_CHANNELS)
        else None
    )
    rpm = None
    if "rpm" in channels:  # the propeller speed, passed through to Record.rpm
        rpm = np.empty(n)
        sample("rpm", rpm, *channels["rpm"])
    return Record(
        label=label,
        t=grid_t,
        dt=step,
        u=u,
        states=states,
        deflections=defl,
        L=float(getattr(vehicle, "L", math.nan)) if vehicle is not None else math.nan,
        vehicle=getattr(vehicle, "name", "") if vehicle is not None else "",
        accelerations=acc,
        source=source,
        present=frozenset(("t", *channels)),
        meta={**meta, "native": native, **({SAMPLED_AT: sampled} if sampled else {})},
        rpm=rpm,
    )


def _summary(
    raw: RawLog,
    name: str,
    grid: Grid,
    log_dt: dict[str, float],
    records: list[Record],
    dropped: list[tuple[float, float]],
    gaps: list[Gap],
    cunits: Mapping[str, tuple[str, float]],
    scale: Mapping[str, float],
    frame: str,
    surge: dict[str, float],
    noise: tuple[dict[str, float], dict[str, str]],
    t_first: float,
    window: tuple[float, float | None],
    min_duration: float,
) -> LogSummary:
    warnings = list(grid.warnings)
    if surge["mean"] <= 0.05:
        warnings.append(f"mean surge {surge['mean']:.3g} m/s: the model needs the vehicle under way")
    elif surge["variation_pct"] > SURGE_VARIATION_PCT:
        warnings.append(
            f"surge varies by {surge['variation_pct']:.0f} % ({surge['min']:.3g} to {surge['max']:.3g} "
            f"m/s smoothed over {SURGE_SMOOTH_S:g} s, mean {surge['mean']:.3g}); the model assumes "
            "near-constant surge, so coefficients may depend on the speed range"
        )
    present = records[0].present
    order = sorted(present - {"t"}, key=list(KIND).index)
    ranges = {
        ch: (min(float(r[ch].min()) for r in records), max(float(r[ch].max()) for r in records))
        for ch in order
    }
    return LogSummary(
        file=raw.source,
        format=raw.format,
        label=name,
        samples=raw.samples,
        dt=grid.dt,
        log_dt=log_dt,
        span_s=(float(records[0].t[0]) - t_first, float(records[-1].t[-1]) - t_first),
        duration_s=float(sum(r.duration for r in records)),
        window_s=window,
        segments=[
            {"start_s": float(r.t[0]) - t_first, "end_s": float(r.t[-1]) - t_first, "samples": r.n}
            for r in records
        ],
        dropped=[{"start_s": a - t_first, "end_s": b - t_first} for a, b in dropped],
        gaps=[Gap(g.start_s - t_first, g.end_s - t_first, g.channel) for g in gaps],
        ranges=ranges,
        surge=surge,
        units={ch: cunits[ch][0] for ch in ("t", *order)},
        scale=dict(scale),
        columns=dict(raw.columns),
        present=tuple(sorted(present, key=list(KIND).index)),
        warnings=warnings,
        grid_set_by=grid.set_by,
        frame=frame,
        noise=dict(noise[0]),
        noise_source=dict(noise[1]),
        notes=list(raw.notes),
        min_duration_s=min_duration,
    )


CANONICAL_ORDER = tuple(c for c in KIND if c != "t")


def _short_log_text(
    duration: float,
    channels: Mapping[str, tuple[np.ndarray, np.ndarray]],
    raw: RawLog,
    frame: str,
    t_first: float,
    trimmed: bool,
) -> str:
    """Why the log is too short: its length, or (channels on several time axes that do not
    overlap) each axis's span."""
    axes: dict[int, list[str]] = {}
    for ch in channels:
        axes.setdefault(id(raw.series[source_channel(ch, frame)].t), []).append(ch)
    if duration <= 0 and len(axes) > 1:
        spans = []
        for chans in axes.values():
            tw = channels[chans[0]][0]
            what = raw.series[source_channel(chans[0], frame)].where.split(":")[0]
            spans.append(f"{what} {float(tw[0]) - t_first:.6g} to {float(tw[-1]) - t_first:.6g} s")
        return "the channels' time stamps share no time span: " + "; ".join(spans)
    return f"the log is {duration:.3g} s long" + (" after trimming" if trimmed else "")


def _surge(
    u: tuple[np.ndarray, np.ndarray], kept: list[tuple[float, float]], where: str, src: str
) -> dict[str, float]:
    """Mean of the logged surge and min / max of it smoothed over SURGE_SMOOTH_S (a moving
    mean: white noise would widen the range), over the kept stretches; a surge at or below 0
    for most of the log is refused (the model needs the vehicle under way)."""
    tw, vals = u
    parts, smooth = [], []
    for a, b in kept:
        i0, i1 = int(np.searchsorted(tw, a, side="left")), int(np.searchsorted(tw, b, side="right"))
        x = vals[i0:i1]
        if x.size == 0:
            continue
        parts.append(x)
        step = median(np.diff(tw[i0:i1])) if x.size > 1 else SURGE_SMOOTH_S
        m = max(1, min(x.size, round(SURGE_SMOOTH_S / step)))
        smooth.append(np.convolve(x, np.full(m, 1.0 / m), mode="valid"))
    raw = np.concatenate(parts)
    med = median(raw)
    if not med > 0:
        share = 100.0 * float(np.mean(raw <= 0))
        raise InputError(
            f"surge u is at or below 0 in {share:.0f} % of the samples (median {med:.3g} m/s): the "
            "model needs the vehicle under way; an opposite sign convention (scale: {u: -1}) or a "
            "log of the vehicle at rest",
            source=src,
            field=f"u ({where})",
            allowed="forward surge, u > 0 over most of the log",
        )
    sm = np.concatenate(smooth)
    mean = float(raw.mean())
    variation = 100.0 * (float(sm.max()) - float(sm.min())) / abs(mean) if mean else math.inf
    return {"mean": mean, "min": float(sm.min()), "max": float(sm.max()), "variation_pct": variation}


def _check_required(raw: RawLog, vehicle: Any) -> None:
    for ch in required_channels(vehicle):
        if ch not in raw.series and not (ch == "t" and raw.time_in_seconds):
            have = ", ".join(raw.available)[:300]
            extra = ""
            if ch in SURFACE_CHANNELS and vehicle is not None:
                extra = (
                    f"; {getattr(vehicle, 'name', 'the vehicle')} has a {SURFACE_OF[ch].replace('_', ' ')}"
                )
            if raw.time_in_seconds:
                allowed = f"columns: {{{ch}: TOPIC:FIELD}} with TOPIC one of: {have}"
            else:
                allowed = f"a column named {ch}, or columns: {{{ch}: NAME}} with NAME one of: {have}"
            raise InputError(
                f"required channel '{ch}' is missing{extra}", source=raw.source, field=ch, allowed=allowed
            )


def _interval(t: np.ndarray) -> float:
    """The median sample interval; for a uniform log the mean (exact to rounding), 12 digits."""
    d = np.diff(t)
    med = median(d)
    if float(np.max(np.abs(d - med))) <= 1e-6 * med:
        med = float(t[-1] - t[0]) / (t.size - 1)
    return float(f"{med:.12g}")


def _check_time(s: Series, factor: float, unit: str, src: str) -> np.ndarray:
    t = s.t * factor if factor != 1.0 else s.t
    bad = ~np.isfinite(t)
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(
            f"time stamp is {t[k]} at {s.locate(k)}",
            source=src,
            field=f"t ({s.where})",
            allowed="finite, strictly increasing time stamps",
        )
    d = np.diff(t)
    nonpos = d <= 0
    if nonpos.any():
        k = int(np.argmax(nonpos)) + 1
        what = "duplicated" if d[k - 1] == 0 else "goes backwards"
        raise InputError(
            f"time stamp {t[k]:.9g} s at {s.locate(k)} {what} (previous "
            f"{t[k - 1]:.9g} s at {s.locate(k - 1)})",
            source=src,
            field=f"t ({s.where})",
            allowed="strictly increasing time stamps",
        )
    if not np.all(np.isfinite(d)):  # finite stamps whose differences overflow
        k = int(np.argmax(~np.isfinite(d))) + 1
        raise InputError(
            f"time stamp {t[k]:.9g} s at {s.locate(k)} is no time of a log (a corrupt record)",
            source=src,
            field=f"t ({s.where})",
            allowed="finite, strictly increasing time stamps",
        )
    return t


def _check_heading(psi: np.ndarray, t: np.ndarray, unit: str, s: Series, i0: int, src: str) -> np.ndarray:
    """psi may wrap (or be unwrapped already): check the heading's rate over 1 s baselines of the
    unwrapped heading (sensor noise averages out over 1 s; a 2 pi wrap is no motion). Returns
    the unwrapped heading."""
    unwrapped = np.unwrap(psi)
    m = max(1, min(t.size - 1, round(1.0 / median(np.diff(t)))))
    rate = np.abs(unwrapped[m:] - unwrapped[:-m]) / (t[m:] - t[:-m])
    if rate.size == 0 or not exceeds_quantile(rate, 0.9, RATE_BOUND):
        return unwrapped
    typical = float(np.percentile(rate, 90))
    if typical > RATE_BOUND:
        k = int(np.argmax(rate >= typical))
        guess = "deg" if unit == "rad" else None
        hint = f"; {guess} suspected: declare units: {{psi: {guess}}}" if guess else ""
        raise InputError(
            f"heading changes at {typical:.4g} rad/s (90th percentile over 1 s, near "
            f"{s.locate(i0 + k)}), more than an AUV can turn{hint}",
            source=src,
            field=f"psi ({s.where})",
            allowed=f"heading rate <= {RATE_BOUND:.4g} rad/s",
        )
    return unwrapped


def _find_gaps(
    channels: Mapping[str, tuple[np.ndarray, np.ndarray]], log_dt: Mapping[str, float], max_gap: float
) -> list[Gap]:
    """Gaps of each time axis once; named "t" when every channel shares the axis, else by the
    channels that do (a bag topic's)."""
    axes: dict[int, list[str]] = {}
    for ch, (tw, _) in channels.items():
        axes.setdefault(id(tw), []).append(ch)
    gaps: list[Gap] = []
    for chans in axes.values():
        tw = channels[chans[0]][0]
        name = "t" if len(axes) == 1 else "/".join(chans)
        idx = np.flatnonzero(np.diff(tw) > max_gap * log_dt[chans[0]])
        gaps.extend(Gap(float(tw[i]), float(tw[i + 1]), name) for i in idx)
    gaps.sort(key=lambda g: (g.start_s, g.end_s))
    return gaps


def _stretches(span0: float, span1: float, gaps: list[Gap]) -> list[tuple[float, float]]:
    """[span0, span1] minus the open gap intervals."""
    out = []
    a = span0
    for g in gaps:
        if g.end_s <= a:
            continue
        if g.start_s >= span1:
            break
        if g.start_s > a:
            out.append((a, g.start_s))
        a = max(a, g.end_s)
    if span1 > a:
        out.append((a, span1))
    return out


def _block(
    channels: Mapping[str, tuple[np.ndarray, np.ndarray]],
    names: tuple[str, ...],
    n: int,
    fill: float,
    sample: Any,
) -> np.ndarray:
    """(n, len(names)) with the channels resampled straight into their columns, ``fill`` for the
    absent ones; column-major (each channel contiguous: that is how a Record is read)."""
    out = np.empty((len(names), n))
    for j, ch in enumerate(names):
        if ch in channels:
            sample(ch, out[j], *channels[ch])
        else:
            out[j] = fill
    return out.T


#: a grid instant counts as a slower channel's sample when the sample lies this many grid steps
#: from it or less (stamps on the grid, or jittered by a few ms at 50 Hz)
SAMPLE_TOLERANCE = 0.25


def sample_instants(tw: np.ndarray, grid: np.ndarray, step: float) -> np.ndarray:
    """(n,) bool over ``grid`` (uniform, ``step`` apart): True at the grid instant nearest each
    own sample ``tw`` of a channel slower than the grid, when that sample lies within
    :data:`SAMPLE_TOLERANCE` steps of it. The values there are the channel's samples (exactly
    so when its stamps sit on the grid); between them they are interpolated."""
    out = np.zeros(grid.size, dtype=bool)
    pos = (tw - grid[0]) / step
    k = np.rint(pos)
    ok = (k >= 0) & (k < grid.size) & (np.abs(pos - k) <= SAMPLE_TOLERANCE + 1e-9)
    out[k[ok].astype(np.intp)] = True
    return out


def _grid_slice(tw: np.ndarray, grid: np.ndarray, step: float) -> slice | None:
    """The samples of ``tw`` that sit on ``grid`` (within 1e-6 step), or None: interpolate."""
    i0 = int(np.searchsorted(tw, grid[0] - 1e-6 * step))
    n = grid.size
    if (
        i0 + n > tw.size
        or abs(tw[i0] - grid[0]) > 1e-6 * step
        or abs(tw[i0 + n - 1] - grid[-1]) > 1e-6 * step
    ):
        return None
    if float(np.max(np.abs(tw[i0 : i0 + n] - grid))) > 1e-6 * step:
        return None
    return slice(i0, i0 + n)
