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
from typing import Any

from ..errors import InputError
from ..storage.memory import MemoryEstimate, available_bytes
from .logprobe import (
    BAG_MESSAGE_BYTES,
    CSV_ARROW_VALUE_BYTES,
    CSV_VALUE_BYTES,
    MAT73_READS_EVERY_DATASET,
    MAT73_VALUE_BYTES,
    MAT_VALUE_BYTES,
    LogProbe,
    grid_samples,
    grid_step,
    probe_log,
)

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


@dataclass(frozen=True)
class SessionFootprint(MemoryEstimate):
    """The estimate with the samples of each kind it counts (for the refusal's message)."""

    log_samples: int = 0
    refined_samples: int = 0
    parts: dict[str, float] = field(default_factory=dict)  # bytes by stage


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
    from ..ident.refine.options import CHANNELS, RefineOptions, block_samples

    block = block_samples(RefineOptions().block_s, dt)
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
    library = 0.0  # a log reader's library, loaded once (pyarrow)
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
            library = max(library, probe.library_bytes)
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
        library
        + SIM_TRAINING_BYTES * sim_train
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
    "BAG_MESSAGE_BYTES",
    "CSV_ARROW_VALUE_BYTES",
    "CSV_VALUE_BYTES",
    "MAT73_READS_EVERY_DATASET",
    "MAT73_VALUE_BYTES",
    "MAT_VALUE_BYTES",
    "LogProbe",
    "SessionFootprint",
    "check_session_memory",
    "estimate_session",
    "grid_samples",
    "grid_step",
    "log_sizes",
    "probe_log",
]
