"""A session's peak memory, estimated from its data before anything is read whole.

What a run holds is counted where it is made, in samples of the grid each stage works on:

* a simulated maneuver: ``duration_s / dt`` steps of the session's ``dt``;
* a log entry: the file's own rows and columns as the reader holds them while parsing
  (:func:`probe_log` reads the header, counts the lines, or asks scipy / h5py / rosbags for
  the shapes: no sample is parsed), and its grid samples: the window's duration over the
  entry's ``dt`` (or the log's own median interval), which is what a ``dt: 0.001`` override
  of a 5 Hz log multiplies by 200;
* the stages on those samples: the equation-error identification, the output-error
  refinement (its windows, residual rows and Jacobian), the ``--monte-carlo`` refits,
  validation (both models), the sensitivity analysis and ``--export-logs`` (the CSV text).

The peak is the base (interpreter and compiled kernels) plus what stays held to the end
(records, runs) plus the largest of the stages' own transient needs, bytes per sample
measured on this code by ``benchmarks/bench_memory.py`` (ru_maxrss of child processes).
:func:`check_session_memory` refuses a session that cannot fit, in one line, before the
run reads or simulates anything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..storage.memory import MemoryEstimate, available_bytes

# ---- bytes per sample, measured (benchmarks/bench_memory.py) -----------------------------
#: the interpreter, numpy, scipy, numba and the compiled kernels of a ``--batch`` run
BASE_BYTES = 172e6
#: a simulated training run held to the end: the run, its measured copy and its Record
SIM_TRAINING_BYTES = 250.0
#: a simulated validation maneuver: both models' runs and the comparison, kept
SIM_VALIDATION_BYTES = 400.0
#: a log's grid sample held to the end: its Record (t, u, 11 states, 3 deflections)
LOG_RECORD_BYTES = 170.0
#: a validation log's sample: both models replayed on it and the comparison, kept
LOG_VALIDATION_BYTES = 400.0
#: a training sample in the equation-error fit (channels, derivatives, regressors, the
#: pooled columns of one equation and the SVR's copies): transient
IDENTIFY_BYTES = 800.0
#: the output-error refinement: its own start (scipy.optimize, the replay kernels), then per
#: fine-grid sample (measured outputs, flights, smoothed copies) and per residual row (one
#: per block of ``block_s`` and channel: the Jacobian rows, their projections, the
#: solver's copies and the coarse-grid flights of every coefficient set)
REFINE_BASE_BYTES = 35e6
REFINE_SAMPLE_BYTES = 680.0
REFINE_ROW_BYTES = 2470.0
#: --monte-carlo: a noisy copy of the records and a refit's own problem, per sample
MONTE_CARLO_BYTES = 1500.0
#: the sensitivity analysis, per step of each run it holds: the unchanged model and three
#: changed ones (zero, +change, -change) per non-zero coefficient, on every simulated maneuver
SENSITIVITY_RUN_BYTES = 365.0
#: --export-logs: per simulated step, the run, its Record and its CSV text (17 digits)
EXPORT_BYTES = 950.0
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


@dataclass(frozen=True)
class SessionFootprint(MemoryEstimate):
    """The estimate with the samples of each kind it counts (for the refusal's message)."""

    log_samples: int = 0
    refined_samples: int = 0
    parts: dict[str, float] = field(default_factory=dict)  # bytes by stage


# ---- probing a log ---------------------------------------------------------------------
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


# ---- the estimate -----------------------------------------------------------------------
def _sim_steps(maneuvers: Any, dt: float) -> int:
    total = 0
    for m in maneuvers:
        duration = getattr(m, "duration_s", math.nan)
        if isinstance(duration, (int, float)) and math.isfinite(duration) and dt > 0:
            total += int(duration / dt) + 1
    return total


def refine_rows(samples: int, dt: float) -> int:
    """Residual rows of the output-error fit on ``samples`` of step ``dt``: one per block of
    about ``block_s`` and compared channel."""
    from ..ident.refine.options import CHANNELS, RefineOptions

    block = max(1, round(RefineOptions().block_s / dt)) if dt > 0 else 1
    return math.ceil(samples / block) * len(CHANNELS)


def sensitivity_runs(session: Any) -> int:
    """Runs per maneuver of the sensitivity analysis: the vehicle and three changed copies per
    selected coefficient it holds non-zero (every selected one when the vehicle cannot be read)."""
    names = tuple(session.identification.selected_terms)
    try:
        from .files import load_session_vehicle

        vehicle = load_session_vehicle(session)
        active = sum(1 for n in names if vehicle.coefficients.get(n, 0.0) != 0.0)
    except InputError:
        active = len(names)
    return 1 + 3 * active


def estimate_session(
    session: Any,
    *,
    with_sensitivity: bool = False,
    monte_carlo: int = 0,
    export: bool = False,
) -> SessionFootprint:
    """The estimated peak memory (bytes) of ``auvtui --batch`` on ``session`` (``export``:
    of ``--export-logs``), from the sizes of its runs and logs."""
    from .logentry import is_log

    dt = float(session.dt)
    sim_train = _sim_steps([m for m in session.training if not is_log(m)], dt)
    sim_val = _sim_steps([m for m in session.validation if not is_log(m)], dt)
    if export:
        parts = {"export": EXPORT_BYTES * (sim_train + sim_val)}
        return SessionFootprint(BASE_BYTES + sum(parts.values()), sim_train, sim_val, parts=parts)
    reads: list[float] = []
    log_train = log_val = 0
    rows = refine_rows(sim_train, dt)
    for group in ("training", "validation"):
        for entry in getattr(session, group):
            if not is_log(entry):
                continue
            probe = probe_log(entry, session.base_dir)
            if probe is None:
                continue
            n = grid_samples(entry, probe)
            # reading holds the parse and the new grid's conditioning copies at once
            reads.append(probe.read_bytes + 2 * LOG_RECORD_BYTES * n)
            if group == "training":
                log_train += n
                rows += refine_rows(n, grid_step(entry, probe))
            else:
                log_val += n
    train = sim_train + log_train
    refining = bool(session.refines_training)
    refined = train if refining else 0
    kept = (
        SIM_TRAINING_BYTES * sim_train
        + SIM_VALIDATION_BYTES * sim_val
        + LOG_RECORD_BYTES * (log_train + log_val)
        + LOG_VALIDATION_BYTES * log_val
    )
    refine = REFINE_BASE_BYTES + REFINE_SAMPLE_BYTES * refined + REFINE_ROW_BYTES * rows if refining else 0.0
    if refining and monte_carlo:
        refine += MONTE_CARLO_BYTES * refined
    stages = {
        "read": max(reads, default=0.0),
        "identify": IDENTIFY_BYTES * train,
        "refine": refine,
        "sensitivity": SENSITIVITY_RUN_BYTES * sensitivity_runs(session) * (sim_train + sim_val)
        if with_sensitivity
        else 0.0,
    }
    total = BASE_BYTES + kept + max(stages.values())
    return SessionFootprint(
        total,
        train,
        sim_val + log_val,
        log_samples=log_train + log_val,
        refined_samples=refined,
        parts={"kept": kept, **stages},
    )


def check_session_memory(
    session: Any,
    *,
    with_sensitivity: bool = False,
    monte_carlo: int = 0,
    export: bool = False,
    free: float | None = None,
) -> SessionFootprint:
    """Refuse (InputError, one line) a session whose estimated peak does not fit in the
    memory available (:func:`auvtui.storage.memory.available_bytes`)."""
    est = estimate_session(session, with_sensitivity=with_sensitivity, monte_carlo=monte_carlo, export=export)
    free = available_bytes() if free is None else free
    if free is None or est.bytes <= free:
        return est
    biggest = max(est.parts, key=lambda k: est.parts[k])
    what = {
        "read": "reading its largest log",
        "refine": "the output-error refinement",
        "identify": "the identification",
        "kept": "its runs and records",
        "sensitivity": "the sensitivity analysis",
        "export": "the CSV text of the exported logs",
    }[biggest]
    samples = f"{est.training_steps} training and {est.validation_steps} validation samples"
    source = getattr(session, "source", None)
    raise InputError(
        f"this {'export' if export else 'session'} needs about {est.bytes / 1e9:.2g} GB at its peak "
        f"({samples}; most for {what}); {free / 1e9:.2g} GB are available",
        field="training",
        source=str(source) if source is not None else None,
        allowed="shorter runs or log windows (start_s / end_s), a coarser dt, fewer maneuvers"
        + ("" if export else " or identification.refine: none"),
    )


def log_sizes(session: Any) -> list[tuple[str, LogProbe | None]]:
    """Each log entry's label and probe (what the TUI can show before a run)."""
    from .logentry import is_log

    return [(m.label(), probe_log(m, session.base_dir)) for m in session.maneuvers if is_log(m)]


__all__ = [
    "LogProbe",
    "SessionFootprint",
    "check_session_memory",
    "estimate_session",
    "grid_samples",
    "grid_step",
    "log_sizes",
    "probe_log",
]
