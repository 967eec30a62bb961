"""Session files: one identification experiment, as YAML.

A session names the vehicle, the speed and time step, the maneuvers that
produce the training data and those the identified model is checked on, the
measurement noise and the identification settings. The format (``version: 1``;
every other key optional, unknown keys at any level are errors)::

    version: 1
    name: paper-experiment
    description: ""
    vehicle: npsauv2            # bundled name or a path relative to the session file
    speed_kn: 6.0               # or speed_m_s (exactly one)
    dt: 0.02                    # s, 0 < dt <= 0.05
    seed: 0                     # noise seed
    measurement: {...}          # what the sensors log (see auvtui.sim.measurement); the old
                                # top-level ``noise: {channel: std}`` is still read
    training: [...]             # maneuvers (``type:`` key) or logs (``type: log``,
                                # see auvtui.sessions.logentry), at least one
    validation: [...]           # maneuvers or logs, may be empty
    identification: {...}       # see IdentificationSettings

Every problem raises :class:`~auvtui.errors.InputError` whose text is one line:
``<file>:<line>: <dotted.field>: <problem> (allowed: ...)``. Line numbers come
from the composed YAML node tree (each dotted field path mapped to the line of
its key), not from a text search.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from .. import checks
from ..errors import InputError
from ..fields import Field, check_all, names
from ..ident.equation import savgol_window_samples
from ..ident.options import (  # noqa: F401 - MAX_SAVGOL_WINDOW_S: kept importable from here
    CHECKED_BY_OPTIONS,
    DERIVATIVE_METHODS,
    IDENTIFICATION_FIELDS,
    MAX_SAVGOL_WINDOW_S,
    IdentifyOptions,
)
from ..ident.solvers import SOLVERS
from ..ident.termsets import SELECT, term_set
from ..model.dynamics import TERM_BY_NAME
from ..model.maneuvers import (
    MANEUVER_TYPES,
    Maneuver,
    TurningCircle,
    Zigzag,
    maneuver_from_dict,
    maneuver_static_check,
)
from ..model.timestep import DEFAULT_DT, MAX_DT, check_steps
from ..model.timestep import SESSION_MIN_DT as MIN_DT
from ..model.vehicle import Vehicle
from ..sim.measurement import CHANNELS as NOISE_CHANNELS
from ..sim.measurement import MeasurementModel
from ..units import knots, speed_m_s
from .logentry import LogDefaults, LogEntry, is_log

__all__ = [
    "DERIVATIVE_METHODS",
    "SOLVERS",
    "SESSION_VERSION",
    "IdentificationSettings",
    "Session",
    "default_session",
    "session_from_dict",
]

SESSION_VERSION = 1

MAX_SPEED_M_S = 15.0
MAX_SPEED_KN = 30.0
MIN_SPEED_M_S = 0.1


def is_vehicle_path(ref: str) -> bool:
    """The rule of :func:`auvtui.model.vehicle.resolve_vehicle_path`: a path, not a bundled name."""
    return Path(ref).suffix in (".yaml", ".yml") or os.sep in ref or "/" in ref


def vehicle_key_of(ref: str, base_dir: Path | None) -> str:
    """What ``ref`` points at: the bundled name, or the normalised absolute path."""
    if not is_vehicle_path(ref):
        return ref
    path = checks.expand_user(ref, "vehicle")
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    return os.path.normpath(os.path.abspath(path))


# ---- identification settings ----------------------------------------------------------


@dataclass(frozen=True)
class IdentificationSettings(IdentifyOptions):
    """The ``identification:`` block of a session: the fields of
    :class:`auvtui.ident.options.IdentifyOptions` (same names, same defaults), checked.

    ``derivatives``: how accelerations are obtained from the logged states
    (``auto`` savgol for measured data else central, ``paper`` forward difference,
    ``central`` difference, ``savgol`` Savitzky-Golay, ``measured`` logged accelerations);
    ``despike``: the Hampel pre-filter (``auto``: on for measured data); ``solver``: ``svr``
    (scikit-learn libsvm SMO, the paper's), ``svr-fast`` (exact fast linear
    SVR), ``ols``, ``ridge`` or ``huber``. ``C`` / ``epsilon`` None = the solver's
    scale-free default. ``dofs``: the equations identified; ``terms``: None =
    every term of those DOFs, else a reduced model (term names). Coefficients
    under ``share_threshold_pct`` of the force or with a variance inflation
    factor above ``vif_threshold`` are flagged not identifiable.
    ``constant_terms``: also identify the optional constant terms Y_0, K_0, N_0
    (regressor u^2, like Z_uu and M_uu) of the DOFs in ``dofs``. ``refine``:
    ``auto`` (the default: output-error on measured data, none on noise-free runs),
    ``none`` (the equation-error estimate) or ``output-error`` (refined so that the
    model flown on the training records' own inputs matches the measured states;
    :mod:`auvtui.ident.refine`). ``interval_pct``: a coefficient is flagged identifiable only
    when its 95 % interval lies within +- this % of its value (default 5).
    """

    def __post_init__(self) -> None:
        super().__post_init__()  # solver, C, epsilon, refine, interval_pct
        check_all((f for f in IDENTIFICATION_FIELDS if f.name not in CHECKED_BY_OPTIONS), self)

    @property
    def selected_terms(self) -> tuple[str, ...]:
        """The term names identified: ``terms``, or every term of ``dofs`` the structure
        options give (with ``select``: the candidates; no propeller signal assumed)."""
        return term_set(self, propeller=False).terms

    def replace(self, **changes: Any) -> IdentificationSettings:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "latency" and not value:
                continue  # written only when given
            if f.name in _STRUCTURE_KEYS and value == f.default:
                continue
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def from_dict(cls, data: Any) -> IdentificationSettings:
        """From the ``identification:`` mapping (None = every default). Field names
        in errors are relative to the block."""
        if data is None:
            return cls()
        data = checks.mapping(data, None)
        checks.check_keys(data, names(IDENTIFICATION_FIELDS), None)
        kwargs = dict(data)
        for key in ("dofs", "terms", "extra_terms", "free", "output_channels"):
            if isinstance(kwargs.get(key), list):
                kwargs[key] = tuple(kwargs[key])
            elif key in ("extra_terms", "free") and key in kwargs and kwargs[key] is None:
                kwargs[key] = ()
            elif key in kwargs and not (key in ("terms", "output_channels") and kwargs[key] is None):
                if key == "terms" and kwargs[key] == SELECT:
                    continue
                allowed = {
                    "terms": "null (every term), select (stepwise selection) or a list",
                    "output_channels": "null (auto) or a list",
                }.get(key, "a list")
                raise InputError(
                    f"expected a list, got {checks.describe(kwargs[key])}", field=key, allowed=allowed
                )
        return cls(**kwargs)


#: the structure keys: written to a session file only when not at their defaults (so files of
#: the seed model stay as they were)
_STRUCTURE_KEYS = ("model", "extra_terms", "free", "inputs", "output_channels")


# ---- session ----------------------------------------------------------------------


def _check_one_speed(kn_given: bool, ms_given: bool, need_one: bool = True) -> None:
    if kn_given and ms_given:
        raise InputError(
            "both speed_kn and speed_m_s are given",
            field="speed_m_s",
            allowed="exactly one of speed_kn, speed_m_s",
        )
    if need_one and not kn_given and not ms_given:
        raise InputError("no speed given", field="speed_kn", allowed="exactly one of speed_kn, speed_m_s")


def _check_vehicle(value: Any, where: str, done: Mapping[str, Any]) -> str:
    vehicle = checks.text(os.fspath(value) if isinstance(value, os.PathLike) else value, where)
    if not vehicle.strip():
        raise InputError(
            "empty vehicle reference",
            field=where,
            allowed="a bundled vehicle name or a path to a vehicle file",
        )
    return vehicle


def _check_noise(value: Any, where: str, done: Mapping[str, Any]) -> dict[str, float]:
    clean: dict[str, float] = {}
    for key, v in checks.mapping(value, where).items():
        if key not in NOISE_CHANNELS:
            raise InputError(
                f"unknown noise channel {checks.shown(str(key))}",
                field=f"{where}.{key}",
                allowed=", ".join(NOISE_CHANNELS),
            )
        clean[key] = checks.number(
            v, f"{where}.{key}", lo=0.0, allowed="a standard deviation in SI units >= 0"
        )
    return clean


def _check_measurement(value: Any, where: str, done: Mapping[str, Any]) -> MeasurementModel:
    if isinstance(value, Mapping) or value is None:
        value = MeasurementModel.from_dict(value)
    if not isinstance(value, MeasurementModel):
        raise InputError(f"expected measurement settings, got {checks.describe(value)}", field=where)
    return value


def _fold_noise(noise: Mapping[str, float], meas: MeasurementModel) -> MeasurementModel:
    """The old top-level ``noise:`` (white noise per channel) as part of the measurement model."""
    if not noise:
        return meas
    if meas.noise:
        raise InputError(
            "noise is given both at the top level and in measurement",
            field="noise",
            allowed="one of them: measurement.noise (the top-level noise is the old form)",
        )
    try:
        return dataclasses.replace(meas, noise=dict(noise))
    except InputError as exc:  # name the field as the file has it
        field = (exc.field or "").replace("measurement.noise", "noise", 1)
        raise InputError(exc.problem, field=field, allowed=exc.allowed) from None


def _check_overrides(value: Any, where: str, done: Mapping[str, Any]) -> dict[str, float]:
    from ..model.dynamics import ADDED_MASS_BY_NAME

    known = tuple(TERM_BY_NAME) + tuple(ADDED_MASS_BY_NAME)
    clean: dict[str, float] = {}
    for key, v in checks.mapping(value, where).items():
        if key not in known:
            raise InputError(
                f"unknown coefficient name {checks.shown(str(key))}",
                field=f"{where}.{key}",
                allowed=", ".join(known),
            )
        clean[key] = checks.number(v, f"{where}.{key}", allowed="a prime coefficient value")
    return clean


def _check_entries(value: Any, where: str, done: Mapping[str, Any]) -> tuple[Maneuver | LogEntry, ...]:
    """A list of maneuvers and log entries (a log entry was checked when it was made; its
    file is checked with the vehicle)."""
    if isinstance(value, (str, Mapping)) or not isinstance(value, Sequence):
        raise InputError(
            f"expected a list of maneuvers, got {checks.describe(value)}",
            field=where,
            allowed="a list of maneuvers (type: ...)",
        )
    entries = tuple(value)
    for k, m in enumerate(entries):
        if isinstance(m, LogEntry):
            continue
        if not isinstance(m, Maneuver):
            raise InputError(
                f"expected a maneuver, got {checks.describe(m)}",
                field=f"{where}[{k}]",
                allowed=", ".join(MANEUVER_TYPES) + ", log",
            )
        try:
            _check_maneuver_types(m)
            maneuver_static_check(m)
        except InputError as exc:
            raise exc.with_context(field_prefix=f"{where}[{k}]") from None
    return entries


def _check_identification(value: Any, where: str, done: Mapping[str, Any]) -> IdentificationSettings:
    if not isinstance(value, IdentificationSettings):
        raise InputError(f"expected identification settings, got {checks.describe(value)}", field=where)
    return value


def _check_logs(value: Any, where: str, done: Mapping[str, Any]) -> LogDefaults:
    return value if isinstance(value, LogDefaults) else LogDefaults.from_dict(value)


_LO_KN = knots(MIN_SPEED_M_S)

# fmt: off
#: The session file's top-level keys (after ``version``), in the order of :class:`Session`'s
#: fields. A new key is a field of Session and one line here: its check, its error and the
#: file's key list follow (a reader in ``_READERS`` when the file's value needs converting).
SESSION_FIELDS: tuple[Field, ...] = (
    Field("name", "text", label="name", help="the session's name"),
    Field("description", "text", label="description", help="what the session is for"),
    Field("vehicle", check=_check_vehicle, help="a bundled vehicle name or a path to a vehicle file"),
    Field("speed_kn", "number", nullable=True, lo=_LO_KN, hi=MAX_SPEED_KN,
          allowed=f"a speed in knots, {_LO_KN:.2f} <= speed_kn <= {MAX_SPEED_KN:g}", unit="kn", label="speed kn",
          help="the surge speed (or speed_m_s: exactly one)"),
    Field("speed_m_s", "number", nullable=True, lo=MIN_SPEED_M_S, hi=MAX_SPEED_M_S,
          allowed=f"a speed in m/s, {MIN_SPEED_M_S:g} <= speed_m_s <= {MAX_SPEED_M_S:g}", unit="m/s",
          help="the surge speed (or speed_kn: exactly one)"),
    Field("dt", "number", lo=MIN_DT, hi=MAX_DT + 1e-12,
          allowed=f"a simulation time step in s, {MIN_DT:g} <= dt <= {MAX_DT:g}; "
          "coarser logs (down to 5 Hz): measurement.rate_hz", unit="s", label="dt s", help="the simulation time step"),
    Field("seed", "integer", lo=0, hi=2**63 - 1, label="noise seed", help="the measurement noise's seed"),
    Field("noise", check=_check_noise, help="the old form of measurement.noise: channel: white-noise std (SI)"),
    Field("measurement", check=_check_measurement, help="what the sensors log (training only)"),
    Field("coefficient_overrides", check=_check_overrides,
          help="coefficient or added-mass name: prime value replacing the vehicle file's"),
    Field("training", check=_check_entries, help="maneuvers and log entries to identify from (at least one)"),
    Field("validation", check=_check_entries, help="maneuvers and log entries to check the model on"),
    Field("identification", check=_check_identification, help="the identification settings"),
    Field("logs", check=_check_logs, help="what every log entry reads with unless it says otherwise"),
)
# fmt: on


def _default_training() -> tuple[Maneuver, ...]:
    return (Zigzag(amplitude_deg=20.0, switch_deg=20.0, first="starboard", duration_s=100.0),)


def _default_validation() -> tuple[Maneuver, ...]:
    return (
        Zigzag(amplitude_deg=10.0, switch_deg=10.0, first="starboard", duration_s=100.0),
        TurningCircle(rudder_deg=25.0, side="starboard", duration_s=100.0),
    )


@dataclass(frozen=True)
class Session:
    """One identification experiment.

    ``vehicle`` is kept as written (bundled name or path); a relative path is
    resolved against ``base_dir`` (the session file's folder). ``source`` is the
    file the session came from. Equality ignores ``source`` and ``base_dir`` and
    compares what ``vehicle`` points at, so a session saved elsewhere (with its
    vehicle path rewritten) still equals the original.

    Construction checks every value that needs no vehicle; :meth:`check_maneuvers`
    checks the maneuvers against the vehicle.
    """

    name: str = "paper-experiment"
    description: str = ""
    vehicle: str = field(default="npsauv2", compare=False)
    speed_kn: float | None = 6.0
    speed_m_s: float | None = None
    dt: float = DEFAULT_DT
    seed: int = 0
    noise: Mapping[str, float] = field(default_factory=dict)  # old form: folded into measurement
    measurement: MeasurementModel = field(default_factory=MeasurementModel)
    coefficient_overrides: Mapping[str, float] = field(default_factory=dict)
    training: tuple[Maneuver | LogEntry, ...] = field(default_factory=_default_training)
    validation: tuple[Maneuver | LogEntry, ...] = field(default_factory=_default_validation)
    identification: IdentificationSettings = field(default_factory=IdentificationSettings)
    logs: LogDefaults = field(default_factory=LogDefaults)  # defaults of every log entry
    base_dir: Path | None = field(default=None, compare=False)
    source: Path | None = field(default=None, compare=False)
    vehicle_key: str = field(init=False, repr=False, compare=True)

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        _check_one_speed(self.speed_kn is not None, self.speed_m_s is not None)
        if self.base_dir is not None:
            set_("base_dir", Path(self.base_dir))
        if self.source is not None:
            set_("source", Path(self.source))
        check_all(SESSION_FIELDS, self)
        set_("vehicle_key", vehicle_key_of(self.vehicle, self.base_dir))
        # the old top-level noise: white noise per channel, now part of the measurement model
        set_("measurement", _fold_noise(self.noise, self.measurement))
        set_("noise", {})
        self.measurement.check_rate(self.dt)
        for group in ("training", "validation"):
            entries = getattr(self, group)
            set_(
                group,
                tuple(
                    m.resolved_in(self.base_dir, self.logs) if isinstance(m, LogEntry) else m for m in entries
                ),
            )
        if not self.training:
            raise InputError(
                "no training maneuver", field="training", allowed="a list of at least one maneuver"
            )
        ident = self.identification
        if isinstance(ident, IdentificationSettings) and ident.model == "6dof":
            sims = [k for k, m in enumerate(self.training) if not is_log(m)]
            if sims:
                raise InputError(
                    "the 6-DOF model needs logged surge: the simulator flies simulated maneuvers "
                    "at constant surge",
                    field=f"training[{sims[0]}]",
                    allowed="log entries only with identification.model: 6dof",
                )
        self._check_savgol_window()

    def _check_savgol_window(self) -> None:
        """The Savitzky-Golay window against the training runs: enough samples at the
        logging interval, at most a twentieth of the shortest simulated run."""
        ident = self.identification
        if ident.derivatives not in ("savgol", "auto"):
            return
        savgol_window_samples(ident.savgol_window_s, self.log_dt, ident.savgol_order)
        window = ident.savgol_window_s
        runs = [
            (k, m.duration_s)
            for k, m in enumerate(self.training)
            if isinstance(getattr(m, "duration_s", None), (int, float))
        ]
        if window is not None and runs:
            k, shortest = min(runs, key=lambda item: item[1])
            if window > shortest / 20:
                raise InputError(
                    f"a window of {window:g} s is more than a twentieth of training[{k}] ({shortest:g} s)",
                    field="identification.savgol_window_s",
                    allowed=f"at most {shortest / 20:g} s for this run (or longer runs)",
                )

    # ---- derived ------------------------------------------------------------------
    @property
    def speed(self) -> float:
        """Surge speed in m/s."""
        if self.speed_m_s is not None:
            return float(self.speed_m_s)
        assert self.speed_kn is not None  # construction leaves exactly one speed
        return speed_m_s(self.speed_kn, "kn")

    @property
    def log_dt(self) -> float:
        """The sample interval of the training logs (the measurement rate, else dt)."""
        return self.measurement.interval(self.dt)

    @property
    def maneuvers(self) -> tuple[Maneuver | LogEntry, ...]:
        """Training then validation entries (simulated maneuvers and logs)."""
        return self.training + self.validation

    @property
    def refines_training(self) -> bool:
        """Whether ``identification.refine`` refines this session's training data:
        ``output-error``, or ``auto`` with measured training data (a measurement model that
        changes the values at all, :attr:`MeasurementModel.is_noisy`: noise, bias, drift,
        quantization, latency or outliers; or a log entry), as
        :func:`auvtui.ident.equation.resolve_refine` decides on the records: their
        :func:`auvtui.data.record.is_measured` is the same rule."""
        refine = self.identification.refine
        if refine != "auto":
            return refine == "output-error"
        return self.measurement.is_noisy or any(is_log(m) for m in self.training)

    @property
    def has_logs(self) -> bool:
        """True when a training or validation entry is a measured log."""
        return any(is_log(m) for m in self.maneuvers)

    def check_maneuvers(self, vehicle: Vehicle) -> Vehicle:
        """Check every maneuver against ``vehicle`` (its surfaces and limits) and its
        step count; returns the vehicle. Errors name the maneuver, e.g.
        ``training[1].amplitude_deg``. (:func:`auvtui.sessions.files.load_session_vehicle`
        loads the vehicle and calls this.)"""
        source = str(self.source) if self.source is not None else None
        for group in ("training", "validation"):
            for k, m in enumerate(getattr(self, group)):
                where = f"{group}[{k}]"
                if is_log(m):
                    try:
                        m.check_file(self.base_dir)
                    except InputError as exc:
                        raise exc.with_context(source=source, field_prefix=where) from None
                    continue
                try:
                    m.check_limits(vehicle)
                except InputError as exc:
                    raise exc.with_context(source=source, field_prefix=where) from None
                try:
                    check_steps(self.dt, m.duration_s)
                except InputError as exc:
                    # the real limit at this dt, not the generic one
                    from ..model.timestep import MAX_STEPS

                    raise InputError(
                        exc.problem,
                        source=source,
                        field=f"{where}.duration_s",
                        allowed=f"duration_s <= {MAX_STEPS * self.dt:g} s at dt = "
                        f"{self.dt:g} s (at most {MAX_STEPS:,} steps), or a coarser "
                        "dt",
                    ) from None
        return vehicle

    # ---- conversion ---------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Every key written explicitly (a mapping ``yaml.safe_dump`` can write)."""
        out: dict[str, Any] = {
            "version": SESSION_VERSION,
            "name": self.name,
            "description": self.description,
            "vehicle": self.vehicle,
        }
        if self.speed_m_s is not None:
            out["speed_m_s"] = self.speed_m_s
        else:
            out["speed_kn"] = self.speed_kn
        out["dt"] = self.dt
        out["seed"] = self.seed
        out["measurement"] = self.measurement.to_dict()
        out["coefficient_overrides"] = dict(self.coefficient_overrides)
        out["training"] = [m.to_dict() for m in self.training]
        out["validation"] = [m.to_dict() for m in self.validation]
        out["identification"] = self.identification.to_dict()
        if not self.logs.empty:
            out["logs"] = self.logs.to_dict()
        return _plain(out)

    @classmethod
    def from_dict(cls, data: Any, *, base_dir: Path | None = None, source: Path | None = None) -> Session:
        return session_from_dict(data, base_dir=base_dir, source=source)

    def replace(self, **changes: Any) -> Session:
        """A checked copy with some fields changed. Giving one of ``speed_kn`` /
        ``speed_m_s`` clears the other."""
        if "speed_kn" in changes and "speed_m_s" not in changes:
            changes["speed_m_s"] = None
        elif "speed_m_s" in changes and "speed_kn" not in changes:
            changes["speed_kn"] = None
        return dataclasses.replace(self, **changes)


def _check_maneuver_types(m: Maneuver) -> None:
    """List fields must be lists (maneuver_static_check skips non-tuples)."""
    for f in fields(m):
        if isinstance(f.default, tuple) and not isinstance(getattr(m, f.name), tuple):
            raise InputError(
                f"expected a list, got {checks.describe(getattr(m, f.name))}", field=f.name, allowed="a list"
            )


def _plain(value: Any) -> Any:
    """Plain Python types for yaml.safe_dump (numpy scalars, tuples, paths)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        return value.item()  # numpy scalar
    return value


def default_session() -> Session:
    """The seed paper's experiment: npsauv2 at 6 kn, a 20/20 zigzag for training;
    a 10/10 zigzag and a 25 deg turning circle for validation; automatic
    derivatives and least squares. Reads no file."""
    return Session(
        name="paper-experiment",
        description=(
            "The seed paper's experiment: NPS AUV II at 6 kn, identified from one 20/20 "
            "zigzag and validated on a 10/10 zigzag and a 25 deg turning circle; "
            "automatic derivatives (central differences on noise-free runs, "
            "Savitzky-Golay on measured data) and least squares."
        ),
    )


# ---- reading --------------------------------------------------------------------------


def session_from_dict(data: Any, *, base_dir: Path | None = None, source: Path | None = None) -> Session:
    """Build a session from a parsed session file. Errors name the dotted field
    (no file or line: :func:`auvtui.sessions.files.load_session` adds those)."""
    if not isinstance(data, Mapping):
        raise InputError(
            f"the top level is {checks.describe(data) if data is not None else 'empty'}, not a mapping",
            field="(top level)",
            allowed="a mapping with version: 1 and the session keys",
        )
    checks.check_keys(data, ("version", *names(SESSION_FIELDS)), None)
    if "version" not in data:
        raise InputError("missing field", field="version", allowed=f"version: {SESSION_VERSION}")
    version = data["version"]
    if isinstance(version, bool) or version != SESSION_VERSION or not isinstance(version, int):
        raise InputError(
            f"unsupported session version {checks.shown(version)}",
            field="version",
            allowed=str(SESSION_VERSION),
        )
    has_kn = data.get("speed_kn") is not None
    has_ms = data.get("speed_m_s") is not None
    _check_one_speed(has_kn, has_ms, need_one=False)
    kwargs: dict[str, Any] = {}
    for f in SESSION_FIELDS:
        if f.name in data and f.name in _READERS:
            kwargs[f.name] = _READERS[f.name](data[f.name])
        elif f.name in data and f.name not in ("speed_kn", "speed_m_s"):
            kwargs[f.name] = data[f.name]
    if has_ms:
        kwargs["speed_kn"] = None
        kwargs["speed_m_s"] = data["speed_m_s"]
    elif has_kn:
        kwargs["speed_kn"] = data["speed_kn"]
    return Session(base_dir=base_dir, source=source, **kwargs)


def _read_entries(group: str) -> Callable[[Any], tuple[Maneuver | LogEntry, ...]]:
    """The reader of a ``training`` / ``validation`` list: maneuvers and ``log`` entries."""

    def read(items: Any) -> tuple[Maneuver | LogEntry, ...]:
        if items is None and group == "validation":
            items = []
        if not isinstance(items, list):
            raise InputError(
                f"expected a list of maneuvers, got {checks.describe(items)}",
                field=group,
                allowed="a list of maneuvers (type: " + ", ".join(MANEUVER_TYPES) + ", log)",
            )
        entries: list[Maneuver | LogEntry] = []
        for k, item in enumerate(items):
            try:
                if isinstance(item, Mapping) and item.get("type") == "log":
                    entries.append(LogEntry.from_dict(item))
                    continue
                m = maneuver_from_dict(item)
                _check_maneuver_types(m)
            except InputError as exc:
                raise exc.with_context(field_prefix=f"{group}[{k}]") from None
            entries.append(m)
        return tuple(entries)

    return read


def _read_identification(data: Any) -> IdentificationSettings:
    try:
        return IdentificationSettings.from_dict(data)
    except InputError as exc:
        raise exc.with_context(field_prefix="identification") from None


#: what a session file's value becomes before the Session checks it (the rest go in as written)
_READERS: dict[str, Callable[[Any], Any]] = {
    "description": lambda value: "" if value is None else value,
    "noise": lambda value: {} if value is None else checks.mapping(value, "noise"),
    "measurement": MeasurementModel.from_dict,
    "coefficient_overrides": lambda value: (
        {} if value is None else checks.mapping(value, "coefficient_overrides")
    ),
    "training": _read_entries("training"),
    "validation": _read_entries("validation"),
    "identification": _read_identification,
    "logs": LogDefaults.from_dict,
}
