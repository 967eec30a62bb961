"""What a log file says about its size, read without parsing a sample, and what reading it costs.

:func:`probe_log` asks the log readers' own index (:meth:`LogEntry.scan
<auvtui.sessions.logentry.LogEntry.scan>`, :func:`auvtui.logs.scan_log`: a CSV's header,
newline count and last rows; a .mat file's shapes and time vector; a bag's message counts)
for the samples of each channel the entry maps, the window's span and the grid a read makes,
and adds the bytes the reader holds while parsing those samples. The memory estimate
(:mod:`auvtui.sessions.footprint`) and a log entry's ``duration_s`` use it, so a session with a
10 GB log loads and is sized at once. The bytes per value are measured by
``benchmarks/bench_memory.py``.
"""

from __future__ import annotations

import importlib.util
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import InputError

#: reading a CSV, per value of the used columns: numpy.loadtxt's growing buffer and the
#: column-major copy; pyarrow's reader (when installed): one float64 per value and the batch
#: in flight (9.2 bytes measured on a 1e7-row, 16-column log)
CSV_VALUE_BYTES = 16.0
CSV_ARROW_VALUE_BYTES = 9.0
#: pyarrow itself once loaded (its libraries, allocator and thread pool), held to the end
CSV_ARROW_BASE_BYTES = 45e6
#: reading a .mat, per value of the variables the reader loads: v7.3 (h5py reads each
#: dataset into one float64 array), v5 (scipy.io.loadmat, and the float64 copy)
MAT73_VALUE_BYTES = 8.0
MAT_VALUE_BYTES = 16.0
#: reading a bag, per message: the deserialised message and its extracted fields
BAG_MESSAGE_BYTES = 1200.0

#: a .mat file is read as far as the entry maps it (only those variables / datasets)
MAT73_READS_EVERY_DATASET = False


@dataclass(frozen=True)
class LogProbe:
    """What a log file says about its size without its samples being parsed."""

    rows: int  # samples of the most-sampled channel (rows, messages)
    values: int  # numbers the reader parses and holds while reading (every mapped channel)
    duration_s: float  # the span of the window's time stamps
    read_bytes: float  # the reader's own transient need
    grid: int = 0  # samples per Record channel on the grid a read makes
    dt: float = math.nan  # that grid's step, s
    library_bytes: float = 0.0  # the reader's library once loaded (pyarrow), held to the end

    @property
    def interval_s(self) -> float:
        """The mean sample interval of the most-sampled channel."""
        return self.duration_s / (self.rows - 1) if self.rows > 1 else math.nan


_PROBES: dict[tuple, LogProbe | None] = {}


def probe_log(entry: Any, base_dir: Path | None) -> LogProbe | None:
    """The size of a log entry's file without parsing its samples; None when the file cannot
    be scanned (the run's own reading then names the problem). Kept per file version and
    entry, so the check before a run and the report after it scan once."""
    path = entry.path(base_dir)
    try:
        st = path.stat()
    except OSError:
        return None
    key = (str(path), st.st_size, st.st_mtime_ns, hash(entry))
    if key not in _PROBES:
        _PROBES[key] = _probe(entry, base_dir, path)
    return _PROBES[key]


def _probe(entry: Any, base_dir: Path | None, path: Path) -> LogProbe | None:
    try:
        scan = entry.scan(base_dir)
    except (InputError, OSError, ValueError):
        return None
    except Exception:  # noqa: BLE001 - a library's own error on a damaged file: the read names it
        return None
    rows = max(scan.samples.values(), default=0)
    if scan.format == "rosbag":
        try:
            values = _bag_messages(entry, path, scan)
        except InputError:
            return None
    else:  # the time column is parsed beside the channels
        values = int(scan.file_samples) + rows
    library = 0.0
    if scan.format == "csv":
        fast = importlib.util.find_spec("pyarrow") is not None
        per_value = CSV_ARROW_VALUE_BYTES if fast else CSV_VALUE_BYTES
        library = CSV_ARROW_BASE_BYTES if fast else 0.0
    elif scan.format.startswith("mat"):
        from ..logs.matlog import is_mat73

        per_value = MAT73_VALUE_BYTES if is_mat73(path) else MAT_VALUE_BYTES
    else:
        per_value = BAG_MESSAGE_BYTES
    return LogProbe(
        rows,
        values,
        float(scan.duration_s),
        per_value * values,
        int(scan.grid_samples),
        float(scan.dt),
        library,
    )


def _bag_messages(entry: Any, path: Path, scan: Any) -> int:
    """The messages a bag's reader decodes: those of each topic the entry maps, once (several
    channels of one topic share its messages)."""
    from ..logs.baglog import parse_field_spec
    from ..logs.reader import read_options

    eff = entry.effective()
    opts = read_options(path, str(path), "rosbag", eff["columns"] or None, None, None, None, None, None, None)
    per_topic: dict[str, int] = {}
    for ch, spec in opts.columns.items():
        if ch in scan.samples:
            per_topic[parse_field_spec(spec, ch, str(path))[0]] = scan.samples[ch]
    return int(sum(per_topic.values()))


def grid_step(entry: Any, probe: LogProbe) -> float:
    """The step of the grid the log is resampled onto (the readers' own rule)."""
    return probe.dt


def grid_samples(entry: Any, probe: LogProbe) -> int:
    """Samples per Record channel of the grid the log is resampled onto."""
    return probe.grid


__all__ = ["LogProbe", "grid_samples", "grid_step", "probe_log"]
