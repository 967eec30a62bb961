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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from .. import checks
from ..errors import InputError
from ..ident.identify import DERIVATIVE_METHODS, DESPIKE_MODES, IdentifyOptions, savgol_window_samples
from ..ident.solvers import SOLVERS
from ..model.dynamics import ALL_TERMS, DOFS, TERM_BY_NAME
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

# the longest Savitzky-Golay window: on the 20/20 zigzag the worst identifiable error is
# 0.07 % at 0.5 s, 0.8 % at 1 s, 26 % at 2 s and 256 % at 3 s (noise-free)
MAX_SAVGOL_WINDOW_S = 2.5
MAX_SPEED_M_S = 15.0
MAX_SPEED_KN = 30.0
MIN_SPEED_M_S = 0.1

_TOP_KEYS = (
    "version",
    "name",
    "description",
    "vehicle",
    "speed_kn",
    "speed_m_s",
    "dt",
    "seed",
    "noise",
    "measurement",
    "coefficient_overrides",
    "training",
    "validation",
    "identification",
    "logs",
)
_ID_KEYS = (
    "derivatives",
    "solver",
    "C",
    "epsilon",
    "ridge_alpha",
    "dofs",
    "terms",
    "share_threshold_pct",
    "vif_threshold",
    "savgol_window_s",
    "savgol_order",
    "constant_terms",
    "refine",
    "interval_pct",
    "despike",
    "despike_window",
    "despike_threshold",
)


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
    :class:`auvtui.ident.identify.IdentifyOptions` (same names, same defaults), checked.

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
        super().__post_init__()  # solver, C, epsilon, refine
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        checks.choice(self.derivatives, "derivatives", DERIVATIVE_METHODS)
        set_(
            "ridge_alpha",
            checks.number(self.ridge_alpha, "ridge_alpha", lo=0.0, lo_open=True, allowed="a number > 0"),
        )
        dofs = self.dofs
        if isinstance(dofs, str) or not isinstance(dofs, Sequence):
            raise InputError(
                f"expected a list, got {checks.describe(dofs)}",
                field="dofs",
                allowed="a list of " + ", ".join(DOFS),
            )
        dofs = tuple(dofs)
        if not dofs:
            raise InputError("no DOF given", field="dofs", allowed="a non-empty list of " + ", ".join(DOFS))
        for k, d in enumerate(dofs):
            checks.choice(d, f"dofs[{k}]", DOFS)
            if d in dofs[:k]:
                raise InputError(
                    f"{d} is listed twice",
                    field=f"dofs[{k}]",
                    allowed="each of " + ", ".join(DOFS) + " at most once",
                )
        set_("dofs", dofs)
        if self.terms is not None:
            terms = self.terms
            if isinstance(terms, str) or not isinstance(terms, Sequence):
                raise InputError(
                    f"expected a list, got {checks.describe(terms)}",
                    field="terms",
                    allowed="null (every term) or a list of term names",
                )
            terms = tuple(terms)
            names = ", ".join(t.name for t in ALL_TERMS if t.dof in dofs)
            if not terms:
                raise InputError(
                    "empty term list", field="terms", allowed="null (every term) or a list of: " + names
                )
            for k, name in enumerate(terms):
                if not isinstance(name, str) or name not in TERM_BY_NAME:
                    raise InputError(f"unknown term {checks.shown(name)}", field=f"terms[{k}]", allowed=names)
                if TERM_BY_NAME[name].dof not in dofs:
                    raise InputError(
                        f"term {name} belongs to DOF {TERM_BY_NAME[name].dof}, which is not in dofs",
                        field=f"terms[{k}]",
                        allowed=names,
                    )
                if name in terms[:k]:
                    raise InputError(
                        f"term {name} is listed twice", field=f"terms[{k}]", allowed="each term at most once"
                    )
            for d in dofs:
                if not any(TERM_BY_NAME[n].dof == d for n in terms):
                    raise InputError(
                        f"no term of DOF {d} is listed",
                        field="terms",
                        allowed=f"at least one term per DOF in dofs, or remove {d} from dofs",
                    )
            set_("terms", terms)
        set_(
            "share_threshold_pct",
            checks.number(
                self.share_threshold_pct,
                "share_threshold_pct",
                lo=0.0,
                hi=100.0,
                allowed="a percentage 0..100",
            ),
        )
        set_(
            "vif_threshold",
            checks.number(self.vif_threshold, "vif_threshold", lo=1.0, allowed="a number >= 1"),
        )
        if self.savgol_window_s is not None:
            set_(
                "savgol_window_s",
                checks.number(
                    self.savgol_window_s,
                    "savgol_window_s",
                    lo=0.0,
                    lo_open=True,
                    hi=MAX_SAVGOL_WINDOW_S,
                    allowed="null (auto, from the sample interval) or a "
                    f"window length in s, > 2 dt and <= {MAX_SAVGOL_WINDOW_S:g}"
                    " (longer windows smooth the maneuver itself away)",
                ),
            )
        set_("savgol_order", checks.integer(self.savgol_order, "savgol_order", lo=2, hi=6))
        checks.choice(self.despike, "despike", DESPIKE_MODES)
        set_("despike_window", checks.integer(self.despike_window, "despike_window", lo=3, hi=101))
        if self.despike_window % 2 == 0:
            raise InputError(
                f"{self.despike_window} is even",
                field="despike_window",
                allowed="an odd number of samples 3..101 (the sample in the middle)",
            )
        set_(
            "despike_threshold",
            checks.number(
                self.despike_threshold,
                "despike_threshold",
                lo=0.0,
                lo_open=True,
                hi=100.0,
                allowed="a number of scaled MADs, 0 < threshold <= 100",
            ),
        )
        if not isinstance(self.constant_terms, bool):
            raise InputError(
                f"expected true or false, got {checks.describe(self.constant_terms)}",
                field="constant_terms",
                allowed="true (also identify Y_0, K_0, N_0) or false",
            )

    @property
    def selected_terms(self) -> tuple[str, ...]:
        """The term names identified: ``terms``, or every term of ``dofs``."""
        if self.terms is not None:
            return self.terms
        return tuple(
            t.name for t in ALL_TERMS if t.dof in self.dofs and (not t.optional or self.constant_terms)
        )

    def replace(self, **changes: Any) -> IdentificationSettings:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def from_dict(cls, data: Any) -> IdentificationSettings:
        """From the ``identification:`` mapping (None = every default). Field names
        in errors are relative to the block."""
        if data is None:
            return cls()
        data = checks.mapping(data, None)
        checks.check_keys(data, _ID_KEYS, None)
        kwargs = dict(data)
        for key in ("dofs", "terms"):
            if isinstance(kwargs.get(key), list):
                kwargs[key] = tuple(kwargs[key])
            elif key in kwargs and not (key == "terms" and kwargs[key] is None):
                raise InputError(
                    f"expected a list, got {checks.describe(kwargs[key])}",
                    field=key,
                    allowed=("null (every term) or " if key == "terms" else "") + "a list",
                )
        return cls(**kwargs)


# ---- session ----------------------------------------------------------------------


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

    def __post_init__(self) -> None:  # noqa: C901 - to be split below complexity 20
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        set_("name", checks.text(self.name, "name"))
        set_("description", checks.text(self.description, "description"))
        vehicle = self.vehicle
        if isinstance(vehicle, os.PathLike):
            vehicle = os.fspath(vehicle)
        vehicle = checks.text(vehicle, "vehicle")
        if not vehicle.strip():
            raise InputError(
                "empty vehicle reference",
                field="vehicle",
                allowed="a bundled vehicle name or a path to a vehicle file",
            )
        set_("vehicle", vehicle)
        if self.base_dir is not None:
            set_("base_dir", Path(self.base_dir))
        if self.source is not None:
            set_("source", Path(self.source))
        set_("vehicle_key", vehicle_key_of(vehicle, self.base_dir))

        kn, ms = self.speed_kn, self.speed_m_s
        if kn is not None and ms is not None:
            raise InputError(
                "both speed_kn and speed_m_s are given",
                field="speed_m_s",
                allowed="exactly one of speed_kn, speed_m_s",
            )
        if kn is None and ms is None:
            raise InputError("no speed given", field="speed_kn", allowed="exactly one of speed_kn, speed_m_s")
        if kn is not None:
            lo_kn = knots(MIN_SPEED_M_S)
            set_(
                "speed_kn",
                checks.number(
                    kn,
                    "speed_kn",
                    lo=lo_kn,
                    hi=MAX_SPEED_KN,
                    allowed=f"a speed in knots, {lo_kn:.2f} <= speed_kn <= {MAX_SPEED_KN:g}",
                ),
            )
        else:
            set_(
                "speed_m_s",
                checks.number(
                    ms,
                    "speed_m_s",
                    lo=MIN_SPEED_M_S,
                    hi=MAX_SPEED_M_S,
                    allowed=f"a speed in m/s, {MIN_SPEED_M_S:g} <= speed_m_s <= {MAX_SPEED_M_S:g}",
                ),
            )
        set_(
            "dt",
            checks.number(
                self.dt,
                "dt",
                lo=MIN_DT,
                hi=MAX_DT + 1e-12,
                allowed=f"a simulation time step in s, {MIN_DT:g} <= dt <= {MAX_DT:g}; "
                "coarser logs (down to 5 Hz): measurement.rate_hz",
            ),
        )
        set_("seed", checks.integer(self.seed, "seed", lo=0, hi=2**63 - 1))

        noise = checks.mapping(self.noise, "noise")
        clean: dict[str, float] = {}
        for key, value in noise.items():
            if key not in NOISE_CHANNELS:
                raise InputError(
                    f"unknown noise channel {checks.shown(str(key))}",
                    field=f"noise.{key}",
                    allowed=", ".join(NOISE_CHANNELS),
                )
            clean[key] = checks.number(
                value, f"noise.{key}", lo=0.0, allowed="a standard deviation in SI units >= 0"
            )
        meas = self.measurement
        if isinstance(meas, Mapping) or meas is None:
            meas = MeasurementModel.from_dict(meas)
        if not isinstance(meas, MeasurementModel):
            raise InputError(
                f"expected measurement settings, got {checks.describe(meas)}", field="measurement"
            )
        if clean:
            # the old top-level noise: white noise per channel, now part of the measurement model
            if meas.noise:
                raise InputError(
                    "noise is given both at the top level and in measurement",
                    field="noise",
                    allowed="one of them: measurement.noise (the top-level noise is the old form)",
                )
            try:
                meas = dataclasses.replace(meas, noise=clean)
            except InputError as exc:  # name the field as the file has it
                field = (exc.field or "").replace("measurement.noise", "noise", 1)
                raise InputError(exc.problem, field=field, allowed=exc.allowed) from None
        set_("noise", {})
        set_("measurement", meas)
        meas.check_rate(self.dt)

        overrides = checks.mapping(self.coefficient_overrides, "coefficient_overrides")
        from ..model.dynamics import ADDED_MASS_BY_NAME

        known = tuple(TERM_BY_NAME) + tuple(ADDED_MASS_BY_NAME)
        clean_o: dict[str, float] = {}
        for key, value in overrides.items():
            if key not in known:
                raise InputError(
                    f"unknown coefficient name {checks.shown(str(key))}",
                    field=f"coefficient_overrides.{key}",
                    allowed=", ".join(known),
                )
            clean_o[key] = checks.number(
                value, f"coefficient_overrides.{key}", allowed="a prime coefficient value"
            )
        set_("coefficient_overrides", clean_o)

        if not isinstance(self.logs, LogDefaults):
            set_("logs", LogDefaults.from_dict(self.logs))
        for group in ("training", "validation"):
            items = getattr(self, group)
            if isinstance(items, (str, Mapping)) or not isinstance(items, Sequence):
                raise InputError(
                    f"expected a list of maneuvers, got {checks.describe(items)}",
                    field=group,
                    allowed="a list of maneuvers (type: ...)",
                )
            items = tuple(items)
            for k, m in enumerate(items):
                where = f"{group}[{k}]"
                if isinstance(m, LogEntry):
                    # checked when it was made; the file is checked with the vehicle
                    items = items[:k] + (m.resolved_in(self.base_dir, self.logs),) + items[k + 1 :]
                    continue
                if not isinstance(m, Maneuver):
                    raise InputError(
                        f"expected a maneuver, got {checks.describe(m)}",
                        field=where,
                        allowed=", ".join(MANEUVER_TYPES) + ", log",
                    )
                try:
                    _check_maneuver_types(m)
                    maneuver_static_check(m)
                except InputError as exc:
                    raise exc.with_context(field_prefix=where) from None
            set_(group, items)
        if not self.training:
            raise InputError(
                "no training maneuver", field="training", allowed="a list of at least one maneuver"
            )

        ident = self.identification
        if not isinstance(ident, IdentificationSettings):
            raise InputError(
                f"expected identification settings, got {checks.describe(ident)}", field="identification"
            )
        if ident.derivatives in ("savgol", "auto"):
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
                        f"a window of {window:g} s is more than a twentieth of training[{k}] "
                        f"({shortest:g} s)",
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
        :func:`auvtui.ident.identify.resolve_refine` decides on the records: their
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


def session_from_dict(data: Any, *, base_dir: Path | None = None, source: Path | None = None) -> Session:  # noqa: C901 - to be split below complexity 20
    """Build a session from a parsed session file. Errors name the dotted field
    (no file or line: :func:`auvtui.sessions.files.load_session` adds those)."""
    if not isinstance(data, Mapping):
        raise InputError(
            f"the top level is {checks.describe(data) if data is not None else 'empty'}, not a mapping",
            field="(top level)",
            allowed="a mapping with version: 1 and the session keys",
        )
    checks.check_keys(data, _TOP_KEYS, None)
    if "version" not in data:
        raise InputError("missing field", field="version", allowed=f"version: {SESSION_VERSION}")
    version = data["version"]
    if isinstance(version, bool) or version != SESSION_VERSION or not isinstance(version, int):
        raise InputError(
            f"unsupported session version {checks.shown(version)}",
            field="version",
            allowed=str(SESSION_VERSION),
        )

    kwargs: dict[str, Any] = {}
    for key in ("name", "description", "vehicle", "dt", "seed"):
        if key in data:
            kwargs[key] = data[key]
    if "description" in kwargs and kwargs["description"] is None:
        kwargs["description"] = ""
    has_kn = data.get("speed_kn") is not None
    has_ms = data.get("speed_m_s") is not None
    if has_kn and has_ms:
        raise InputError(
            "both speed_kn and speed_m_s are given",
            field="speed_m_s",
            allowed="exactly one of speed_kn, speed_m_s",
        )
    if has_ms:
        kwargs["speed_kn"] = None
        kwargs["speed_m_s"] = data["speed_m_s"]
    elif has_kn:
        kwargs["speed_kn"] = data["speed_kn"]
    if "noise" in data:
        kwargs["noise"] = {} if data["noise"] is None else checks.mapping(data["noise"], "noise")
    if "measurement" in data:
        kwargs["measurement"] = MeasurementModel.from_dict(data["measurement"])
    if "coefficient_overrides" in data:
        raw = data["coefficient_overrides"]
        kwargs["coefficient_overrides"] = {} if raw is None else checks.mapping(raw, "coefficient_overrides")

    for group in ("training", "validation"):
        if group not in data:
            continue
        items = data[group]
        if items is None and group == "validation":
            items = []
        if not isinstance(items, list):
            raise InputError(
                f"expected a list of maneuvers, got {checks.describe(items)}",
                field=group,
                allowed="a list of maneuvers (type: " + ", ".join(MANEUVER_TYPES) + ", log)",
            )
        maneuvers: list[Maneuver | LogEntry] = []
        for k, item in enumerate(items):
            try:
                if isinstance(item, Mapping) and item.get("type") == "log":
                    maneuvers.append(LogEntry.from_dict(item))
                    continue
                m = maneuver_from_dict(item)
                _check_maneuver_types(m)
            except InputError as exc:
                raise exc.with_context(field_prefix=f"{group}[{k}]") from None
            maneuvers.append(m)
        kwargs[group] = tuple(maneuvers)

    if "logs" in data:
        kwargs["logs"] = LogDefaults.from_dict(data["logs"])
    if "identification" in data:
        try:
            kwargs["identification"] = IdentificationSettings.from_dict(data["identification"])
        except InputError as exc:
            raise exc.with_context(field_prefix="identification") from None
    return Session(base_dir=base_dir, source=source, **kwargs)
