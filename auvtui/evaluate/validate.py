"""Validation: re-simulate maneuvers with the identified model and compare.

For each validation maneuver both models are simulated (in one compiled batch)
and compared by fit % (NRMSE, MATLAB ``compare`` style: 100 is perfect) on the
heading psi, yaw rate r, sway velocity v, roll rate p and the x-y track, plus
pitch theta and heave w for vertical maneuvers; and by the ITTC figures of the
maneuver (zigzag overshoots and times, turning-circle advance, transfer,
diameters) of both models side by side.

A measured log is judged twice: by the whole-log replay from its initial state, and by
*windowed* replays (:func:`windowed_replay`): the log cut into windows of
:data:`VALIDATION_WINDOW_S`, each flown from the measured state at its start, so that a
long or closed-loop log (an autopilot run) also says how well the model predicts the next
20 s, not only whether a small error grows over 150 s of open-loop flight.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..data.record import measured_instants, sampled_at
from ..errors import SimulationError
from ..model.maneuvers import Maneuver, TurningCircle, VerticalZigzag, Zigzag
from ..model.vehicle import Vehicle
from ..progress import ProgressCallback
from ..sim.simulate import SimResult, simulate_many
from .ittc import fit_percent, track_fit_percent, turning_figures, zigzag_figures

if TYPE_CHECKING:  # pragma: no cover
    from ..data.record import Record

FIT_SIGNALS = ("psi", "r", "v", "p", "theta", "w")


def ittc_figures(result: SimResult) -> dict:
    """The ITTC figures of a run, by maneuver type ({} for other maneuvers)."""
    m = result.maneuver
    if isinstance(m, VerticalZigzag):
        return zigzag_figures(result.t, result["theta"], result[f"cmd_{m.plane}"], m.switch).as_dict()
    if isinstance(m, Zigzag):
        return zigzag_figures(result.t, result["psi"], result["cmd_rudder"], m.switch).as_dict()
    if isinstance(m, TurningCircle):
        return turning_figures(
            result.t,
            result["x"],
            result["y"],
            result["psi"],
            result["r"],
            result["v"],
            result.speed,
            result["cmd_rudder"],
            result.L,
        ).as_dict()
    return {}


def fit_table(reference: SimResult, other: SimResult) -> dict[str, float]:
    out = {name: fit_percent(reference[name], other[name]) for name in FIT_SIGNALS}
    out["track"] = track_fit_percent(reference["x"], reference["y"], other["x"], other["y"])
    return out


@dataclass
class ValidationResult:
    """One validation entry. For a simulated maneuver ``reference`` is the reference
    model's run and ``fit_pct`` compares the identified model with it. For a log
    (``measured``) ``reference`` is the measured Record, ``identified`` and ``prior``
    are the two models replayed on its inputs, and ``fit_pct`` / ``fit_prior_pct``
    compare each with the measurement."""

    maneuver: str
    reference: SimResult | Record
    identified: SimResult | Record | None
    fit_pct: dict[str, float] = field(default_factory=dict)
    ittc_reference: dict = field(default_factory=dict)
    ittc_identified: dict = field(default_factory=dict)
    error: str | None = None
    measured: bool = False
    prior: Record | None = None
    fit_prior_pct: dict[str, float] = field(default_factory=dict)
    prior_error: str | None = None
    quiet: tuple[str, ...] = ()  # measured channels that hardly move: their fit % says nothing
    # windowed replays of a log (each window from its measured state): fit % of both models,
    # the window length, and how many windows diverged (their samples count as the mean)
    window_s: float | None = None
    fit_window_pct: dict[str, float] = field(default_factory=dict)
    fit_prior_window_pct: dict[str, float] = field(default_factory=dict)
    windows: int = 0
    windows_diverged: int = 0
    windows_prior_diverged: int = 0

    @property
    def diverged(self) -> bool:
        """The identified model diverged on this entry (whole-log replay or simulation)."""
        return self.error is not None


def compare_models(
    reference_vehicle: Vehicle,
    identified_vehicle: Vehicle,
    maneuvers: Sequence[Maneuver],
    speed: float,
    dt: float,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
) -> list[ValidationResult]:
    """Simulate every maneuver with both models and compare them.

    Both models follow the command program built for the reference vehicle: the
    same deflections at the same times (a zigzag still switches on each model's
    own heading). A model whose control derivative has the wrong sign therefore
    turns the wrong way and shows it, instead of being handed the mirrored
    rudder its own sign would ask for."""
    programs = [m.program(reference_vehicle) for m in maneuvers]
    runs = [(reference_vehicle, m, speed, p) for m, p in zip(maneuvers, programs)] + [
        (identified_vehicle, m, speed, p) for m, p in zip(maneuvers, programs)
    ]
    sims = simulate_many(runs, dt=dt, progress=progress, cancel=cancel, errors="return")
    ref_runs, id_runs = sims[: len(maneuvers)], sims[len(maneuvers) :]
    out = []
    for m, ref, ident in zip(maneuvers, ref_runs, id_runs):
        if isinstance(ref, SimulationError):
            raise ref  # the reference model itself cannot do this maneuver
        if isinstance(ident, SimulationError):
            out.append(
                ValidationResult(
                    m.label(), ref, None, ittc_reference=ittc_figures(ref), error=f"identified model: {ident}"
                )
            )
            continue
        out.append(
            ValidationResult(
                m.label(), ref, ident, fit_table(ref, ident), ittc_figures(ref), ittc_figures(ident)
            )
        )
    return out


# ---- against a measured log ------------------------------------------------------------

#: samples over which the start of a measured log is fitted (a line per channel), so the
#: replay does not start from one noisy sample
START_FIT_S = 0.5


def measured_initial_state(record: Record) -> np.ndarray:
    """The 11 rigid-body states at the record's first instant: for a measured record
    the value at t[0] of a straight line fitted over its first :data:`START_FIT_S`
    (at least 5 samples), for a simulated one the first sample. Channels not logged
    (NaN) start at 0."""
    x0 = record.initial_state()
    if not record.is_measured:
        return x0
    m = min(record.n, max(5, int(round(START_FIT_S / record.dt)) + 1))
    if m < 3:
        return x0
    tt = record.t[:m] - record.t[0]
    for i in range(record.states.shape[1]):
        col = record.states[:m, i]
        if np.all(np.isfinite(col)):
            slope, intercept = np.polyfit(tt, col, 1)
            x0[i] = intercept
    return x0


def _at(mask: np.ndarray | None, *arrays: np.ndarray) -> list[np.ndarray]:
    return [np.asarray(a) if mask is None else np.asarray(a)[mask] for a in arrays]


def channel_fit_percent(measured: Record, name: str, yhat: np.ndarray) -> float:
    """Fit % of ``yhat`` (on the record's grid) against the measured channel ``name``, at the
    channel's own samples when a multi-rate log sampled it more slowly than its grid
    (:func:`auvtui.data.record.sampled_at`), else at every sample."""
    return fit_percent(*_at(sampled_at(measured, name), measured[name], yhat))


def log_fit_table(measured: Record, model: Record) -> dict[str, float]:
    """Fit % of ``model`` against the measured channels: psi, r, v, p, theta, w where the
    log has them, and the x-y track when it has x and y. A channel a multi-rate log sampled
    more slowly than its grid is compared at its own samples only
    (:func:`auvtui.data.record.sampled_at`), the track where x and y were both sampled."""
    out: dict[str, float] = {}
    for name in FIT_SIGNALS:
        if measured.has(name) and np.all(np.isfinite(measured[name])):
            out[name] = channel_fit_percent(measured, name, model[name])
    if model.meta.get("surge") == "flown":  # a 6-DOF replay flew u: how well it did
        out["u"] = channel_fit_percent(measured, "u", model["u"])
    if (
        measured.has("x")
        and measured.has("y")
        and np.all(np.isfinite(measured["x"]))
        and np.all(np.isfinite(measured["y"]))
    ):
        at = _at(measured_instants(measured, "x", "y"), measured["x"], measured["y"], model["x"], model["y"])
        out["track"] = track_fit_percent(*at)
    return out


#: a measured channel whose spread is below this many noise sigmas hardly moves: the fit %
#: of a model against it measures the noise, not the model (a huge negative number)
QUIET_SIGMAS = 3.0


def quiet_channels(record: Record) -> tuple[str, ...]:
    """The fitted channels of a measured record whose spread (standard deviation) is below
    :data:`QUIET_SIGMAS` times their noise (the log's, else estimated from the record)."""
    from ..data.conditioning import logged_sigma, noise_sigma

    out = []
    for name in FIT_SIGNALS:
        if not record.has(name):
            continue
        y = np.asarray(record[name], dtype=float)
        mask = sampled_at(record, name)
        if mask is not None:
            y = y[mask]
        if not np.all(np.isfinite(y)) or y.size < 5:
            continue
        logged = logged_sigma(record, name)
        sigma = logged[0] if logged else noise_sigma(y)
        if sigma > 0 and float(np.std(y)) < QUIET_SIGMAS * sigma:
            out.append(name)
    return tuple(out)


#: windowed validation: window length (s); logs shorter than 1.5 windows get none
VALIDATION_WINDOW_S = 20.0


def window_starts(n: int, dt: float, window_s: float) -> list[int]:
    """Sample indices where the windows of ``window_s`` start (the last one takes a tail
    shorter than half a window); [] when the record is shorter than 1.5 windows."""
    m = max(int(round(window_s / dt)), 10)
    if n < 1.5 * m:
        return []
    starts = list(range(0, n - 1, m))
    if len(starts) > 1 and n - starts[-1] < m // 2:
        starts.pop()
    return starts


def windowed_replay(
    vehicle: Vehicle, record: Record, window_s: float = VALIDATION_WINDOW_S, surge: bool = False
) -> tuple[Record | None, int, int]:
    """``vehicle`` flown on ``record`` window by window, each window from the measured state
    at its start (:func:`measured_initial_state` of the window): (the concatenated flight as
    a Record on the log's grid, windows, windows that diverged). The samples of a diverged
    window from its divergence on are the measured mean (a prediction of no skill: they
    count as fit 0 %). With ``surge`` the windows fly u as well (from the measured u at their
    start). None when the log is shorter than 1.5 windows."""
    from ..sim.replay import replay

    starts = window_starts(record.n, record.dt, window_s)
    if not starts:
        return None, 0, 0
    X = np.empty_like(record.states, dtype=float)
    U = np.array(record.u, dtype=float)
    diverged = 0
    bounds = starts[1:] + [record.n]
    for s, e in zip(starts, bounds):
        sub = record.slice(s, e)
        run = replay(vehicle, sub, measured_initial_state(sub), errors="return", surge=surge)
        status = run.meta.get("status")
        seg = np.array(run.states, dtype=float)
        useg = np.array(run.u, dtype=float)
        if status is not None and not status.ok:
            diverged += 1
            bad = ~np.isfinite(seg)
            mean = np.nanmean(np.asarray(record.states, dtype=float), axis=0)
            seg[bad] = np.broadcast_to(mean, seg.shape)[bad]
            useg[~np.isfinite(useg)] = float(np.mean(record.u))
        X[s:e] = seg
        U[s:e] = useg
    out = dataclasses.replace(
        record,
        label=f"{record.label} ({vehicle.name}, {window_s:g} s windows)",
        states=X,
        u=U,
        vehicle=vehicle.name,
        accelerations=None,
        source="simulated",
        present=frozenset(record.present) | {"x", "y", "z"},
    )
    return out, len(starts), diverged


def flies_surge(vehicle: Vehicle, record: Record) -> bool:
    """Whether ``vehicle`` has a surge model for this record: drag X_uu and the thrust the
    record can drive (X_nn or X_un from its rpm channel, else a constant X_T)."""
    c = vehicle.coefficients
    thrust = ("X_nn", "X_un") if getattr(record, "rpm", None) is not None else ("X_T",)
    return c.get("X_uu", 0.0) != 0.0 and any(c.get(k, 0.0) != 0.0 for k in thrust)


def validate_log(
    prior: Vehicle,
    identified: Vehicle,
    record: Record,
    surge: bool = False,
    window_s: float | None = VALIDATION_WINDOW_S,
) -> ValidationResult:
    """Fly the identified and the prior model from the log's initial state with the log's
    own surge u(t) and deflections (:func:`auvtui.sim.replay.replay`) and compare both with
    the measured channels. With ``surge`` (a 6-DOF identification) the identified model flies
    u itself (and u is compared); so does the prior when it has a surge model for the log
    (:func:`flies_surge`), else it keeps the logged u. A model that diverges gets an error
    note instead of fits. With ``window_s`` both are also flown in windows from the measured
    state (:func:`windowed_replay`) and compared alike."""
    from ..sim.replay import replay

    x0 = measured_initial_state(record)
    runs = {}
    try:
        for key, vehicle in (("identified", identified), ("prior", prior)):
            fly_u = surge and (key == "identified" or flies_surge(vehicle, record))
            runs[key] = replay(
                vehicle, record, x0, label=f"{record.label} ({key})", errors="return", surge=fly_u
            )
    except SimulationError as exc:  # inputs no model can be flown on (surge <= 0): a result
        return ValidationResult(
            record.label, record, None, measured=True, error=str(exc), prior_error=str(exc)
        )
    out = ValidationResult(
        record.label,
        record,
        runs["identified"],
        measured=True,
        prior=runs["prior"],
        quiet=quiet_channels(record),
    )
    for key in ("identified", "prior"):
        status = runs[key].meta.get("status")
        if status is not None and not status.ok:
            message = f"{key} model: {status.message()}"
            if key == "identified":
                out.error = message
            else:
                out.prior_error = message
            continue
        fits = log_fit_table(record, runs[key])
        if key == "identified":
            out.fit_pct = fits
        else:
            out.fit_prior_pct = fits
    if window_s:
        for key, vehicle in (("identified", identified), ("prior", prior)):
            fly_u = surge and (key == "identified" or flies_surge(vehicle, record))
            flown, n, bad = windowed_replay(vehicle, record, window_s, fly_u)
            if flown is None:
                break
            out.window_s, out.windows = float(window_s), n
            if key == "identified":
                out.fit_window_pct, out.windows_diverged = log_fit_table(record, flown), bad
            else:
                out.fit_prior_window_pct, out.windows_prior_diverged = log_fit_table(record, flown), bad
    return out
