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
      dt: 0.1                     # optional grid step; default the log's median interval
      variable: data              # .mat only: the matrix holding the channels
      label: zigzag 20/20 run 3   # optional: default the file name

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
from ..errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from ..logs import LogData

_DURATIONS: dict[tuple, float] = {}
_KEYS = ("type", "file", "format", "columns", "units", "scale", "start_s", "end_s", "dt", "variable", "label")


@dataclass(frozen=True, kw_only=True, eq=False)
class LogEntry:
    """A measured log in a session (the ``type: log`` entry). ``name`` is the label
    (``label:`` in the file); :meth:`label` answers like a maneuver's.

    ``resolved`` is the absolute file a session resolved ``file`` to (set by the session):
    entries are equal when they read the same file the same way, so a session saved
    elsewhere (its log paths rewritten) still equals the original."""

    type: ClassVar[str] = "log"
    is_log: ClassVar[bool] = True
    file: str
    format: str | None = None
    columns: Mapping[str, str] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)
    scale: Mapping[str, float] = field(default_factory=dict)
    start_s: float | None = None
    end_s: float | None = None
    dt: float | None = None
    variable: str | None = None
    name: str | None = None
    resolved: str | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        file = os.fspath(self.file) if isinstance(self.file, os.PathLike) else self.file
        if not isinstance(file, str) or not file.strip():
            raise InputError(
                f"expected a file name, got {checks.describe(file)}",
                field="file",
                allowed="the path of a log file, relative to the session file",
            )
        set_("file", file)
        for key in ("format", "variable", "name"):
            value = getattr(self, key)
            if value is not None and not isinstance(value, str):
                where = "label" if key == "name" else key
                raise InputError(
                    f"expected text, got {checks.describe(value)}", field=where, allowed="a string"
                )
        for key in ("columns", "units", "scale"):
            value = getattr(self, key)
            value = {} if value is None else value
            if not isinstance(value, Mapping):
                raise InputError(
                    f"expected a mapping, got {checks.describe(value)}",
                    field=key,
                    allowed="channel: value entries, e.g. {psi: deg}",
                )
            set_(key, dict(value))
        from ..logs.channels import CANONICAL, parse_scale, parse_units

        for ch in self.columns:
            if ch not in CANONICAL:
                raise InputError(
                    f"unknown channel {str(ch)!r}", field=f"columns.{ch}", allowed=", ".join(CANONICAL)
                )
        parse_units(self.units)
        parse_scale(self.scale)
        for key in ("start_s", "end_s"):
            value = getattr(self, key)
            if value is not None:
                set_(
                    key,
                    checks.number(
                        value,
                        key,
                        lo=0.0,
                        allowed="seconds >= 0 after the log's first sample (or leave it out)",
                    ),
                )
        if self.start_s is not None and self.end_s is not None and self.end_s <= self.start_s:
            raise InputError(
                f"end_s {self.end_s:g} is not after start_s {self.start_s:g}",
                field="end_s",
                allowed="end_s > start_s",
            )
        if self.dt is not None:
            set_(
                "dt",
                checks.number(
                    self.dt,
                    "dt",
                    lo=1e-4,
                    hi=0.2,
                    allowed="a grid step of 0.0001 to 0.2 s (or leave it out: the log's median interval)",
                ),
            )

    def _identity(self) -> tuple:
        return (
            self.resolved or self.file,
            self.format,
            tuple(sorted(self.columns.items())),
            tuple(sorted(self.units.items())),
            tuple(sorted(self.scale.items())),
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

    def resolved_in(self, base_dir: Path | None) -> LogEntry:
        """This entry with ``resolved`` set for a session in ``base_dir``."""
        key = (
            os.path.normpath(os.path.abspath(self.path(base_dir)))
            if base_dir is not None or Path(self.file).expanduser().is_absolute()
            else None
        )
        return replace(self, resolved=key)

    # ---- like a maneuver -------------------------------------------------------------
    def label(self) -> str:
        return self.name or Path(self.file).name

    def to_dict(self) -> dict[str, Any]:
        """The session-file mapping; keys at their defaults are left out."""
        out: dict[str, Any] = {"type": self.type, "file": self.file}
        for key in ("format", "columns", "units", "scale", "start_s", "end_s", "dt", "variable"):
            value = getattr(self, key)
            if value is None or (isinstance(value, Mapping) and not value):
                continue
            out[key] = dict(value) if isinstance(value, Mapping) else value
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
        for key in data:
            if key not in _KEYS:
                raise InputError(f"unknown key {str(key)!r}", field=str(key), allowed=", ".join(_KEYS))
        if "file" not in data:
            raise InputError(
                "missing field",
                field="file",
                allowed="the path of the log file, relative to the session file",
            )
        kwargs = {k: v for k, v in data.items() if k not in ("type", "label")}
        if "label" in data:
            kwargs["name"] = data["label"]
        return cls(**kwargs)

    @property
    def duration_s(self) -> float:
        """Seconds of data the log gives (read once per file version; NaN when the entry has
        no resolved file or the file cannot be read). Like a maneuver's ``duration_s``."""
        if self.resolved is None:
            return math.nan
        try:
            stamp = os.stat(self.resolved).st_mtime_ns
        except OSError:
            return math.nan
        key = (self._identity(), stamp)
        if key not in _DURATIONS:
            try:
                _DURATIONS[key] = self.info(None).duration_s
            except Exception:  # noqa: BLE001 - a display value; read errors surface on a run
                _DURATIONS[key] = math.nan
        return _DURATIONS[key]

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

        self.check_file(base_dir)
        return read_log(
            self.path(base_dir),
            format=self.format,
            columns=self.columns or None,
            units=self.units or None,
            scale=self.scale or None,
            start_s=self.start_s,
            end_s=self.end_s,
            dt=self.dt,
            label=self.label(),
            vehicle=vehicle,
            variable=self.variable,
        )

    def info(self, base_dir: Path | None, vehicle: Any = None) -> LogInfo:
        """What a list of entries shows (the TUI's Maneuvers pane): label, file, duration,
        rate, segments, warnings. Reads the file; a bad file raises InputError."""
        data = self.read(base_dir, vehicle)
        s = data.summary
        warnings = list(s.warnings)
        variation = s.surge.get("variation_pct")
        if variation is not None and math.isfinite(variation) and variation > 10.0:
            warnings.append(f"surge varies by {variation:.0f} % (the model assumes near-constant surge)")
        return LogInfo(
            self.label(),
            str(self.path(base_dir)),
            float(s.duration_s),
            float(s.rate_hz),
            len(data.records),
            warnings,
        )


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
