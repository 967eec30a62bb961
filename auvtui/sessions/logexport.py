"""Canonical CSV logs: write a Record as a log file, and export a session's simulated runs.

The canonical CSV (what ``format: csv`` reads with no ``columns:``): a header row
``t,u,v,w,p,q,r,phi,theta,psi,dr,ds,db`` (SI, radians), then the optional
``x,y,z`` and ``v_dot,w_dot,p_dot,q_dot,r_dot`` when the record has them, one row
per sample. ``# `` lines before the header say what the file is.

:func:`export_session_logs` (``auvtui --export-logs SESSION --out DIR``) simulates every
maneuver of a session exactly as a run of the session would (the reference vehicle, the
session's measurement model and seeds), writes each as a canonical CSV, and writes a
``session.yaml`` whose training and validation entries are those files as ``log``
entries (its measurement is ``none``: the noise is in the logs). Identifying from that
session equals identifying from the simulated runs.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..progress import ProgressCallback
from ..storage.fileio import atomic_write_text, slug

if TYPE_CHECKING:  # pragma: no cover
    from .session import Session

#: the canonical columns every log has, then the optional ones, in file order
BASE_COLUMNS = ("t", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "dr", "ds", "db")
OPTIONAL_COLUMNS = ("x", "y", "z", "v_dot", "w_dot", "p_dot", "q_dot", "r_dot")


def log_columns(record: Any) -> dict[str, np.ndarray]:
    """The canonical channels of a Record (or a SimResult) that hold data: the base
    channels always (a deflection not logged is 0), the optional ones when finite."""
    out: dict[str, np.ndarray] = {}
    for name in BASE_COLUMNS:
        col = np.asarray(record[name], dtype=float)
        if name in ("dr", "ds", "db") and np.all(np.isnan(col)):
            col = np.zeros_like(col)
        out[name] = col
    present = getattr(record, "present", None)
    for name in OPTIONAL_COLUMNS:
        try:
            col = np.asarray(record[name], dtype=float)
        except KeyError:
            continue
        if (present is None or name in present) and np.all(np.isfinite(col)):
            out[name] = col
    return out


def log_csv_text(
    record: Any, digits: int = 17, header: str | None = None, decimals: Mapping[str, int] | None = None
) -> str:
    """The canonical CSV of ``record``: ``digits`` significant digits (17 = exact), or for
    the channels in ``decimals`` that many digits after the point (compact logs)."""
    cols = log_columns(record)
    names = list(cols)
    data = np.column_stack([cols[n] for n in names])
    decimals = decimals or {}
    fmts = [f"%.{int(decimals[n])}f" if n in decimals else f"%.{int(digits)}g" for n in names]
    lines = [f"# {line}" for line in (header or "").splitlines()]
    lines.append(",".join(names))
    body = "\n".join(",".join(f % x for f, x in zip(fmts, row)) for row in data)
    return "\n".join(lines) + "\n" + body + "\n"


def write_log_csv(
    path: str | os.PathLike,
    record: Any,
    digits: int = 17,
    header: str | None = None,
    decimals: Mapping[str, int] | None = None,
) -> None:
    """Write ``record`` as a canonical CSV log (atomically)."""
    atomic_write_text(Path(path), log_csv_text(record, digits, header, decimals))


@dataclass
class Export:
    """What :func:`export_session_logs` wrote."""

    session_file: Path
    logs: list[Path]


def export_files(
    session: Session,
    out: str | os.PathLike,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
) -> dict[str, str]:
    """What :func:`export_session_logs` writes, as relative name -> text: every simulated
    maneuver of ``session`` (training and validation) with its measurement noise as a
    canonical CSV under ``training/`` and ``validation/``, and ``session.yaml`` reading them
    back as ``log`` entries (log entries already in the session are kept, their paths
    rebased for ``out``). Training run k gets the noise stream a run of the session gives it
    (:func:`auvtui.sim.measurement.noise_streams`, training branch); validation run k the
    k-th stream of the validation branch."""
    from ..data.record import Record
    from ..sim.measurement import STREAM_TRAINING, STREAM_VALIDATION, MeasurementModel, measure, noise_streams
    from ..sim.simulate import simulate_many
    from .files import load_session_vehicle, session_text
    from .logentry import LogDefaults, LogEntry, is_log

    out = Path(os.path.abspath(Path(out).expanduser()))
    vehicle = session.check_maneuvers(load_session_vehicle(session))
    model = session.measurement
    entries: dict[str, list] = {"training": [], "validation": []}
    files: dict[str, str] = {}
    for group in ("training", "validation"):
        items = getattr(session, group)
        sims = [m for m in items if not is_log(m)]
        branch = STREAM_TRAINING if group == "training" else STREAM_VALIDATION
        streams = iter(noise_streams(session.seed, branch, len(sims)))
        runs = iter(
            simulate_many(
                [(vehicle, m, session.speed) for m in sims], dt=session.dt, progress=progress, cancel=cancel
            )
            if sims
            else []
        )
        for k, m in enumerate(items):
            if is_log(m):
                # the session's log defaults folded in, paths absolute (made relative to out below)
                entries[group].append(m.standalone(session.base_dir))
                continue
            run = next(runs)
            stream = next(streams)
            if model.active:
                run = measure(run, model, seed=stream)
            rec = Record.from_sim(run)
            name = f"{group}/{k + 1:02d}-{slug(m.label())}.csv"
            header = (
                f"auvtui canonical log: {m.label()} of {vehicle.name} at {session.speed:.6g} m/s, "
                f"measurement {model.describe() if model.active else 'none'}; "
                "SI units, angles in rad"
            )
            files[name] = log_csv_text(rec, header=header)
            entries[group].append(LogEntry(file=name, format="csv", dt=float(rec.dt), name=m.label()))
    ident = session.identification
    if not model.is_noisy:
        # noise-free runs: 'auto' resolved to central differences and no despiking for the
        # simulated runs; a log is measured data, for which 'auto' would smooth: pin the choice
        # so that the logs identify exactly as the runs did
        if ident.derivatives == "auto":
            ident = ident.replace(derivatives="central")
        if ident.despike == "auto":
            ident = ident.replace(despike="off")
    exported = session.replace(
        name=f"{session.name}-logs",
        identification=ident,
        description=(
            f"The maneuvers of session {session.name!r} as canonical CSV logs written by "
            f"auvtui --export-logs (measurement "
            f"{model.describe() if model.active else 'none'}, in the logs)."
        ),
        training=tuple(entries["training"]),
        validation=tuple(entries["validation"]),
        measurement=MeasurementModel(),
        noise={},
        logs=LogDefaults(),
        base_dir=out,
    )
    _, files["session.yaml"] = session_text(exported, out / "session.yaml")
    return files


def export_session_logs(
    session: Session,
    out: str | os.PathLike,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
    force: bool = False,
) -> Export:
    """Write :func:`export_files` into the folder ``out`` (new or empty, or ``force``),
    all or nothing (:class:`auvtui.storage.outdir.OutputFolder`)."""
    from ..storage.outdir import OutputFolder

    folder = OutputFolder(out, force)
    try:
        folder.prepare()
        files = export_files(session, folder.out, progress, cancel)
        written = folder.write(files, lambda path, text: atomic_write_text(path, text))
    finally:
        folder.release()
    logs = [p for p in written if p.suffix == ".csv"]
    return Export(folder.out / "session.yaml", logs)
