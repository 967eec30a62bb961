"""What a log read gives: its Records (one per gap-free segment) and a summary of what was read
and how it was conditioned (the report, results.yaml and the TUI show it)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from ..data.record import Record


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
    surge: dict[str, float]  # mean, min, max, variation_pct (of the smoothed surge)
    units: dict[str, str]  # unit each channel was read in
    scale: dict[str, float]
    columns: dict[str, str]  # channel -> file column / variable / topic:field
    present: tuple[str, ...]
    warnings: list[str] = field(default_factory=list)
    grid_set_by: tuple[str, ...] = ()  # the channels whose rate set the grid (() : dt given)
    frame: str = "ned-frd"  # the frame the file was logged in (converted to NED/FRD)
    noise: dict[str, float] = field(default_factory=dict)  # 1-sigma sensor noise, SI, per channel
    noise_source: dict[str, str] = field(default_factory=dict)  # "given" or "estimated"
    notes: list[str] = field(default_factory=list)  # what the file readers said (counted)
    min_duration_s: float = 5.0

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.dt

    def grid_reason(self) -> str:
        """``dt given`` or ``the rate of p, q, r``."""
        return "dt given" if not self.grid_set_by else "the rate of " + ", ".join(self.grid_set_by)

    def to_dict(self) -> dict[str, Any]:
        """Plain types only (for results.yaml)."""
        return {
            "file": self.file,
            "format": self.format,
            "label": self.label,
            "samples": int(self.samples),
            "dt_s": _f(self.dt),
            "rate_hz": _f(self.rate_hz),
            "grid": self.grid_reason(),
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
            "frame": self.frame,
            "noise": {k: _f(v) for k, v in self.noise.items()},
            "noise_source": dict(self.noise_source),
            "units": dict(self.units),
            "scale": dict(self.scale),
            "columns": dict(self.columns),
            "present": list(self.present),
            "warnings": list(self.warnings),
            "notes": list(self.notes),
        }

    def lines(self) -> list[str]:
        """A few human lines (report, TUI detail)."""
        out = [
            (
                f"{self.file} ({self.format}{'' if self.frame == 'ned-frd' else ', ' + self.frame}): "
                f"{self.samples} samples, {self.duration_s:.1f} s used in {len(self.segments)} "
                f"segment(s), grid {self.dt:g} s ({self.rate_hz:.4g} Hz, {self.grid_reason()})"
            ),
        ]
        rates = _rates_line(self.log_dt, self.dt)
        if rates:
            out.append(rates)
        out.append(
            f"surge {self.surge['mean']:.3f} m/s (smoothed: min {self.surge['min']:.3f}, max "
            f"{self.surge['max']:.3f}, varies {self.surge['variation_pct']:.1f} %)"
        )
        if self.noise:
            given = [c for c in self.noise if self.noise_source.get(c) == "given"]
            text = ", ".join(f"{c} {v:.3g}" for c, v in self.noise.items())
            out.append(
                f"noise (1 sigma, SI, at the logged rate): {text}"
                + (f"; given: {', '.join(given)}, the rest estimated" if given else "; all estimated")
            )
        if self.gaps:
            out.append(
                "gaps: "
                + ", ".join(f"{g.length_s:.3g} s at {g.start_s:.6g} s ({g.channel})" for g in self.gaps[:5])
                + (f" and {len(self.gaps) - 5} more" if len(self.gaps) > 5 else "")
            )
        if self.dropped:
            out.append(f"dropped {len(self.dropped)} stretch(es) shorter than {self.min_duration_s:g} s")
        out.extend(f"warning: {w}" for w in self.warnings)
        out.extend(f"note: {n}" for n in self.notes)
        return out


def _rates_line(log_dt: dict[str, float], dt: float) -> str:
    """``logged rates: p, q, r 50 Hz (averaged); u, v, w 10 Hz`` for a multi-rate log (a
    channel faster than the grid is averaged onto it, a slower one interpolated and fitted,
    validated and its noise taken at its own samples only)."""
    from ..data.resample import averages

    if len(log_dt) <= 1:
        return ""
    by: dict[float, list[str]] = {}
    for ch, step in log_dt.items():
        by.setdefault(float(f"{step:.6g}"), []).append(ch)
    if len(by) <= 1:
        return ""
    parts = []
    for step in sorted(by):
        tag = (
            " (interpolated; fitted at its own samples)"
            if step > dt * (1 + 1e-6)
            else " (averaged)"
            if averages(step, dt)
            else ""
        )
        parts.append(f"{', '.join(by[step])} {1.0 / step:.4g} Hz{tag}")
    return "logged rates: " + "; ".join(parts)


def _f(x: float) -> float:
    value = float(x)
    return float(f"{value:.12g}") if math.isfinite(value) else value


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
