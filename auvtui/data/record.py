"""One kind of data for everything after the data source: :class:`Record`.

A session entry is either a simulated maneuver or a measured log. Both become a
``Record`` before identification, output-error refinement or validation see
them, so none of those cares where the data came from::

    session entry -> SimResult (simulated) or log file -> Record -> identification
                                                                 -> refinement / validation

A Record holds samples on a uniform time grid (``t[0]`` may be non-zero, e.g. a
trimmed log): the surge speed u(t), the rigid-body states of
:data:`RECORD_STATES` in SI (angles in rad, psi unwrapped), the actual control
deflections, and optionally measured accelerations. A channel that was not
logged (often x, y, z) is a NaN column and is absent from :attr:`Record.present`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ..model.dynamics import ACCELERATIONS, STATES, SURFACES

if TYPE_CHECKING:  # pragma: no cover
    from ..model.maneuvers import Maneuver

#: ``Record.meta`` keys of a record whose deflections were moved in time
#: (:func:`auvtui.data.compat.shift_channels`): the deflections as logged (n, 3) and each moved
#: channel's delay (s), from which the servo reconstruction reads the path at the shifted instants
LOGGED_DEFLECTIONS = "logged_deflections"
DEFLECTION_DELAYS = "deflection_delays"
#: ``Record.meta`` key of a multi-rate log: channel -> (n,) bool, the grid instants at which the
#: channel was sampled (a channel logged more slowly than the grid, interpolated between its
#: own samples); a channel not named there was measured at every grid instant
SAMPLED_AT = "sampled_at"


class SimulatedRun(Protocol):
    """What :meth:`Record.from_sim` reads of a simulated run (a
    :class:`auvtui.sim.simulate.SimResult`, which sits a layer above this module)."""

    label: str
    t: np.ndarray
    dt: float
    states: np.ndarray
    L: float
    vehicle: str
    maneuver: Maneuver | None
    noise: Mapping[str, float]

    @property
    def accelerations(self) -> np.ndarray | None: ...
    @property
    def commands(self) -> np.ndarray | None: ...

    def __getitem__(self, name: str) -> np.ndarray: ...


#: the rigid-body states a Record holds, in column order (the simulator's first 11)
RECORD_STATES: tuple[str, ...] = STATES[:11]
RECORD_INDEX = {name: i for i, name in enumerate(RECORD_STATES)}
#: the actual deflections, in column order
DEFLECTIONS: tuple[str, ...] = ("dr", "ds", "db")
#: every channel name a Record answers to (and ``rpm`` when it was logged)
CHANNELS: tuple[str, ...] = ("t", "u") + RECORD_STATES + DEFLECTIONS + ACCELERATIONS


@dataclass
class Record:
    """Samples of one run (simulated) or one log segment (measured), SI units.

    ``states`` is (n, 11) with columns :data:`RECORD_STATES`; ``deflections`` is
    (n, 3) dr, ds, db; ``accelerations`` is (n, 5) v_dot .. r_dot or ``None``;
    ``commands`` (n, 3), when known (simulated runs), are the commanded
    deflections; ``rpm`` (n,), when logged, the propeller speed in rev/min. ``present`` names the channels really there (logged or
    simulated); ``meta`` carries what the source knows (file, rate, gaps,
    segment, units read, noise ...)."""

    label: str
    t: np.ndarray
    dt: float
    u: np.ndarray
    states: np.ndarray
    deflections: np.ndarray
    L: float
    vehicle: str
    accelerations: np.ndarray | None = None
    source: str = "simulated"
    present: frozenset[str] = frozenset(CHANNELS)
    meta: dict[str, Any] = field(default_factory=dict)
    commands: np.ndarray | None = None
    maneuver: Maneuver | None = None
    rpm: np.ndarray | None = None  # propeller speed (rev/min), when logged

    def __post_init__(self) -> None:
        n = len(self.t)
        shapes = {
            "u": (self.u, (n,)),
            "states": (self.states, (n, len(RECORD_STATES))),
            "deflections": (self.deflections, (n, 3)),
        }
        if self.accelerations is not None:
            shapes["accelerations"] = (self.accelerations, (n, 5))
        if self.commands is not None:
            shapes["commands"] = (self.commands, (n, 3))
        if self.rpm is not None:
            shapes["rpm"] = (self.rpm, (n,))
        for name, (array, shape) in shapes.items():
            if np.shape(array) != shape:
                raise ValueError(
                    f"Record {self.label!r}: {name} has shape {np.shape(array)}, expected {shape}"
                )

    @property
    def n(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.n else 0.0

    @property
    def speed(self) -> float:
        """The mean surge speed (m/s): the prime reference speed of the record."""
        return float(np.mean(self.u))

    @property
    def is_measured(self) -> bool:
        """True for data that went through a sensor (:func:`is_measured`): a log, or a
        simulated run whose measurement model changes the values."""
        return is_measured(self)

    @property
    def is_log(self) -> bool:
        """True for a measured log (the vehicle it is identified against is a prior, not
        the truth the data came from)."""
        return self.source != "simulated"

    def has(self, name: str) -> bool:
        return name in self.present

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        if name == "u":
            return self.u
        if name in RECORD_INDEX:
            return self.states[:, RECORD_INDEX[name]]
        if name in DEFLECTIONS:
            return self.deflections[:, DEFLECTIONS.index(name)]
        if name in ACCELERATIONS:
            if self.accelerations is None:
                raise KeyError(f"{name} (this record has no measured accelerations)")
            return self.accelerations[:, ACCELERATIONS.index(name)]
        if name == "rpm":
            if self.rpm is None:
                raise KeyError("rpm (this record has no propeller speed)")
            return self.rpm
        if name.startswith("cmd_") and name[4:] in SURFACES:
            if self.commands is None:
                raise KeyError(f"{name} (this record has no commands)")
            return self.commands[:, SURFACES.index(name[4:])]
        raise KeyError(name)

    def initial_state(self) -> np.ndarray:
        """The first sample's 11 states, with channels not logged (NaN) set to 0."""
        x0 = self.states[0].astype(float).copy()
        x0[~np.isfinite(x0)] = 0.0
        return x0

    def slice(self, start: int, stop: int, label: str | None = None) -> Record:
        """Samples ``start:stop`` as a Record of their own (e.g. a shooting window)."""

        def cut(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[start:stop].copy()

        meta = dict(self.meta)
        if LOGGED_DEFLECTIONS in meta:
            meta[LOGGED_DEFLECTIONS] = cut(meta[LOGGED_DEFLECTIONS])
        if SAMPLED_AT in meta:
            meta[SAMPLED_AT] = {ch: m[start:stop].copy() for ch, m in meta[SAMPLED_AT].items()}

        return replace(
            self,
            label=label or self.label,
            t=self.t[start:stop].copy(),
            u=self.u[start:stop].copy(),
            states=self.states[start:stop].copy(),
            deflections=self.deflections[start:stop].copy(),
            accelerations=cut(self.accelerations),
            commands=cut(self.commands),
            rpm=cut(self.rpm),
            meta=meta,
        )

    @classmethod
    def from_sim(cls, result: SimulatedRun) -> Record:
        """A simulated run as a Record: its surge (constant, or as measured), its accelerations, the
        commands and the maneuver kept (validation's ITTC figures need them). A run through a
        measurement model keeps what :func:`is_measured` needs in ``meta``: ``measured`` (the
        model's ``is_noisy``: it changes the values), ``measurement`` (its description) and
        ``rate_hz``; the white-noise levels are in ``meta["noise"]``."""
        X = result.states
        meta: dict[str, Any] = {}
        if result.noise:
            meta["noise"] = dict(result.noise)
        model = getattr(result, "measurement", None)
        if model is not None:
            meta.update(
                {
                    "measured": bool(model.is_noisy),
                    "measurement": model.describe(),
                    "rate_hz": 1.0 / result.dt,
                }
            )
        return cls(
            label=result.label,
            t=result.t,
            dt=result.dt,
            u=np.array(result["u"], dtype=float),
            states=X[:, : len(RECORD_STATES)],
            deflections=X[:, len(RECORD_STATES) : len(RECORD_STATES) + 3],
            L=result.L,
            vehicle=result.vehicle,
            accelerations=result.accelerations,
            commands=result.commands,
            maneuver=result.maneuver,
            meta=meta,
        )


def sampled_at(record: Any, name: str) -> np.ndarray | None:
    """The grid instants (a bool array over the record's samples) at which channel ``name`` was
    measured, for a channel a multi-rate log sampled more slowly than its grid (the values
    between are interpolated, no measurements); None when every instant is a measurement
    (a single-rate log, a simulated run, a channel at the grid's rate or faster)."""
    masks = (getattr(record, "meta", None) or {}).get(SAMPLED_AT) or {}
    mask = masks.get(name)
    return None if mask is None else np.asarray(mask, dtype=bool)


def measured_instants(record: Any, *names: str) -> np.ndarray | None:
    """The instants at which all of ``names`` were measured (:func:`sampled_at` of each,
    combined); None when that is every instant."""
    out = None
    for name in names:
        mask = sampled_at(record, name)
        if mask is not None:
            out = mask.copy() if out is None else out & mask
    return out


#: what identification reads by channel name (``run["v"]``): a Record or a simulated run
AnyRecord = Record | SimulatedRun


def is_measured(data: Any) -> bool:
    """The one answer to "is this measured data" (``auto`` derivatives and despiking,
    ``refine: auto``, a validation log's start state): True for data that went through a
    sensor, i.e. a log, or a simulated run whose measurement model changes the values at all
    (:attr:`auvtui.sim.measurement.MeasurementModel.is_noisy`: white noise, bias, drift,
    quantization, latency or outliers; a change of the logging rate alone is not). ``data``
    is a :class:`Record` or a :class:`~auvtui.sim.simulate.SimResult`; the session-level answer,
    :attr:`auvtui.sessions.session.Session.refines_training`, follows the same rule."""
    model = getattr(data, "measurement", None)
    if model is not None:
        return bool(model.is_noisy)
    if getattr(data, "source", "simulated") != "simulated":
        return True
    meta = getattr(data, "meta", None) or {}
    if "measured" in meta:
        return bool(meta["measured"])
    # a run logged with white noise but no model (the old ``noise:`` mapping)
    return bool(meta.get("noise") or getattr(data, "noise", None))
