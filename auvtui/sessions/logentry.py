"""The ``log`` entry of a session: a measured trial log used where a maneuver would be.

In a session's ``training:`` or ``validation:`` list::

    - type: log
      file: trial-03.csv          # relative to the session file's folder (absolute allowed)
      format: csv                 # optional: from the extension
      columns: {r: yaw_rate}      # optional: canonical channel -> the file's column name
      units: {psi: deg, r: deg/s} # optional: the unit each channel is logged in (SI otherwise)
      scale: {dr: -1}             # optional: factor after unit conversion
      start_s: 10                 # optional window, seconds after the log's first sample
      end_s: 190
      dt: 0.1                     # optional grid step; default the rate of the channels
      variable: data              # .mat only: the matrix holding the channels
      frame: enu-flu              # optional: ned-frd (default) or enu-flu (ROS REP 103/105)
      noise: {v: 0.01, r: 0.1}    # optional: sensor noise (1 sigma) in the file's units
      msg_types: [auv_msgs]       # bags: .msg files or folders of custom message types
      label: zigzag 20/20 run 3   # optional: default the file name

A session's ``logs:`` mapping gives defaults for every log entry (``format``, ``columns``,
``units``, ``scale``, ``noise``, ``frame``, ``msg_types``): an entry's own keys win, channel
by channel; its ``msg_types`` come on top of the session's. Paths are relative to the session
file's folder.

A simulated maneuver is flown by the simulator from a command program; a log entry is
read by :func:`auvtui.logs.read_log` into one :class:`~auvtui.data.record.Record` per gap-free
segment. Both become Records before identification and validation see them. A log
entry's ``dt`` is its own: the session's ``dt`` is the step of the simulated maneuvers
(upsampling a 10 Hz log onto a 50 Hz grid only interpolates it).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from .. import checks
from ..data.compat import DEFAULT_MODE as DEFAULT_COMPATIBILITY
from ..data.compat import MODES as COMPATIBILITY_MODES
from ..errors import InputError
from ..fields import Field, check_all, names, table

if TYPE_CHECKING:  # pragma: no cover
    from ..logs import LogData, LogScan


def _check_file(value: Any, where: str, done: Mapping[str, Any]) -> str:
    file = os.fspath(value) if isinstance(value, os.PathLike) else value
    if not isinstance(file, str) or not file.strip():
        raise InputError(
            f"expected a file name, got {checks.describe(file)}",
            field=where,
            allowed="the path of a log file, relative to the session file",
        )
    return file


def _check_text(value: Any, where: str, done: Mapping[str, Any]) -> str:
    if not isinstance(value, str):
        raise InputError(f"expected text, got {checks.describe(value)}", field=where, allowed="a string")
    return value


def _channel_mapping(value: Any, where: str) -> dict[str, Any]:
    """channel: value entries (null: none)."""
    value = {} if value is None else value
    if not isinstance(value, Mapping):
        raise InputError(
            f"expected a mapping, got {checks.describe(value)}",
            field=where,
            allowed="channel: value entries, e.g. {psi: deg}",
        )
    return dict(value)


def _check_columns(value: Any, where: str, done: Mapping[str, Any]) -> dict[str, Any]:
    from ..logs.channels import CANONICAL

    columns = _channel_mapping(value, where)
    for ch in columns:
        if ch not in CANONICAL:
            raise InputError(
                f"unknown channel {str(ch)!r}", field=f"{where}.{ch}", allowed=", ".join(CANONICAL)
            )
    return columns


def _check_units(value: Any, where: str, done: Mapping[str, Any]) -> dict[str, Any]:
    from ..logs.channels import parse_units

    units = _channel_mapping(value, where)
    parse_units(units)
    return units


def _check_scale(value: Any, where: str, done: Mapping[str, Any]) -> dict[str, Any]:
    from ..logs.channels import parse_scale

    scale = _channel_mapping(value, where)
    parse_scale(scale)
    return scale


def _check_noise(value: Any, where: str, done: Mapping[str, Any]) -> dict[str, Any]:
    from ..logs.channels import parse_noise

    noise = _channel_mapping(value, where)
    parse_noise(noise)
    return noise


def _check_frame(value: Any, where: str, done: Mapping[str, Any]) -> str:
    from ..logs.frames import FRAMES, frame_name

    name = frame_name(value)
    if name is None:
        raise InputError(
            f"unknown frame {checks.shown(value)}",
            field=where,
            allowed=", ".join(FRAMES) + " (ROS REP 103/105 logs: enu-flu)",
        )
    return name


def _check_paths(value: Any, where: str, done: Mapping[str, Any]) -> tuple[str, ...]:
    if value is None:
        return ()
    if isinstance(value, (str, os.PathLike)):
        value = [value]
    if isinstance(value, Mapping) or not isinstance(value, (list, tuple)):
        raise InputError(
            f"expected a list of paths, got {checks.describe(value)}",
            field=where,
            allowed=".msg files or folders of them, relative to the session file",
        )
    out = []
    for k, item in enumerate(value):
        item = os.fspath(item) if isinstance(item, os.PathLike) else item
        if not isinstance(item, str) or not item.strip():
            raise InputError(
                f"expected a path, got {checks.describe(item)}",
                field=f"{where}[{k}]",
                allowed="a .msg file or a folder of them",
            )
        out.append(item)
    return tuple(out)


def _check_dt(value: Any, where: str, done: Mapping[str, Any]) -> float:
    from ..logs.grid import MAX_DT_S, MIN_DT_S

    return checks.number(
        value,
        where,
        lo=MIN_DT_S,
        hi=MAX_DT_S,
        allowed=f"a grid step of {MIN_DT_S:g} to {MAX_DT_S:g} s (or leave it out: "
        "the rate of the log's channels)",
    )


_WINDOW = "seconds >= 0 after the log's first sample (or leave it out)"

# fmt: off
#: The ``type: log`` entry's keys (after ``type``), in the order of :class:`LogEntry`'s
#: fields. A new key is a field of LogEntry and one line here: its check, its error and the
#: entry's key list follow. (``dt``'s range is the log grid's, :mod:`auvtui.logs.grid`.)
LOG_FIELDS: tuple[Field, ...] = (
    Field("file", check=_check_file, missing="the path of the log file, relative to the session file",
          help="the log file, relative to the session file's folder"),
    Field("format", nullable=True, check=_check_text, help="csv, mat or rosbag (default: from the file)"),
    Field("columns", check=_check_columns, help="channel: the log's column (or topic:field path)"),
    Field("units", check=_check_units, help="channel: the log's unit"),
    Field("scale", check=_check_scale, help="channel: factor (dr: -1 for an opposite sign convention)"),
    Field("noise", check=_check_noise, help="channel: sensor noise (1 sigma) in the file's units"),
    Field("frame", nullable=True, check=_check_frame, help="ned-frd (default) or enu-flu (ROS REP 103/105)"),
    Field("msg_types", check=_check_paths, help="bags: .msg files or folders of custom message types"),
    Field("start_s", "number", nullable=True, lo=0.0, allowed=_WINDOW, unit="s", help="where the data used begin"),
    Field("end_s", "number", nullable=True, lo=0.0, allowed=_WINDOW, unit="s", help="where the data used end"),
    Field("dt", "number", nullable=True, check=_check_dt, unit="s",
          help="the grid the log is resampled to (default: the rate of its channels)"),
    Field("variable", nullable=True, check=_check_text, help=".mat: the matrix variable"),
    Field("label", nullable=True, check=_check_text, attr="name", help="the entry's name in reports"),
)
# fmt: on
LOG_FIELDS_BY_NAME = table(LOG_FIELDS)
#: the keys a session's ``logs:`` mapping may give for all its log entries, and its own:
#: ``compatibility``, the data compatibility of the session's measured training data
DEFAULT_KEYS = ("format", "columns", "units", "scale", "noise", "frame", "msg_types", "compatibility")
COMPATIBILITY_FIELD = Field(
    "compatibility",
    "choice",
    choices=COMPATIBILITY_MODES,
    nullable=True,
    help=f"sensor biases, scale factors and delays from the kinematics (default: {DEFAULT_COMPATIBILITY})",
)
#: the ``logs:`` mapping's fields: those of a log entry, and compatibility
DEFAULT_FIELDS: tuple[Field, ...] = tuple(LOG_FIELDS_BY_NAME[k] for k in DEFAULT_KEYS[:-1]) + (
    COMPATIBILITY_FIELD,
)
_MAPPINGS = ("columns", "units", "scale", "noise")


def _absolute(path: str, base_dir: Path | None) -> str:
    p = Path(path).expanduser()
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    return os.path.normpath(os.path.abspath(p)) if base_dir is not None or p.is_absolute() else str(p)


def installed_file(path: str) -> bool:
    """Whether ``path`` lies inside the installed package (a bundled example's log) or the
    Python environment that runs it: a path relative to a user's file would climb into
    the installation, and break when either moves."""
    import sys

    target = os.path.realpath(path)
    roots = {os.path.realpath(Path(__file__).resolve().parents[1])}
    if sys.prefix != sys.base_prefix:  # a virtual environment
        roots.add(os.path.realpath(sys.prefix))
    return any(os.path.commonpath([target, root]) == root for root in roots)


def _rebased(path: str, base_dir: Path | None, folder: Path) -> str:
    """``path`` (relative to ``base_dir``) made relative to ``folder`` (absolute kept); a
    file of the installation (a bundled example's log) is written absolute unless ``folder``
    is in the installation too."""
    if Path(path).expanduser().is_absolute() or base_dir is None:
        return path
    target = os.path.abspath(Path(base_dir) / Path(path).expanduser())
    if installed_file(target) and not installed_file(os.path.abspath(folder)):
        return target
    try:
        return Path(os.path.relpath(target, os.path.abspath(folder))).as_posix()
    except ValueError:  # another drive (Windows): keep it absolute
        return target


@dataclass(frozen=True, kw_only=True)
class LogDefaults:
    """A session's ``logs:`` mapping: what every log entry reads with unless it says otherwise
    (:data:`DEFAULT_KEYS`). ``base_dir`` is the session's folder (the paths' base)."""

    format: str | None = None
    columns: Mapping[str, str] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)
    scale: Mapping[str, float] = field(default_factory=dict)
    noise: Mapping[str, float] = field(default_factory=dict)
    frame: str | None = None
    msg_types: tuple[str, ...] = ()
    #: :data:`auvtui.data.compat.MODES`; None: the default, :data:`~auvtui.data.compat.DEFAULT_MODE`
    compatibility: str | None = None

    def __post_init__(self) -> None:
        check_all(DEFAULT_FIELDS, self)

    @property
    def empty(self) -> bool:
        return self == LogDefaults()

    @property
    def compatibility_mode(self) -> str:
        """The data-compatibility mode in force (the default when none is given)."""
        return self.compatibility or DEFAULT_COMPATIBILITY

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key in DEFAULT_KEYS:
            value = getattr(self, key)
            if value is None or (isinstance(value, (Mapping, tuple)) and not value):
                continue
            out[key] = (
                dict(value)
                if isinstance(value, Mapping)
                else list(value)
                if isinstance(value, tuple)
                else value
            )
        return out

    @classmethod
    def from_dict(cls, data: Any) -> LogDefaults:
        """From a session's ``logs:`` mapping (None: no defaults); errors name ``logs.KEY``."""
        if data is None:
            return cls()
        try:
            if not isinstance(data, Mapping):
                raise InputError(
                    f"expected a mapping, got {checks.describe(data)}",
                    allowed="defaults for every log entry: " + ", ".join(DEFAULT_KEYS),
                )
            checks.check_keys(data, DEFAULT_KEYS, None)
            return cls(**{str(k): v for k, v in data.items()})
        except InputError as exc:
            raise exc.with_context(field_prefix="logs") from None

    def rebased(self, base_dir: Path | None, folder: Path) -> LogDefaults:
        """The defaults as written in a session file in ``folder``."""
        return replace(self, msg_types=tuple(_rebased(m, base_dir, folder) for m in self.msg_types))


@dataclass(frozen=True, kw_only=True, eq=False)
class LogEntry:
    """A measured log in a session (the ``type: log`` entry). ``name`` is the label
    (``label:`` in the file); :meth:`label` answers like a maneuver's.

    ``resolved`` is the absolute file a session resolved ``file`` to, and ``defaults`` the
    session's ``logs:`` defaults with the session's folder (both set by the session): entries
    are equal when they read the same file the same way, so a session saved elsewhere (its
    log paths rewritten) still equals the original."""

    type: ClassVar[str] = "log"
    is_log: ClassVar[bool] = True
    file: str
    format: str | None = None
    columns: Mapping[str, str] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)
    scale: Mapping[str, float] = field(default_factory=dict)
    noise: Mapping[str, float] = field(default_factory=dict)
    frame: str | None = None
    msg_types: tuple[str, ...] = ()
    start_s: float | None = None
    end_s: float | None = None
    dt: float | None = None
    variable: str | None = None
    name: str | None = None
    resolved: str | None = field(default=None, repr=False)
    defaults: LogDefaults = field(default_factory=LogDefaults, repr=False)
    base_dir: Path | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_all(LOG_FIELDS, self)
        if not isinstance(self.defaults, LogDefaults):
            object.__setattr__(self, "defaults", LogDefaults.from_dict(self.defaults))
        if self.start_s is not None and self.end_s is not None and self.end_s <= self.start_s:
            raise InputError(
                f"end_s {self.end_s:g} is not after start_s {self.start_s:g}",
                field="end_s",
                allowed="end_s > start_s",
            )

    # ---- what the entry reads with: its own keys over the session's defaults --------------
    def effective(self) -> dict[str, Any]:
        """format, columns, units, scale, noise, frame and msg_types (absolute paths) as the
        log is read: the entry's own over the session's ``logs:`` defaults, channel by channel."""
        d = self.defaults
        out: dict[str, Any] = {"format": self.format or d.format, "frame": self.frame or d.frame}
        for key in _MAPPINGS:
            out[key] = {**getattr(d, key), **getattr(self, key)}
        base = self.base_dir
        out["msg_types"] = tuple(_absolute(m, base) for m in d.msg_types + self.msg_types)
        return out

    def _identity(self) -> tuple:
        eff = self.effective()
        return (
            self.resolved or self.file,
            eff["format"],
            *(tuple(sorted(eff[k].items())) for k in _MAPPINGS),
            eff["frame"],
            eff["msg_types"],
            self.start_s,
            self.end_s,
            self.dt,
            self.variable,
            self.name,
        )

    def __eq__(self, other: object) -> bool:
        return isinstance(other, LogEntry) and self._identity() == other._identity()

    def __hash__(self) -> int:
        return hash(self._identity())

    def resolved_in(self, base_dir: Path | None, defaults: LogDefaults | None = None) -> LogEntry:
        """This entry with ``resolved``, the session's ``defaults`` and folder set for a session
        in ``base_dir``."""
        key = (
            os.path.normpath(os.path.abspath(self.path(base_dir)))
            if base_dir is not None or Path(self.file).expanduser().is_absolute()
            else None
        )
        return replace(
            self,
            resolved=key,
            defaults=defaults if defaults is not None else self.defaults,
            base_dir=Path(base_dir) if base_dir is not None else None,
        )

    def rebased(self, base_dir: Path | None, folder: Path) -> LogEntry:
        """The entry as written in a session file in ``folder`` (relative paths rebased)."""
        return replace(
            self,
            file=_rebased(self.file, base_dir, folder),
            msg_types=tuple(_rebased(m, base_dir, folder) for m in self.msg_types),
        )

    def standalone(self, base_dir: Path | None) -> LogEntry:
        """The entry with the session's defaults folded in and every path absolute: it reads
        the same in any session."""
        eff = self.effective()
        return replace(
            self,
            file=str(self.path(base_dir).absolute()),
            format=eff["format"],
            columns=eff["columns"],
            units=eff["units"],
            scale=eff["scale"],
            noise=eff["noise"],
            frame=eff["frame"],
            msg_types=eff["msg_types"],
            defaults=LogDefaults(),
        )

    # ---- like a maneuver -------------------------------------------------------------
    def label(self) -> str:
        return self.name or Path(self.file).name

    def to_dict(self) -> dict[str, Any]:
        """The session-file mapping; keys at their defaults are left out."""
        out: dict[str, Any] = {"type": self.type, "file": self.file}
        for key in names(LOG_FIELDS)[1:-1]:
            value = getattr(self, key)
            if value is None or (isinstance(value, (Mapping, tuple)) and not value):
                continue
            out[key] = (
                dict(value)
                if isinstance(value, Mapping)
                else list(value)
                if isinstance(value, tuple)
                else value
            )
        if self.name is not None:
            out["label"] = self.name
        return out

    @classmethod
    def from_dict(cls, data: Any) -> LogEntry:
        """From a session-file mapping with ``type: log``; unknown keys are errors."""
        if not isinstance(data, Mapping):
            raise InputError(
                f"expected a mapping, got {checks.describe(data)}",
                allowed="a mapping with type: log and file: ...",
            )
        checks.check_keys(data, ("type", *names(LOG_FIELDS)), None)
        fields = LOG_FIELDS_BY_NAME
        if "file" not in data:
            raise InputError("missing field", field="file", allowed=fields["file"].missing)
        return cls(**{fields[k].attribute: v for k, v in data.items() if k != "type"})

    @property
    def duration_s(self) -> float:
        """Seconds of data the log's window spans, from its time stamps' index
        (:meth:`scan` through :func:`auvtui.sessions.logprobe.probe_log`: no sample parsed,
        so a session with a 10 GB log loads at once; NaN when the entry has no resolved file
        or the file cannot be scanned). Like a maneuver's ``duration_s``."""
        if self.resolved is None:
            return math.nan
        from .logprobe import probe_log

        probe = probe_log(self, None)
        return probe.duration_s if probe is not None and math.isfinite(probe.duration_s) else math.nan

    # ---- the file ----------------------------------------------------------------------
    def path(self, base_dir: Path | None) -> Path:
        """The log file: ``file`` relative to ``base_dir`` (the session file's folder; None:
        the file the session resolved, else as written)."""
        if base_dir is None and self.resolved is not None:
            return Path(self.resolved)
        p = Path(self.file).expanduser()
        if not p.is_absolute() and base_dir is not None:
            p = Path(base_dir) / p
        return p

    def check_file(self, base_dir: Path | None) -> None:
        """InputError (field ``file``) when the log file is not there."""
        p = self.path(base_dir)
        if not p.exists():
            where = (
                f" (looked in {Path(base_dir)})"
                if base_dir is not None and not Path(self.file).is_absolute()
                else ""
            )
            raise InputError(
                f"log file {self.file!r} not found{where}",
                field="file",
                allowed="a path relative to the session file's folder, or absolute",
            )

    def read(self, base_dir: Path | None, vehicle: Any = None) -> LogData:
        """Read and condition the log: a :class:`auvtui.logs.LogData` (one Record per
        segment, and the summary). Errors name the log file."""
        from ..logs import read_log

        args, eff = self._source(base_dir, vehicle)
        return read_log(
            self.path(base_dir),
            **args,
            scale=eff["scale"] or None,
            noise=eff["noise"] or None,
            label=self.label(),
        )

    def _source(self, base_dir: Path | None, vehicle: Any) -> tuple[dict[str, Any], dict[str, Any]]:
        """The arguments a read and a scan of the file share (the file checked first), and
        the entry's effective settings."""
        self.check_file(base_dir)
        eff = self.effective()
        return {
            "format": eff["format"],
            "columns": eff["columns"] or None,
            "units": eff["units"] or None,
            "frame": eff["frame"],
            "msg_types": eff["msg_types"] or None,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "dt": self.dt,
            "vehicle": vehicle,
            "variable": self.variable,
        }, eff

    def info(self, base_dir: Path | None, vehicle: Any = None) -> LogInfo:
        """What a list of entries shows (the TUI's Maneuvers pane): label, file, duration,
        rate, segments, warnings. Reads the file; a bad file raises InputError."""
        data = self.read(base_dir, vehicle)
        s = data.summary
        warnings = list(s.warnings)  # the surge's variation among them, on every log
        return LogInfo(
            self.label(),
            str(self.path(base_dir)),
            float(s.duration_s),
            float(s.rate_hz),
            len(data.records),
            warnings,
        )

    def scan(self, base_dir: Path | None, vehicle: Any = None) -> LogScan:
        """The log's size without reading its data (:func:`auvtui.logs.scan_log`): samples
        per channel, rates, duration, and ``grid_samples``, the samples per Record channel a
        read makes. A file that cannot be scanned raises InputError."""
        from ..logs import scan_log

        return scan_log(self.path(base_dir), **self._source(base_dir, vehicle)[0])


@dataclass(frozen=True)
class LogInfo:
    """A log entry at a glance."""

    label: str
    file: str
    duration_s: float
    rate_hz: float
    segments: int
    warnings: list[str]

    def line(self) -> str:
        text = f"{self.label}: {Path(self.file).name}, {self.duration_s:.1f} s at {self.rate_hz:.3g} Hz"
        if self.segments != 1:
            text += f" in {self.segments} segments"
        return text + "".join(f"; warning: {w}" for w in self.warnings)


def is_log(entry: Any) -> bool:
    """True for a log entry, False for a simulated maneuver."""
    return bool(getattr(entry, "is_log", False))
