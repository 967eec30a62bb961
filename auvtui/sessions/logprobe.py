"""What a log file says about its size, read without parsing a sample.

:func:`probe_log` gives a log entry's rows, the values its reader holds while reading and the
span of its time stamps: a CSV's header, its newline count and its last row; a .mat file's
shapes (scipy.io.whosmat, h5py) and its time vector alone; a bag's message counts. The memory
estimate (:mod:`auvtui.sessions.footprint`) and a log entry's ``duration_s`` use it, so a session
with a 10 GB log loads and is sized at once. The bytes a reader needs per value it holds are
measured by ``benchmarks/bench_memory.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import InputError

#: reading a CSV, per value of the used columns: loadtxt's growing buffer and the
#: column-major copy
CSV_VALUE_BYTES = 16.0
#: reading a .mat, per value of the variables the reader loads: v7.3 (h5py reads each
#: dataset into one float64 array), v5 (scipy.io.loadmat, and the float64 copy)
MAT73_VALUE_BYTES = 8.0
MAT_VALUE_BYTES = 16.0
#: reading a bag, per message: the deserialised message and its extracted fields
BAG_MESSAGE_BYTES = 1200.0

#: a .mat v7.3 file is read whole: every dataset, mapped or not
MAT73_READS_EVERY_DATASET = True


@dataclass(frozen=True)
class LogProbe:
    """What a log file says about its size without its samples being parsed."""

    rows: int  # samples (rows, messages) in the file
    values: int  # numbers the reader parses and holds while reading (rows x columns read)
    duration_s: float  # last time stamp less the first
    read_bytes: float  # the reader's own transient need

    @property
    def interval_s(self) -> float:
        """The mean sample interval (the reader's grid when no dt is given)."""
        return self.duration_s / (self.rows - 1) if self.rows > 1 else math.nan


def _time_factor(entry: Any) -> float:
    from ..logs.channels import parse_units

    return float(parse_units(entry.units or None)["t"][1])


def _csv_probe(path: Path, entry: Any) -> LogProbe:
    """Header, first and last data row, and the line count (newlines counted in 8 MiB
    blocks: about 1 s per GB, nothing parsed)."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        head = f.read(1 << 16)
        lines = 0
        f.seek(0)
        while block := f.read(1 << 23):
            lines += block.count(b"\n")
        if size and not head.endswith(b"\n") and size <= len(head):
            lines += 1
        f.seek(max(0, size - (1 << 16)))
        tail = f.read()
    text = head.decode("latin-1").splitlines()
    body = [i for i, ln in enumerate(text) if ln.strip() and not ln.lstrip().startswith("#")]
    if len(body) < 2:
        raise ValueError("no data rows in the first 64 KiB")
    header, first = text[body[0]], text[body[1]]
    delimiter = next((d for d in (",", ";", "\t", "|") if header.count(d) and first.count(d)), None)
    names = [n.strip().strip("\"'") for n in (header.split(delimiter) if delimiter else header.split())]
    t_name = (entry.columns or {}).get("t", "t")
    t_col = names.index(t_name) if t_name in names else 0
    last = next(
        ln for ln in reversed(tail.decode("latin-1").splitlines()) if ln.strip() and not ln.startswith("#")
    )

    def t_of(line: str) -> float:
        cells = line.split(delimiter) if delimiter else line.split()
        return float(cells[t_col])

    rows = max(lines - body[1], 1)
    used = _used_columns(names, entry)
    duration = (t_of(last) - t_of(first)) * _time_factor(entry)
    return LogProbe(rows, rows * used, duration, CSV_VALUE_BYTES * rows * used)


def _used_columns(names: list[str], entry: Any) -> int:
    from ..logs.channels import CANONICAL

    mapped = set((entry.columns or {}).values())
    lower = {n.lower() for n in names}
    return max(1, len(mapped | {c for c in CANONICAL if c in names or c in lower}))


def _mat_probe(path: Path, entry: Any) -> LogProbe:
    from ..logs.matlog import is_mat73

    shapes: dict[str, tuple[int, ...]] = {}
    if is_mat73(path):
        import h5py

        with h5py.File(path, "r") as f:

            def visit(name: str, node: Any) -> None:
                if isinstance(node, h5py.Dataset) and not name.startswith("#"):
                    shapes[name.replace("/", ".")] = tuple(int(x) for x in node.shape)

            f.visititems(visit)
        every = MAT73_READS_EVERY_DATASET
        per_value = MAT73_VALUE_BYTES
    else:
        import scipy.io

        shapes = {name: tuple(int(x) for x in shape) for name, shape, _ in scipy.io.whosmat(path)}
        every = True  # scipy.io.loadmat reads every variable
        per_value = MAT_VALUE_BYTES
    t_name = (entry.columns or {}).get("t", "t")
    vectors = {k: max(s) for k, s in shapes.items() if len(s) == 1 or (len(s) == 2 and min(s) == 1)}
    matrices = {k: s for k, s in shapes.items() if len(s) == 2 and min(s) > 1}
    if t_name in vectors:
        rows = vectors[t_name]
    elif entry.variable in matrices:
        rows = max(matrices[entry.variable])
    elif matrices:
        rows = max(max(s) for s in matrices.values())
    else:
        rows = max(vectors.values(), default=0)
    sizes = {k: math.prod(s) for k, s in shapes.items()}
    values = sum(sizes.values()) if every else sum(v for k, v in sizes.items() if rows in shapes[k])
    # the duration is not in the shapes: the mean interval of a MATLAB log is unknown, so the
    # grid is counted at the finest rate the reader accepts for its rows, at most 1 kHz
    duration = _mat_duration(path, t_name, rows)
    return LogProbe(rows, values, duration, per_value * values)


def _mat_duration(path: Path, t_name: str, rows: int) -> float:
    """The span of the time vector, read alone (a few MB at most: one vector)."""
    from ..logs.matlog import is_mat73

    try:
        if is_mat73(path):
            import h5py

            with h5py.File(path, "r") as f:
                node = f[t_name.replace(".", "/")]
                flat = node.shape[0] * (node.shape[1] if len(node.shape) > 1 else 1)
                first = float(node[(0,) * len(node.shape)])
                idx = tuple(s - 1 for s in node.shape)
                return float(node[idx]) - first if flat > 1 else 0.0
        import scipy.io

        t = scipy.io.loadmat(path, variable_names=[t_name], squeeze_me=True).get(t_name)
        if t is not None and getattr(t, "size", 0) > 1:
            return float(t.ravel()[-1] - t.ravel()[0])
    except (OSError, KeyError, ValueError, TypeError, IndexError):
        pass
    return rows * 0.001


def _bag_probe(path: Path, entry: Any) -> LogProbe:
    from rosbags.highlevel import AnyReader

    topics = {col.split(":", 1)[0] for col in (entry.columns or {}).values() if ":" in col}
    with AnyReader([path]) as reader:
        counts = [c.msgcount for c in reader.connections if not topics or c.topic in topics]
        duration = (reader.end_time - reader.start_time) / 1e9
    messages = sum(counts)
    rows = max(counts, default=0)
    return LogProbe(rows, messages, duration, BAG_MESSAGE_BYTES * messages)


_PROBES: dict[tuple, LogProbe | None] = {}


def probe_log(entry: Any, base_dir: Path | None) -> LogProbe | None:
    """The size of a log entry's file without parsing its samples; None when the file cannot
    be probed (the run's own reading then names the problem). Kept per file version, so the
    check before a run and the report after it probe once."""
    path = entry.path(base_dir)
    try:
        st = path.stat()
    except OSError:
        return None
    key = (
        str(path),
        st.st_size,
        st.st_mtime_ns,
        entry.format,
        entry.variable,
        tuple(sorted((entry.columns or {}).items())),
        tuple(sorted((entry.units or {}).items())),
    )
    if key not in _PROBES:
        _PROBES[key] = _probe(entry, path)
    return _PROBES[key]


def _probe(entry: Any, path: Path) -> LogProbe | None:
    from ..logs.reader import detect_format

    try:
        fmt = entry.format or detect_format(path, str(path))
        fmt = {"bag": "rosbag", "ros": "rosbag", "matlab": "mat", "mat73": "mat"}.get(fmt, fmt)
        if fmt == "csv" and path.is_file():
            return _csv_probe(path, entry)
        if fmt == "mat" and path.is_file():
            return _mat_probe(path, entry)
        if fmt.startswith("rosbag"):
            return _bag_probe(path, entry)
    except (OSError, ValueError, KeyError, IndexError, StopIteration, ImportError, InputError):
        return None
    except Exception:  # noqa: BLE001 - a library's own error on a damaged file: the read names it
        return None
    return None


def grid_step(entry: Any, probe: LogProbe) -> float:
    """The step of the grid the log is resampled onto: the entry's ``dt``, else the log's
    mean interval, within the reader's limits."""
    from ..logs.condition import MAX_DT_S, MIN_DT_S

    step = entry.dt if entry.dt is not None else probe.interval_s
    if not math.isfinite(step) or step <= 0:
        return MIN_DT_S
    return min(max(step, MIN_DT_S), MAX_DT_S)


def grid_samples(entry: Any, probe: LogProbe) -> int:
    """Samples of the grid the log is resampled onto: the window's duration over
    :func:`grid_step`."""
    start = entry.start_s or 0.0
    end = probe.duration_s if entry.end_s is None else min(entry.end_s, probe.duration_s)
    return int(max(end - start, 0.0) / grid_step(entry, probe)) + 1


__all__ = ["LogProbe", "grid_samples", "grid_step", "probe_log"]
