"""A log's size without reading its data: samples per channel, rates, duration, grid samples.

For a memory estimate before a run: :func:`scan_log` answers from what a file says about
itself. A CSV's rows are counted (newlines; no number is parsed but the time stamps of the
first rows and of the last one); a .mat file's variables have their shapes in its index (the
time vector alone is read); a bag's topics have their message counts and its start and end
times in its index (no message is decoded). The grid is the one :func:`auvtui.logs.read_log`
would choose (:mod:`auvtui.logs.grid`, from the estimated rates), so ``grid_samples`` is the
number of samples of each Record channel the read would make (gaps aside).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .frames import source_channel
from .grid import GRID_CHANNELS, MAX_DT_S, MIN_DT_S
from .reader import ReadOptions, msg_type_defs, read_options
from .vehicleref import vehicle_of

HEAD_ROWS = 200  # rows whose time stamps give a CSV's rate
TAIL_BYTES = 1 << 16


@dataclass(frozen=True)
class LogScan:
    """What a log holds, from its index (see the module docstring)."""

    file: str
    format: str
    samples: dict[str, int]  # canonical channel -> samples in the file (at its own rate)
    log_dt: dict[str, float]  # canonical channel -> its own sample interval, s (estimated)
    duration_s: float  # the time the channels span (the window applied)
    dt: float  # the grid step a read would use
    grid_samples: int  # samples per Record channel on that grid

    @property
    def file_samples(self) -> int:
        """All channels' samples as the file holds them."""
        return int(sum(self.samples.values()))

    def to_dict(self) -> dict[str, Any]:
        return {
            "file": self.file,
            "format": self.format,
            "samples": dict(self.samples),
            "log_dt_s": dict(self.log_dt),
            "duration_s": self.duration_s,
            "dt_s": self.dt,
            "grid_samples": self.grid_samples,
        }


def scan_log(
    path: str | os.PathLike[str],
    *,
    format: str | None = None,
    columns: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
    frame: str | None = None,
    msg_types: Sequence[str | os.PathLike[str]] | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    dt: float | None = None,
    vehicle: Any = None,
    variable: str | None = None,
    **_ignored: Any,
) -> LogScan:
    """The sample counts and rates of a log, without reading its data (the keywords are
    :func:`auvtui.logs.read_log`'s; those that change values, not sizes, are ignored).
    Raises InputError for a file that cannot be scanned (it would not read either)."""
    p = Path(path)
    source = str(path)
    opts = read_options(p, source, format, columns, units, None, None, frame, msg_types, variable)
    if opts.format == "csv":
        counts, spans = _scan_csv(p, source, opts)
    elif opts.format == "mat":
        counts, spans = _scan_mat(p, source, opts)
    else:
        counts, spans = _scan_bag(p, source, opts)
    canonical = {ch: source_channel(ch, opts.frame) for ch in counts}  # x <-> y in enu-flu
    samples = {ch: counts[canonical[ch]] for ch in counts}
    log_dt = {
        ch: (spans[canonical[ch]][1] - spans[canonical[ch]][0]) / max(samples[ch] - 1, 1) for ch in samples
    }
    lo = max(a for a, _ in spans.values())
    hi = min(b for _, b in spans.values())
    t0 = min(a for a, _ in spans.values())
    if start_s is not None:
        lo = max(lo, t0 + float(start_s))
    if end_s is not None:
        hi = min(hi, t0 + float(end_s))
    duration = max(0.0, hi - lo)
    vehicle_of(vehicle)  # a bad vehicle reference is refused as by read_log
    used = [c for c in GRID_CHANNELS if c in log_dt and log_dt[c] > 0] or [c for c in log_dt if log_dt[c] > 0]
    step = float(dt) if dt is not None else (min(log_dt[c] for c in used) if used else MAX_DT_S)
    step = min(max(step, MIN_DT_S), MAX_DT_S) if math.isfinite(step) else MAX_DT_S
    grid = int(math.floor(duration / step + 1e-9)) + 1 if duration > 0 else 0
    return LogScan(source, opts.format, samples, log_dt, duration, step, grid)


def _scan_csv(
    p: Path, source: str, opts: ReadOptions
) -> tuple[dict[str, int], dict[str, tuple[float, float]]]:
    from .csvlog import csv_layout, universal_lines

    lay = csv_layout(p, source, opts.columns)
    t_col = lay.seen[lay.mapping["t"]]
    factor = opts.units["t"][1]
    skip = lay.header_idx + 1
    with open(p, "rb") as f:
        head = f.read(1 << 20)
        newline = b"\n" if b"\n" in head else b"\r"
        lines = universal_lines(head).split(b"\n")[skip:-1]
        first_rows = [ln for ln in lines if _is_data(ln)][:HEAD_ROWS]
        total = head.count(newline)
        ends_with_newline = head.endswith(newline)
        while True:
            chunk = f.read(1 << 22)
            if not chunk:
                break
            total += chunk.count(newline)
            ends_with_newline = chunk.endswith(newline)
        f.seek(max(0, lay.size - TAIL_BYTES))
        tail = universal_lines(f.read(TAIL_BYTES))
    last = [ln for ln in tail.split(b"\n") if _is_data(ln)]
    rows = max(0, total + (0 if ends_with_newline else 1) - skip)
    times = [x for x in (_field(ln, t_col, lay.delimiter) for ln in first_rows) if math.isfinite(x)]
    t_end = _field(last[-1], t_col, lay.delimiter) if last else math.nan
    if not times or not math.isfinite(t_end):
        raise InputError("no readable time stamps in the first rows", source=source, allowed="numeric t")
    span = (times[0] * factor, t_end * factor)
    counts = {ch: rows for ch in lay.mapping if ch != "t"}
    return counts, {ch: span for ch in counts}


def _is_data(line: bytes) -> bool:
    s = line.strip()
    return bool(s) and not s.startswith(b"#")


def _field(line: bytes, k: int, delimiter: str | None) -> float:
    parts = line.decode("latin-1").split(delimiter) if delimiter else line.decode("latin-1").split()
    try:
        return float(parts[k].strip().strip('"'))
    except (IndexError, ValueError):
        return math.nan


def _scan_mat(
    p: Path, source: str, opts: ReadOptions
) -> tuple[dict[str, int], dict[str, tuple[float, float]]]:
    from .matlog import scan_mat

    counts, t = scan_mat(p, source, opts.columns, opts.variable)
    factor = opts.units["t"][1]
    if t.size == 0 or not np.all(np.isfinite(t[[0, -1]])):
        raise InputError("no readable time stamps", source=source, allowed="a numeric time vector")
    span = (float(t[0]) * factor, float(t[-1]) * factor)
    return counts, {ch: span for ch in counts}


def _scan_bag(
    p: Path, source: str, opts: ReadOptions
) -> tuple[dict[str, int], dict[str, tuple[float, float]]]:
    from .baglog import scan_bag

    found = scan_bag(p, source, opts.columns, msg_type_defs(opts, source))
    counts = {ch: n for ch, (n, _) in found.items()}
    spans = {ch: (0.0, d) for ch, (_, d) in found.items()}
    return counts, spans
