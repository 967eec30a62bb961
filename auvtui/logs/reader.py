"""``read_log``: one call from a file to uniform-grid Records and a summary."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .channels import CANONICAL, parse_noise, parse_scale, parse_units
from .condition import DEFAULT_MAX_GAP, MIN_DURATION_S, LogData, condition
from .frames import DEFAULT_FRAME, FRAMES, frame_name
from .raw import RawLog
from .vehicleref import vehicle_of

ROS_EXTRA = "auvtui[ros]"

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
    noise: Mapping[str, float] | None = None,
    frame: str | None = None,
    msg_types: Sequence[str | os.PathLike[str]] | None = None,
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
    noise     channel -> the sensor's 1-sigma noise in the channel's unit (``{v: 0.01}``): used
              instead of the estimate (fit weights, despiking, the report).
    frame     ``ned-frd`` (default) or ``enu-flu`` (ROS REP 103/105): the frame the file's
              positions, velocities, rates and attitude are in; converted to NED/FRD.
              ``columns``, ``units``, ``scale`` and ``noise`` name the file's own axes.
    msg_types bags: ``.msg`` files (or folders of them) of custom message types.
    start_s, end_s   window in seconds after the log's first sample.
    dt        grid step (s); default the finest own interval of the channels the model uses.
    label     Record label (default: the file name); segments get " [segment k/m]".
    vehicle   the vehicle the log is of (a :class:`auvtui.model.vehicle.Vehicle`, a bundled name
              such as ``"remus100"``, or a vehicle file): its name and L go into the Records,
              and a deflection channel is required only for a surface it has.
    max_gap   an interval longer than this many median intervals splits the log.
    variable  .mat only: the matrix variable whose columns hold the channels.

    Raises :class:`auvtui.errors.InputError` (one line) for every kind of bad input.
    """
    p = Path(path)
    source = str(path)
    opts = read_options(p, source, format, columns, units, scale, noise, frame, msg_types, variable)
    for name, value in (("max_gap", max_gap), ("min_duration", min_duration)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise InputError(
                f"must be a positive number, got {value!r}", source=source, field=name, allowed="> 0"
            )
    vehicle = vehicle_of(vehicle)
    raw = _read_raw(p, source, opts)
    with np.errstate(all="ignore"):  # every value is checked finite and bounded before use
        return condition(
            raw,
            units=opts.units,
            scale=opts.scale,
            noise=opts.noise,
            frame=opts.frame,
            start_s=start_s,
            end_s=end_s,
            dt=dt,
            label=label if label is not None else p.name,
            vehicle=vehicle,
            max_gap=float(max_gap),
            min_duration=float(min_duration),
        )


@dataclass(frozen=True)
class ReadOptions:
    """The checked reading options of one log."""

    format: str
    columns: dict[str, str]
    units: dict[str, tuple[str, float]]
    scale: dict[str, float]
    noise: dict[str, float]
    frame: str
    msg_types: tuple[str, ...]
    variable: str | None


def read_options(
    p: Path,
    source: str,
    format: str | None,
    columns: Mapping[str, str] | None,
    units: Mapping[str, str] | None,
    scale: Mapping[str, float] | None,
    noise: Mapping[str, float] | None,
    frame: str | None,
    msg_types: Sequence[str | os.PathLike[str]] | None,
    variable: str | None,
) -> ReadOptions:
    """Every reading option checked (the file's existence and format, the channels of
    ``columns``, units, scale and noise, the frame and the msg_types paths)."""
    if not p.exists() and not p.is_symlink():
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
    name = DEFAULT_FRAME if frame is None else frame_name(frame)
    if name is None:
        raise InputError(
            f"unknown frame {frame!r}",
            source=source,
            field="frame",
            allowed=", ".join(FRAMES) + " (ROS REP 103/105 logs: enu-flu)",
        )
    types: tuple[str, ...] = ()
    if msg_types is not None:
        items = [msg_types] if isinstance(msg_types, (str, os.PathLike)) else list(msg_types)
        if not all(isinstance(m, (str, os.PathLike)) for m in items):
            raise InputError(
                "msg_types must be paths", source=source, field="msg_types", allowed=".msg files or folders"
            )
        if items and fmt != "rosbag":
            raise InputError(
                f"msg_types define ROS message types, not of a {fmt} log",
                source=source,
                field="msg_types",
                allowed="msg_types only with ROS bags",
            )
        types = tuple(os.fspath(m) for m in items)
    return ReadOptions(
        fmt,
        _check_columns(columns, source, fmt),
        parse_units(units, source),
        parse_scale(scale, source),
        parse_noise(noise, source),
        name,
        types,
        variable,
    )


def _read_raw(p: Path, source: str, opts: ReadOptions) -> RawLog:
    if opts.format == "csv":
        from .csvlog import read_csv_log

        return read_csv_log(p, source, opts.columns)
    if opts.format == "mat":
        from .matlog import read_mat_log

        return read_mat_log(p, source, opts.columns, opts.variable)
    from .baglog import read_bag_log

    return read_bag_log(p, source, opts.columns, msg_type_defs(opts, source))


def msg_type_defs(opts: ReadOptions, source: str) -> dict[str, Any] | None:
    """The parsed ``msg_types`` definitions of ``opts`` (None when there are none)."""
    if not opts.msg_types:
        return None
    try:
        from .msgtypes import load_msg_types

        return load_msg_types(opts.msg_types, source)
    except ImportError:
        raise InputError(
            f"ROS bags need the rosbags package: pip install '{ROS_EXTRA}'",
            source=source,
            allowed="a CSV or .mat log, or install the extra",
        ) from None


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
