"""From a raw log to uniform-grid Records: units, checks, trimming, gaps, resampling, summary.

Steps, in order (each refusal is an :class:`InputError` naming the file, the row or channel):

1. every required channel is there (t, u, v, w, p, q, r, phi, theta, psi, and the deflection of
   each surface the vehicle has);
2. time stamps converted to s, finite and strictly increasing (the row of the first offender);
3. the ``start_s``/``end_s`` window (seconds after the log's first sample) is cut out;
4. values converted to SI with the declared units, times ``scale``; NaN/inf refused (row and
   channel); magnitudes no AUV reaches refused, naming the unit probably meant;
5. psi unwrapped (on each channel's own samples, before any interpolation);
6. a gap (an interval longer than ``max_gap`` times the channel's median interval) splits the
   log; gaps are never bridged; stretches shorter than ``min_duration`` are dropped (and named
   in the summary);
7. each stretch is resampled by linear interpolation onto one uniform grid ``t0 + k dt``
   (``dt`` given, or the finest median interval of the channels); a channel already sampled on
   that grid is copied, not interpolated.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..data.record import Record
from ..errors import InputError
from ..units import DEG_PER_RAD
from .channels import (
    ACCEL_CHANNELS,
    KIND,
    REQUIRED,
    STATE_CHANNELS,
    SURFACE_CHANNELS,
    SURFACE_OF,
    UNITS,
    check_plausible,
)
from .raw import RawLog, Series

MIN_DURATION_S = 5.0  # shortest log (and segment) used
DEFAULT_MAX_GAP = 3.0  # an interval longer than this many median intervals is a gap
MIN_DT_S = 0.001  # finest grid (sessions' finest time step)
MAX_DT_S = 0.2  # coarsest grid: 5 Hz logs (the simulation keeps its own fine step)
RATE_BOUND = math.pi  # rad/s, for the heading's own rate check


@dataclass(frozen=True)
class Gap:
    """An interval with no samples of one channel, longer than the gap limit."""

    start_s: float  # time of the last sample before the gap (log time, s)
    end_s: float  # time of the first sample after it
    channel: str

    @property
    def length_s(self) -> float:
        return self.end_s - self.start_s


@dataclass
class LogSummary:
    """What was read and how it was conditioned, for the report, results.yaml and the TUI."""

    file: str
    format: str
    label: str
    samples: int  # rows / messages read
    dt: float  # grid step, s
    log_dt: dict[str, float]  # median interval of each channel as logged, s
    span_s: tuple[float, float]  # log time of the first and last sample used
    duration_s: float  # total duration of the segments kept, s
    window_s: tuple[float, float | None]  # start_s, end_s asked for
    segments: list[dict[str, float]]  # start_s, end_s, samples of each kept segment
    dropped: list[dict[str, float]]  # segments shorter than min_duration
    gaps: list[Gap]
    ranges: dict[str, tuple[float, float]]  # SI min/max of each present channel (kept samples)
    surge: dict[str, float]  # mean, min, max, variation_pct
    units: dict[str, str]  # unit each channel was read in
    scale: dict[str, float]
    columns: dict[str, str]  # channel -> file column / variable / topic:field
    present: tuple[str, ...]
    warnings: list[str] = field(default_factory=list)

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.dt

    def to_dict(self) -> dict[str, Any]:
        """Plain types only (for results.yaml)."""
        return {
            "file": self.file,
            "format": self.format,
            "label": self.label,
            "samples": int(self.samples),
            "dt_s": _f(self.dt),
            "rate_hz": _f(self.rate_hz),
            "log_dt_s": {k: _f(v) for k, v in self.log_dt.items()},
            "span_s": [_f(self.span_s[0]), _f(self.span_s[1])],
            "duration_s": _f(self.duration_s),
            "window_s": [_f(self.window_s[0]), None if self.window_s[1] is None else _f(self.window_s[1])],
            "segments": [
                {k: (int(v) if k == "samples" else _f(v)) for k, v in s.items()} for s in self.segments
            ],
            "dropped_segments": [
                {k: (int(v) if k == "samples" else _f(v)) for k, v in s.items()} for s in self.dropped
            ],
            "gaps": [
                {"start_s": _f(g.start_s), "length_s": _f(g.length_s), "channel": g.channel}
                for g in self.gaps
            ],
            "ranges": {k: [_f(a), _f(b)] for k, (a, b) in self.ranges.items()},
            "surge": {k: _f(v) for k, v in self.surge.items()},
            "units": dict(self.units),
            "scale": dict(self.scale),
            "columns": dict(self.columns),
            "present": list(self.present),
            "warnings": list(self.warnings),
        }

    def lines(self) -> list[str]:
        """A few human lines (report, TUI detail)."""
        out = [
            (
                f"{self.file} ({self.format}): {self.samples} samples, {self.duration_s:.1f} s used "
                f"in {len(self.segments)} segment(s), grid {self.dt:g} s ({self.rate_hz:.4g} Hz)"
            ),
            (
                f"surge {self.surge['mean']:.3f} m/s (min {self.surge['min']:.3f}, max "
                f"{self.surge['max']:.3f}, varies {self.surge['variation_pct']:.1f} %)"
            ),
        ]
        if self.gaps:
            out.append(
                "gaps: "
                + ", ".join(f"{g.length_s:.3g} s at {g.start_s:.6g} s ({g.channel})" for g in self.gaps[:5])
                + (f" and {len(self.gaps) - 5} more" if len(self.gaps) > 5 else "")
            )
        if self.dropped:
            out.append(f"dropped {len(self.dropped)} stretch(es) shorter than {MIN_DURATION_S:g} s")
        out.extend(f"warning: {w}" for w in self.warnings)
        return out


def _f(x: float) -> float:
    return float(f"{float(x):.12g}")


@dataclass
class LogData:
    """A log read and conditioned: one Record per segment, and the summary."""

    records: tuple[Record, ...]
    summary: LogSummary

    @property
    def record(self) -> Record:
        """The only segment (an error when the log was split: use ``records``)."""
        if len(self.records) != 1:
            raise ValueError(f"{self.summary.file} has {len(self.records)} segments; use .records")
        return self.records[0]

    def __iter__(self) -> Iterator[Record]:
        return iter(self.records)

    def __len__(self) -> int:
        return len(self.records)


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
    start_s: float | None = None,
    end_s: float | None = None,
    dt: float | None = None,
    label: str | None = None,
    vehicle: Any = None,
    max_gap: float = DEFAULT_MAX_GAP,
    min_duration: float = MIN_DURATION_S,
) -> LogData:
    """Check, trim, convert, segment and resample ``raw`` (see the module docstring)."""
    src = raw.source
    _check_required(raw, vehicle)
    start = _number(start_s, "start_s", src, "seconds after the log's first sample, >= 0")
    end = _number(end_s, "end_s", src, "seconds after the log's first sample, > start_s")
    grid_dt = _number(dt, "dt", src, f"a time step >= {MIN_DT_S:g} s")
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
    if grid_dt is not None and grid_dt < MIN_DT_S:
        raise InputError(
            f"dt {grid_dt:g} s is finer than any log needs",
            source=src,
            field="dt",
            allowed=f"dt >= {MIN_DT_S:g} s",
        )

    t_unit, t_factor = units["t"]
    if raw.time_in_seconds and t_unit != "s":
        raise InputError(
            "a bag's time stamps are read from the messages, not in a declared unit",
            source=src,
            field="units.t",
            allowed="leave units.t out for bags",
        )

    # 2. time stamps: each distinct time axis once
    times: dict[int, np.ndarray] = {}
    for s in raw.series.values():
        if id(s.t) not in times:
            times[id(s.t)] = _check_time(s, t_factor, t_unit, src)
    t_first = min(float(t[0]) for t in times.values())
    t_last = max(float(t[-1]) for t in times.values())
    lo = t_first + (start or 0.0)
    hi = t_first + end if end is not None else math.inf
    if lo >= t_last:
        raise InputError(
            f"start_s {start:g} is beyond the log's end ({t_last - t_first:.6g} s)",
            source=src,
            field="start_s",
            allowed=f"0 <= start_s < {t_last - t_first:.6g}",
        )

    # 3.-5. window, units, checks, unwrap
    channels: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    log_dt: dict[str, float] = {}
    windows: dict[tuple[int, int, int], np.ndarray] = {}  # one window view per time axis
    intervals: dict[int, float] = {}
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
        unit, factor = units[ch]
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
        gain = factor * scale.get(ch, 1.0)
        values = values * gain if gain != 1.0 else values  # a view when nothing changes
        if ch == "psi":
            _check_heading(values, tw, unit, s, i0, src)
            values = np.unwrap(values)
        else:
            extent = max(abs(lo_v), abs(hi_v)) * abs(gain)
            check_plausible(
                ch, values, unit, factor, s.where, src, lambda k, s=s, i0=i0: s.locate(i0 + k), extent=extent
            )
        channels[ch] = (tw, values)
        if id(tw) not in intervals:
            intervals[id(tw)] = _interval(tw)
        log_dt[ch] = intervals[id(tw)]

    # grid step
    finest = min(log_dt.values())
    step = grid_dt if grid_dt is not None else finest
    _check_step(step, grid_dt is not None, t_unit, src, raw.time_where)

    # 6. gaps and segments
    span0 = max(float(tw[0]) for tw, _ in channels.values())
    span1 = min(float(tw[-1]) for tw, _ in channels.values())
    duration = span1 - span0
    if duration < min_duration:
        raise InputError(
            f"the log is {duration:.3g} s long"
            + (" after trimming" if start is not None or end is not None else ""),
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

    # 7. resample each segment
    name = label or raw.source
    vname = getattr(vehicle, "name", "") if vehicle is not None else ""
    L = float(getattr(vehicle, "L", math.nan)) if vehicle is not None else math.nan
    present = frozenset(("t",) + tuple(channels))
    records = []
    seg_info = []
    for k, (a, b) in enumerate(kept):
        n = math.floor((b - a) / step * (1 + 1e-12) + 1e-9) + 1
        grid = a + step * np.arange(n)
        on_grid: dict[int, slice | None] = {}

        def sample(
            ch: str,
            out: np.ndarray,
            tw: np.ndarray,
            vals: np.ndarray,
            grid: np.ndarray = grid,
            on_grid: dict[int, slice | None] = on_grid,
        ) -> None:
            if id(tw) not in on_grid:
                on_grid[id(tw)] = _grid_slice(tw, grid, step)
            where = on_grid[id(tw)]
            out[:] = vals[where] if where is not None else np.interp(grid, tw, vals)

        u = np.empty(n)
        sample("u", u, *channels["u"])
        states = _block(channels, STATE_CHANNELS, n, np.nan, sample)
        defl = _block(channels, SURFACE_CHANNELS, n, 0.0, sample)
        acc = (
            _block(channels, ACCEL_CHANNELS, n, np.nan, sample)
            if any(ch in channels for ch in ACCEL_CHANNELS)
            else None
        )
        seg_label = name if len(kept) == 1 else f"{name} [segment {k + 1}/{len(kept)}]"
        meta = {
            "file": raw.source,
            "format": raw.format,
            "rate_hz": 1.0 / step,
            "segment": k + 1,
            "segments": len(kept),
            "gaps": len(gaps),
            "units": {ch: units[ch][0] for ch in present},
            "columns": dict(raw.columns),
            "log_label": name,
        }
        records.append(
            Record(
                label=seg_label,
                t=grid,
                dt=step,
                u=u,
                states=states,
                deflections=defl,
                L=L,
                vehicle=vname,
                accelerations=acc,
                source=raw.source,
                present=present,
                meta=meta,
            )
        )
        seg_info.append({"start_s": a - t_first, "end_s": grid[-1] - t_first, "samples": n})

    _check_rates_against_angles(records, raw, units)
    summary = _summary(
        raw,
        name,
        step,
        log_dt,
        records,
        seg_info,
        dropped,
        gaps,
        units,
        scale,
        present,
        t_first,
        (start or 0.0, end),
    )
    return LogData(records=tuple(records), summary=summary)


RATE_ANGLE = (("p", "phi"), ("q", "theta"), ("r", "psi"))
MIN_MOTION_RAD = 0.05  # the angle must move this much (and the rate integrate to it) to judge


def _check_rates_against_angles(
    records: list[Record], raw: RawLog, units: Mapping[str, tuple[str, float]]
) -> None:
    """A rate must integrate to its angle's change (p ~ phi_dot, q ~ theta_dot, r ~ psi_dot for
    the small roll and pitch of an AUV): a factor near 57.3 between them is a deg / rad mix-up,
    a factor near -1 a sign convention that differs. Judged only when the angle moves."""
    for rate, angle in RATE_ANGLE:
        da, ir = [], []
        for rec in records:
            every = max(1, rec.n // 20000)  # the fit needs no more points than that
            m = (rec.n - 1) // every  # stretches of `every` steps
            x = rec[angle]
            # the rate averaged over each stretch, integrated stretch by stretch
            y = rec[rate][: m * every].reshape(m, every).mean(axis=1)
            da.append(x[every : m * every + 1 : every] - x[0])
            ir.append(np.cumsum(y) * (every * rec.dt))
        a, b = np.concatenate(da), np.concatenate(ir)
        if (
            max(np.max(np.abs(a)), np.max(np.abs(b))) < MIN_MOTION_RAD
            or min(np.max(np.abs(a)), np.max(np.abs(b))) <= 0
        ):
            continue
        corr = float(np.corrcoef(a, b)[0, 1]) if np.std(a) > 0 and np.std(b) > 0 else 0.0
        if not abs(corr) >= 0.9:
            continue
        k = float(np.dot(a, b) / np.dot(b, b))  # angle change = k * integral of the rate
        rw, aw = raw.series[rate].where, raw.series[angle].where
        field = f"{rate} ({rw}) and {angle} ({aw})"
        allowed = f"{rate} in rad/s integrating to {angle} in rad, same sign convention"
        if 1 / (3 * DEG_PER_RAD) <= k <= 3 / DEG_PER_RAD and units[rate][0] != "deg/s":
            raise InputError(
                f"{angle} changes only {k:.3g} times the integral of {rate}; "
                f"deg/s suspected for {rate}: declare units: {{{rate}: deg/s}}",
                source=raw.source,
                field=field,
                allowed=allowed,
            )
        if DEG_PER_RAD / 3 <= k <= 3 * DEG_PER_RAD and units[angle][0] != "deg":
            raise InputError(
                f"{angle} changes {k:.3g} times the integral of {rate}; deg suspected "
                f"for {angle}: declare units: {{{angle}: deg}}",
                source=raw.source,
                field=field,
                allowed=allowed,
            )
        if -1.5 <= k <= -1 / 1.5:
            raise InputError(
                f"{angle} turns against {rate} ({angle} changes {k:.3g} times the "
                f"integral of {rate}): a sign convention differs; flip one with "
                f"scale: {{{rate}: -1}} or scale: {{{angle}: -1}}",
                source=raw.source,
                field=field,
                allowed=allowed,
            )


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
    med = float(np.median(d))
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
    return t


def _check_heading(psi: np.ndarray, t: np.ndarray, unit: str, s: Series, i0: int, src: str) -> None:
    """psi may wrap (or be unwrapped already): check the heading's rate over 1 s baselines of the
    unwrapped heading (sensor noise averages out over 1 s; a 2 pi wrap is no motion)."""
    unwrapped = np.unwrap(psi)
    m = max(1, min(t.size - 1, round(1.0 / float(np.median(np.diff(t))))))
    rate = np.abs(unwrapped[m:] - unwrapped[:-m]) / (t[m:] - t[:-m])
    if rate.size == 0:
        return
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


def _check_step(step: float, given: bool, t_unit: str, src: str, where: str) -> None:
    coarsest = MAX_DT_S
    if step > coarsest * (1 + 1e-9):
        if given:
            raise InputError(
                f"dt {step:g} s is coarser than the identification allows",
                source=src,
                field="dt",
                allowed=f"{MIN_DT_S:g} s <= dt <= {coarsest:g} s",
            )
        hint = ""
        if step > 1.0:
            for unit, factor in sorted(UNITS["time"].items(), key=lambda kv: kv[1]):
                if (
                    factor < UNITS["time"][t_unit]
                    and MIN_DT_S <= step * factor / UNITS["time"][t_unit] <= coarsest
                ):
                    hint = f"; {unit} suspected: declare units: {{t: {unit}}}"
                    break
        raise InputError(
            f"median sample interval {step:.4g} s is coarser than the identification allows{hint}",
            source=src,
            field=f"t ({where})",
            allowed=f"logs sampled every {coarsest:g} s or faster",
        )
    if step < MIN_DT_S and not given:
        hint = ""
        for unit, factor in sorted(UNITS["time"].items(), key=lambda kv: -kv[1]):
            if (
                factor > UNITS["time"][t_unit]
                and MIN_DT_S <= step * factor / UNITS["time"][t_unit] <= coarsest
            ):
                hint = f"; {unit} suspected: declare units: {{t: {unit}}}"
                break
        raise InputError(
            f"median sample interval {step:.3g} s is finer than {MIN_DT_S:g} s"
            f"{hint or '; give a coarser dt to resample'}",
            source=src,
            field=f"t ({where})",
            allowed=f"dt >= {MIN_DT_S:g} s",
        )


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


def _summary(
    raw: RawLog,
    label: str,
    step: float,
    log_dt: dict[str, float],
    records: list[Record],
    seg_info: list[dict[str, float]],
    dropped: list[tuple[float, float]],
    gaps: list[Gap],
    units: Mapping[str, tuple[str, float]],
    scale: Mapping[str, float],
    present: frozenset[str],
    t_first: float,
    window: tuple[float, float | None],
) -> LogSummary:
    ranges: dict[str, tuple[float, float]] = {}
    for ch in sorted(present - {"t"}, key=lambda c: list(KIND).index(c)):
        ranges[ch] = (min(float(r[ch].min()) for r in records), max(float(r[ch].max()) for r in records))
    u = records[0].u if len(records) == 1 else np.concatenate([r.u for r in records])
    mean = float(u.mean())
    variation = 100.0 * (float(u.max()) - float(u.min())) / abs(mean) if mean else math.inf
    warnings = []
    if mean <= 0.05:
        warnings.append(f"mean surge {mean:.3g} m/s: the model needs the vehicle under way")
    t0 = float(records[0].t[0])
    t1 = float(records[-1].t[-1])
    return LogSummary(
        file=raw.source,
        format=raw.format,
        label=label,
        samples=raw.samples,
        dt=step,
        log_dt=dict(log_dt)
        if len({id(s.t) for s in raw.series.values()}) > 1
        else {"t": min(log_dt.values())},
        span_s=(t0 - t_first, t1 - t_first),
        duration_s=float(sum(r.duration for r in records)),
        window_s=window,
        segments=seg_info,
        dropped=[{"start_s": a - t_first, "end_s": b - t_first} for a, b in dropped],
        gaps=[Gap(g.start_s - t_first, g.end_s - t_first, g.channel) for g in gaps],
        ranges=ranges,
        surge={"mean": mean, "min": float(u.min()), "max": float(u.max()), "variation_pct": variation},
        units={ch: units[ch][0] for ch in ("t",) + tuple(sorted(present - {"t"}, key=list(KIND).index))},
        scale=dict(scale),
        columns=dict(raw.columns),
        present=tuple(sorted(present, key=list(KIND).index)),
        warnings=warnings,
    )
