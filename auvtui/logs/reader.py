"""``read_log``: one call from a file to uniform-grid Records and a summary."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import InputError
from .channels import CANONICAL, parse_scale, parse_units
from .condition import DEFAULT_MAX_GAP, MIN_DURATION_S, LogData, condition
from .raw import RawLog

FORMATS = ("csv", "mat", "rosbag")
_EXTENSIONS = {
    ".csv": "csv",
    ".txt": "csv",
    ".tsv": "csv",
    ".dat": "csv",
    ".mat": "mat",
    ".bag": "rosbag",
    ".db3": "rosbag",
    ".mcap": "rosbag",
}


def detect_format(path: Path, source: str) -> str:
    """The format from the extension (a folder with ``metadata.yaml`` is a ROS 2 bag)."""
    if path.is_dir():
        if (path / "metadata.yaml").exists():
            return "rosbag"
        raise InputError(
            "a folder, not a log file (a ROS 2 bag folder holds metadata.yaml)",
            source=source,
            allowed="a .csv, .mat or .bag file, or a ROS 2 bag folder",
        )
    fmt = _EXTENSIONS.get(path.suffix.lower())
    if fmt is None:
        raise InputError(
            f"cannot tell the log format from the extension '{path.suffix}'",
            source=source,
            field="format",
            allowed=f"format: one of {', '.join(FORMATS)}, or a file ending in {', '.join(_EXTENSIONS)}",
        )
    return fmt


def read_log(
    path: str | os.PathLike[str],
    *,
    format: str | None = None,
    columns: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
    scale: Mapping[str, float] | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    dt: float | None = None,
    label: str | None = None,
    vehicle: Any = None,
    max_gap: float = DEFAULT_MAX_GAP,
    min_duration: float = MIN_DURATION_S,
    variable: str | None = None,
) -> LogData:
    """Read a trial log and return its uniform-grid segments as Records, plus a summary.

    path      CSV file, MATLAB .mat (v5 or v7.3), ROS 1 .bag file or ROS 2 bag folder.
    format    ``csv``, ``mat`` or ``rosbag``; default from the extension.
    columns   canonical channel -> the file's column / variable name, or ``topic:field.path``
              for bags (``{r: "/imu/data:angular_velocity.z"}``).
    units     channel -> unit the file holds it in (``{r: deg/s, psi: deg, t: ms}``); SI otherwise.
    scale     channel -> factor applied after unit conversion (``{dr: -1}``).
    start_s, end_s   window in seconds after the log's first sample.
    dt        grid step (s); default the finest median sample interval of the channels.
    label     Record label (default: the file name); segments get " [segment k/m]".
    vehicle   the :class:`auvtui.model.vehicle.Vehicle` the log is of: its name and L go into the
              Records, and a deflection channel is required only for a surface it has.
    max_gap   an interval longer than this many median intervals splits the log.
    variable  .mat only: the matrix variable whose columns hold the channels.

    Raises :class:`auvtui.errors.InputError` (one line) for every kind of bad input.
    """
    p = Path(path)
    source = str(path)
    if not p.exists():
        raise InputError("no such file", source=source, allowed="the path of an existing log file")
    fmt = detect_format(p, source) if format is None else _check_format(format, source)
    if fmt != "rosbag" and p.is_dir():
        raise InputError(
            f"a folder, not a {fmt} file",
            source=source,
            allowed="a .csv or .mat file, or a ROS 2 bag folder (metadata.yaml)",
        )
    if variable is not None and fmt != "mat":
        raise InputError(
            f"variable names a matrix of a .mat file, not of a {fmt} log",
            source=source,
            field="variable",
            allowed="variable only with format: mat",
        )
    unit_table = parse_units(units, source)
    scale_table = parse_scale(scale, source)
    cols = _check_columns(columns, source, fmt)
    for name, value in (("max_gap", max_gap), ("min_duration", min_duration)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise InputError(
                f"must be a positive number, got {value!r}", source=source, field=name, allowed="> 0"
            )
    raw = _read_raw(p, source, fmt, cols, variable)
    return condition(
        raw,
        units=unit_table,
        scale=scale_table,
        start_s=start_s,
        end_s=end_s,
        dt=dt,
        label=label if label is not None else p.name,
        vehicle=vehicle,
        max_gap=float(max_gap),
        min_duration=float(min_duration),
    )


def _read_raw(p: Path, source: str, fmt: str, cols: dict[str, str], variable: str | None) -> RawLog:
    if fmt == "csv":
        from .csvlog import read_csv_log

        return read_csv_log(p, source, cols)
    if fmt == "mat":
        from .matlog import read_mat_log

        return read_mat_log(p, source, cols, variable)
    from .baglog import read_bag_log

    return read_bag_log(p, source, cols)


def _check_format(fmt: Any, source: str) -> str:
    name = fmt.strip().lower() if isinstance(fmt, str) else fmt
    aliases = {
        "bag": "rosbag",
        "ros": "rosbag",
        "rosbag1": "rosbag",
        "rosbag2": "rosbag",
        "matlab": "mat",
        "mat73": "mat",
    }
    name = aliases.get(name, name)
    if name not in FORMATS:
        raise InputError(
            f"unknown log format {fmt!r}", source=source, field="format", allowed=", ".join(FORMATS)
        )
    return name


def _check_columns(columns: Mapping[str, str] | None, source: str, fmt: str) -> dict[str, str]:
    if columns is None:
        return {}
    if not isinstance(columns, Mapping):
        raise InputError(
            "columns must be a mapping of channel to column name",
            source=source,
            field="columns",
            allowed="e.g. {r: yaw_rate, psi: heading}",
        )
    out: dict[str, str] = {}
    for ch, col in columns.items():
        if ch not in CANONICAL:
            raise InputError(
                f"unknown channel '{ch}' in columns",
                source=source,
                field="columns",
                allowed=", ".join(CANONICAL),
            )
        if not isinstance(col, str) or not col.strip():
            raise InputError(
                f"column name must be text, got {col!r}",
                source=source,
                field=f"columns.{ch}",
                allowed="topic:field.path" if fmt == "rosbag" else "a column name",
            )
        out[ch] = col.strip()
    return out
