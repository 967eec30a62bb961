"""Maneuver design: which maneuver to fly next so that the coefficients' 95 % intervals
shrink most (sequential optimal input design from the information matrix).

The output-error refinement (:mod:`auvtui.ident.refine`) fits the coefficients theta by
weighted least squares on the outputs; near its optimum the information the data hold
about theta is M = J^T J, J the weighted, start-state-projected Jacobian of the residual
rows (:class:`auvtui.ident.refine.problem.Problem`), and the covariance is about M^-1.
A maneuver not yet flown adds its own J_c^T J_c, computed the same way on its flight
with the identified model, logged at the data's rate with the data's sensor noise (the
sigma_c weights): the information is additive, so the covariance after flying it is
(M + J_c^T J_c)^-1 without any data of it.

* parameters: every coefficient the identification considered (the refinement's free
  ones and those the data did not excite, the latter with a weak prior of
  :data:`PRIOR_SD_FACTOR` x their prior value, so a maneuver that excites them scores);
* intervals: as the refinement reports them: a coefficient whose predicted interval
  includes zero or is wider than its value is put at the prior (its interval that of the
  full fit), the others' from the information of the kept set (:func:`predicted_stderr`);
* criteria: D-optimal ``log det(M + M_c) - log det(M)`` (every coefficient), or
  A-optimal on ``focus`` (the mean of after / before variance of the named coefficients);
* the widths before and after are both predicted at the identified model (the reported
  ones now were computed at the fit's own values, which for a poorly determined
  coefficient can be far from the model's);
* limits: every candidate is flown with the identified model and refused when it leaves
  the depth band, the pitch limit or the deflection and rate limits (:class:`DesignLimits`);
* :func:`greedy_sequence`: the best next k maneuvers within a time budget, each scored
  given the information of those before it.

Scoring many candidates is heavy: :func:`candidate_information` takes a map-like
callable (``map``, a ``concurrent.futures`` executor's ``map``) over chunks of candidates.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..data.record import Record
from ..errors import InputError
from ..ident.refine.blas import single_threaded_blas
from ..ident.refine.options import RefineOptions, block_samples
from ..ident.refine.problem import Problem
from ..ident.refine.pruning import backward_prune
from ..ident.refine.windows import make_windows
from ..ident.uncertainty import Z95
from ..model.dynamics import STATE_INDEX, SURFACES
from ..model.maneuvers import (
    Maneuver,
    Multisine,
    Step211,
    Step3211,
    TurningCircle,
    VerticalZigzag,
    Zigzag,
)
from ..model.vehicle import Vehicle
from ..sim.measurement import MeasurementModel, measure
from ..sim.simulate import SimResult, simulate_many

if TYPE_CHECKING:  # pragma: no cover
    from ..ident.identify import Identification

PRIOR_SD_FACTOR = 10.0  # weak prior on coefficients the data did not excite: sd = 10 x max(|value|, floor)
PRIOR_FLOOR = 1e-3  # prime
CHUNK = 8  # candidates per information job

MapLike = Callable[..., Iterable[Any]]


@dataclass(frozen=True)
class DesignLimits:
    """What a suggested maneuver may do: deflection (deg, None = the vehicle's limit),
    deflection rate (deg/s, None = the vehicle's servo rate), the peak depth change
    (m) and pitch (deg) of its flight, and its duration (s)."""

    max_deflection_deg: float | None = None
    max_rate_deg_s: float | None = None
    depth_band_m: float = 10.0
    max_pitch_deg: float = 20.0
    duration_s: float = 100.0

    def deflection(self, vehicle: Vehicle, surface: str) -> float:
        lim = vehicle.limits[surface].max_deg
        return lim if self.max_deflection_deg is None else min(lim, self.max_deflection_deg)

    def rate(self, vehicle: Vehicle, surface: str) -> float:
        lim = vehicle.limits[surface].rate_deg_s
        return lim if self.max_rate_deg_s is None else min(lim, self.max_rate_deg_s)


@dataclass
class Flight:
    """A candidate flown with the identified model: the record as it would be logged
    (noise-free, at the data's rate), its peaks and whether it keeps the limits."""

    maneuver: Maneuver
    record: Record | None
    depth_change_m: float
    pitch_deg: float
    deflection_deg: float
    rate_deg_s: float
    violations: tuple[str, ...]
    t: np.ndarray | None = field(default=None, repr=False)  # simulation grid (s)
    commands: np.ndarray | None = field(default=None, repr=False)  # (n, 3) commanded dr, ds, db (rad)

    @property
    def ok(self) -> bool:
        return self.record is not None and not self.violations


@dataclass
class Suggestion:
    """One scored candidate: the predicted standard errors after flying it (prime, per
    coefficient), its D gain and A ratio (mean after / before variance over the focus, or
    every coefficient), the median after / before width ratio over the basis' ``judged``."""

    maneuver: Maneuver
    flight: Flight
    stderr_after: dict[str, float]
    d_gain: float
    a_ratio: float
    median_ratio: float
    information: np.ndarray = field(repr=False)

    @property
    def duration_s(self) -> float:
        return self.maneuver.duration_s


@dataclass
class DesignBasis:
    """What the data flown so far tell: the parameters, the linearisation point (the
    identified model), the information of the data, the reported standard errors, the
    noise and rate the new maneuvers are logged with."""

    vehicle: Vehicle  # the identified model
    names: tuple[str, ...]
    theta: np.ndarray
    information: np.ndarray  # of the data, with the weak prior on unexcited coefficients
    prior_information: np.ndarray
    stderr_now: dict[str, float]  # as reported (NaN: not refined)
    judged: tuple[str, ...]  # the coefficients the median width ratio is taken over
    sigmas: dict[str, float]
    speed: float
    sim_dt: float
    rate_hz: float | None
    options: RefineOptions = RefineOptions()
    stderr_model_now: dict[str, float] = field(default_factory=dict)

    #: the coefficients the refinement put back at the prior on the data flown
    pruned_now: tuple[str, ...] = ()

    def predicted(self, information: np.ndarray) -> dict[str, float]:
        return predicted_stderr(information, self.names, self.theta)

    def now(self) -> dict[str, float]:
        """The standard errors of the data flown, the refinement's own pruning applied."""
        return predicted_stderr(self.information, self.names, self.theta, self.pruned_now)


def predicted_stderr(
    information: np.ndarray,
    names: Sequence[str],
    theta: np.ndarray,
    pruned: Collection[str] | None = None,
) -> dict[str, float]:
    """The standard errors the refinement would report with ``information``: the
    coefficients whose intervals (at the linearisation point) include zero or are wider
    than their values are put at the prior one at a time, as the refinement does
    (:func:`~auvtui.ident.refine.pruning.backward_prune`), and keep the full fit's standard
    error; the others' come from the information of the kept coefficients alone.
    ``pruned``: the coefficients put at the prior, when known (the refinement's own, for the
    data it fitted), instead of that rule."""
    full = np.sqrt(np.maximum(np.diag(_inverse(information)), 0.0))
    if pruned is None:

        def white(keep: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
            sub = information[np.ix_(keep, keep)]
            return np.sqrt(np.maximum(np.diag(_inverse(sub)), 0.0)), np.full(len(keep), Z95)

        pruned = backward_prune(theta, names, white)
    held = [k in pruned for k in names]
    keep = [j for j, p in enumerate(held) if not p]
    out = dict(zip(names, map(float, full)))
    if keep and len(keep) < len(names):
        sub = np.sqrt(np.maximum(np.diag(_inverse(information[np.ix_(keep, keep)])), 0.0))
        for j, s in zip(keep, sub):
            out[names[j]] = float(s)
    return out


def _inverse(M: np.ndarray) -> np.ndarray:
    d = np.sqrt(np.maximum(np.diag(M), 1e-300))
    return np.linalg.pinv(M / np.outer(d, d), rcond=1e-13, hermitian=True) / np.outer(d, d)


def _logdet(M: np.ndarray) -> float:
    d = np.sqrt(np.maximum(np.diag(M), 1e-300))
    sign, val = np.linalg.slogdet(M / np.outer(d, d))
    return float(val + 2.0 * np.sum(np.log(d))) if sign > 0 else -math.inf


def information_matrix(
    records: Sequence[Record],
    vehicle: Vehicle,
    names: Sequence[str],
    sigmas: Mapping[str, float],
    options: RefineOptions = RefineOptions(),
    correct_starts: bool = False,
) -> list[np.ndarray]:
    """J^T J of each record (one matrix per record) for the coefficients ``names`` at
    ``vehicle``'s values: the refinement's own Jacobian (start states projected out).
    ``correct_starts``: the window start states (smoothed from the records) first move by
    their least-squares correction at ``vehicle``, as the refinement's refit moves them: on
    noisy records the smoothed starts are off by the noise, and the Jacobian flown from
    them gave standard errors up to 1.7x those the refinement reports (heave and pitch at
    `medium`, 10 Hz); noise-free flights start where they are."""
    with single_threaded_blas():
        return _information(records, vehicle, names, sigmas, options, correct_starts)


def _information(
    records: Sequence[Record],
    vehicle: Vehicle,
    names: Sequence[str],
    sigmas: Mapping[str, float],
    options: RefineOptions,
    correct_starts: bool = False,
) -> list[np.ndarray]:
    clean = {c: 0.0 for c in ("u", "dr", "ds", "db")}  # the inputs as flown (no smoothing)
    per = [make_windows([r], sigmas, options, clean, vehicle) for r in records]
    windows = [w for ws in per for w in ws]
    owner = [k for k, ws in enumerate(per) for _ in ws]
    dt = min(r.dt for r in records)
    block = block_samples(options.block_s, dt)
    problem = Problem(vehicle, names, windows, options, None, None, (0.0, 1.0), "information", block)
    theta = np.array([float(vehicle.coefficients[k]) for k in names])
    problem.scale = np.maximum(np.abs(theta), 1e-8)
    problem.start_sensitivity(theta, update=correct_starts)
    J = problem.jacobian(theta)
    out = [np.zeros((len(names), len(names))) for _ in records]
    for w in range(len(windows)):
        Jw = J[problem.row_off[w] : problem.row_off[w + 1]]
        out[owner[w]] += Jw.T @ Jw
    return out


# ---- candidates ------------------------------------------------------------------


def _levels(limit: float, fractions: Sequence[float]) -> list[float]:
    return sorted({round(f * limit, 1) for f in fractions if f * limit >= 1.0})


def candidate_maneuvers(
    vehicle: Vehicle, limits: DesignLimits, duration_s: float | None = None
) -> list[Maneuver]:
    """The standard candidates of one duration: zigzags on the rudder at several
    amplitudes, turns both ways, vertical zigzags on the stern (and bow) planes, 3211s and
    211s on every surface, and multisines over several bands and amplitudes on the surfaces
    alone and together, each within ``limits``' deflection (docs/identification.md lists them)."""
    D = float(duration_s or limits.duration_s)
    has = [s for s in SURFACES if vehicle.limits[s].max_deg > 0 and _moment(vehicle, s)]
    out: list[Maneuver] = []
    if "rudder" in has:
        lim = limits.deflection(vehicle, "rudder")
        for a in _levels(lim, (0.33, 0.67, 1.0)):
            for first in ("starboard", "port"):
                out.append(Zigzag(amplitude_deg=a, switch_deg=a, first=first, duration_s=D))
            out.append(Zigzag(amplitude_deg=a, switch_deg=round(a / 2, 1), first="starboard", duration_s=D))
        for a in _levels(lim, (0.5, 1.0)):
            for side in ("starboard", "port"):
                out.append(TurningCircle(rudder_deg=a, side=side, duration_s=D))
    for plane in ("stern_plane", "bow_plane"):
        if plane not in has:
            continue
        lim = limits.deflection(vehicle, plane)
        levels = _levels(lim, (0.33, 0.67, 1.0))
        for a in levels:
            for sw in sorted({min(a, 0.5 * limits.max_pitch_deg), min(a, 0.25 * limits.max_pitch_deg)}):
                # dive first and rise first are mirror images: both only at the largest amplitude
                for first in ("dive", "rise") if a == levels[-1] else ("dive",):
                    out.append(
                        VerticalZigzag(
                            plane=plane, amplitude_deg=a, switch_deg=round(sw, 1), first=first, duration_s=D
                        )
                    )
    for s in has:
        lim = limits.deflection(vehicle, s)
        for cls in (Step3211, Step211):
            for a in _levels(lim, (0.5, 1.0)):
                for step in (1.0, 2.0, 3.0):
                    if 2.0 + sum(cls.pattern) * step <= D:
                        out.append(cls(surface=s, amplitude_deg=a, step_s=step, duration_s=D))
    return out + _multisines(vehicle, limits, has, D)


def _multisines(vehicle: Vehicle, limits: DesignLimits, has: Sequence[str], D: float) -> list[Maneuver]:
    """The multisine candidates: each surface alone, the first two and all together."""
    out: list[Maneuver] = []
    singles = [(s,) for s in has]
    together = ([tuple(has[:2])] if len(has) >= 2 else []) + ([tuple(has)] if len(has) > 2 else [])
    for groups, fracs, bands in (
        (singles, (0.5, 1.0), ((0.02, 0.2), (0.05, 0.6))),
        (together, (0.5, 0.75, 1.0), ((0.02, 0.2), (0.05, 0.4), (0.05, 0.6), (0.1, 0.8))),
    ):
        for group in groups:
            amps = tuple(limits.deflection(vehicle, s) for s in group)
            for frac in fracs:
                for band in bands:
                    try:
                        m = Multisine(
                            surfaces=group,
                            amplitude_deg=tuple(round(frac * a, 1) for a in amps),
                            band_hz=band,
                            duration_s=D,
                        )
                        m.design()
                    except InputError:
                        continue
                    out.append(m)
    return out


def _moment(vehicle: Vehicle, surface: str) -> bool:
    name = {"rudder": "N_dr", "stern_plane": "M_ds", "bow_plane": "M_db"}[surface]
    return vehicle.coefficients.get(name, 0.0) != 0.0


# ---- flights ---------------------------------------------------------------------


def fly_candidates(
    vehicle: Vehicle,
    maneuvers: Sequence[Maneuver],
    speed: float,
    sim_dt: float,
    rate_hz: float | None,
    limits: DesignLimits,
) -> list[Flight]:
    """Each maneuver flown with ``vehicle`` (noise-free, logged at ``rate_hz``), its
    peaks and the limits it breaks."""
    logger = MeasurementModel(preset="none", rate_hz=rate_hz)
    runs = simulate_many([(vehicle, m, speed) for m in maneuvers], dt=sim_dt, errors="return")
    out = []
    for m, run in zip(maneuvers, runs):
        if not isinstance(run, SimResult):
            out.append(Flight(m, None, math.nan, math.nan, math.nan, math.nan, (f"diverges: {run}",)))
            continue
        out.append(_flight(vehicle, m, run, logger, limits))
    return out


def _flight(
    vehicle: Vehicle, m: Maneuver, run: SimResult, logger: MeasurementModel, limits: DesignLimits
) -> Flight:
    z = run["z"]
    dz = float(np.max(np.abs(z - z[0])))
    pitch = float(np.degrees(np.max(np.abs(run["theta"]))))
    bad = []
    peak_defl, peak_rate = 0.0, 0.0
    for j, s in enumerate(SURFACES):
        d = run.states[:, STATE_INDEX[("dr", "ds", "db")[j]]]
        deg = float(np.degrees(np.max(np.abs(d))))
        rate = float(np.degrees(np.max(np.abs(np.diff(d)))) / run.dt) if len(d) > 1 else 0.0
        if deg > 0:
            peak_defl = max(peak_defl, deg)
            peak_rate = max(peak_rate, rate)
            if deg > limits.deflection(vehicle, s) + 1e-6:
                bad.append(f"{s} {deg:.1f} deg > {limits.deflection(vehicle, s):g}")
            if rate > limits.rate(vehicle, s) * 1.001 + 1e-6:
                bad.append(f"{s} rate {rate:.1f} deg/s > {limits.rate(vehicle, s):g}")
    if dz > limits.depth_band_m:
        bad.append(f"depth change {dz:.1f} m > {limits.depth_band_m:g}")
    if pitch > limits.max_pitch_deg:
        bad.append(f"pitch {pitch:.1f} deg > {limits.max_pitch_deg:g}")
    if m.duration_s > limits.duration_s + 1e-9:
        bad.append(f"duration {m.duration_s:g} s > {limits.duration_s:g}")
    rec = Record.from_sim(measure(run, logger) if logger.rate_hz else run)
    return Flight(m, rec, dz, pitch, peak_defl, peak_rate, tuple(bad), run.t, run.commands)


def command_csv_text(flight: Flight, vehicle_name: str = "") -> str:
    """The commanded deflections of a flight as a CSV command series ``t,dr,ds,db`` (s,
    rad, the vehicle's sign convention; zigzags as the identified model flies them: their
    reversals follow the heading or pitch and a real vehicle closes that loop itself)."""
    if flight.t is None or flight.commands is None:
        raise InputError(f"{flight.maneuver.label()} was not flown", field="maneuver")
    head = (
        f"# auvtui command series: {flight.maneuver.label()}"
        + (f" ({vehicle_name})" if vehicle_name else "")
        + "\n# commanded deflections in rad, vehicle sign convention; t in s\n"
    )
    rows = [f"{t:.10g},{c[0]:.10g},{c[1]:.10g},{c[2]:.10g}" for t, c in zip(flight.t, flight.commands)]
    return head + "t,dr,ds,db\n" + "\n".join(rows) + "\n"


# ---- information of the candidates -------------------------------------------------


def _chunk_information(job: tuple[Any, ...]) -> list[np.ndarray]:
    """J^T J of each record of one chunk (a top-level function: a process pool pickles it)."""
    records, vehicle, names, sigmas, options = job
    return information_matrix(records, vehicle, names, sigmas, options)


def candidate_information(
    basis: DesignBasis, flights: Sequence[Flight], map_fn: MapLike = map, chunk: int = CHUNK
) -> list[np.ndarray | None]:
    """The information matrix of each flight that keeps the limits (None for the others),
    chunks of ``chunk`` flights computed through ``map_fn`` (``map`` or an executor's)."""
    idx = [k for k, f in enumerate(flights) if f.ok]
    jobs = [
        (
            [flights[k].record for k in idx[i : i + chunk]],
            basis.vehicle,
            basis.names,
            basis.sigmas,
            basis.options,
        )
        for i in range(0, len(idx), chunk)
    ]
    out: list[np.ndarray | None] = [None] * len(flights)
    results = list(map_fn(_chunk_information, jobs))
    for i, mats in zip(range(0, len(idx), chunk), results):
        for k, M in zip(idx[i : i + chunk], mats):
            out[k] = M
    return out


# ---- scoring -----------------------------------------------------------------------


def score(
    basis: DesignBasis,
    flight: Flight,
    Mc: np.ndarray,
    base: np.ndarray | None = None,
    focus: Sequence[str] = (),
    before: Mapping[str, float] | None = None,
) -> Suggestion:
    """``flight`` scored given the information ``base`` (default: the data's; ``before``:
    its predicted standard errors, when known already)."""
    M0 = basis.information if base is None else base
    if before is None:
        before = basis.stderr_model_now if base is None and basis.stderr_model_now else basis.predicted(M0)
    after_model = basis.predicted(M0 + Mc)
    d_gain = _logdet(M0 + Mc) - _logdet(M0)
    after = after_model
    sel = [k for k in focus] or list(basis.names)
    a_ratio = float(np.mean([(after_model[k] / before[k]) ** 2 for k in sel if before[k] > 0]))
    judged = [k for k in basis.judged if before[k] > 0]
    med = float(np.median([after_model[k] / before[k] for k in judged])) if judged else math.nan
    return Suggestion(flight.maneuver, flight, after, d_gain, a_ratio, med, Mc)


def rank(suggestions: Sequence[Suggestion], focus: Sequence[str] = ()) -> list[Suggestion]:
    """Best first: A-optimal (smallest a_ratio) with a focus, else D-optimal (largest d_gain)."""
    if focus:
        return sorted(suggestions, key=lambda s: (s.a_ratio, -s.d_gain))
    return sorted(suggestions, key=lambda s: (-s.d_gain, s.a_ratio))


def suggest(
    basis: DesignBasis,
    maneuvers: Sequence[Maneuver],
    limits: DesignLimits,
    focus: Sequence[str] = (),
    map_fn: MapLike = map,
) -> tuple[list[Suggestion], list[Flight]]:
    """(the candidates that keep the limits, ranked best first; the refused flights)."""
    _check_focus(basis, focus)
    flights = fly_candidates(basis.vehicle, maneuvers, basis.speed, basis.sim_dt, basis.rate_hz, limits)
    infos = candidate_information(basis, flights, map_fn)
    with single_threaded_blas():  # small matrices: threads only contend
        scored = [score(basis, f, M, focus=focus) for f, M in zip(flights, infos) if M is not None]
    refused = [f for f in flights if not f.ok]
    return rank(scored, focus), refused


def greedy_sequence(
    basis: DesignBasis,
    suggestions: Sequence[Suggestion],
    budget_s: float,
    k: int | None = None,
    focus: Sequence[str] = (),
) -> list[Suggestion]:
    """The best next maneuvers within ``budget_s`` seconds of flight (at most ``k``):
    each pick the best of the candidates that still fit, scored given the information
    of the data and of the picks before it (information is additive)."""
    M = basis.information.copy()
    left = list(suggestions)
    used = 0.0
    out: list[Suggestion] = []
    while left and (k is None or len(out) < k):
        fits = [s for s in left if used + s.duration_s <= budget_s + 1e-9]
        if not fits:
            break
        with single_threaded_blas():
            before = basis.predicted(M)
            scored = [score(basis, s.flight, s.information, M, focus, before) for s in fits]
        best = rank(scored, focus)[0]
        out.append(best)
        M = M + best.information
        used += best.duration_s
        left = [s for s in left if s.maneuver != best.maneuver]
    return out


def _check_focus(basis: DesignBasis, focus: Sequence[str]) -> None:
    for name in focus:
        if name not in basis.names:
            raise InputError(
                f"unknown coefficient {name!r}",
                field="--focus",
                allowed="coefficients of the identification: " + ", ".join(basis.names),
            )


def with_information(basis: DesignBasis, extra: np.ndarray) -> DesignBasis:
    """``basis`` as if the maneuver of information ``extra`` had been flown."""
    out = dataclasses.replace(basis, information=basis.information + extra, pruned_now=())
    out.stderr_model_now = out.predicted(out.information)
    return out


def half_width(stderr: float) -> float:
    """Half width of the 95 % interval."""
    return Z95 * stderr


# ---- the basis: what the data flown so far tell ---------------------------------------


def design_basis(
    identification: Identification,
    records: Sequence[Record],
    identified: Vehicle,
    speed: float,
    sim_dt: float,
    judge_share_pct: float = 1.0,
    options: RefineOptions = RefineOptions(),
) -> DesignBasis:
    """The basis of the design from an output-error refined ``identification`` of
    ``records``: linearised at the ``identified`` model, weighted with the fit's sigma_c on
    the channels it compared (``options`` takes the refinement's channels, surge and input
    reconstruction), new maneuvers logged at the records' rate. ``judge_share_pct``: the median width
    ratio is taken over the coefficients with at least this force share."""
    res = identification.refinement
    if res is None:
        raise InputError(
            "the design needs the output-error intervals of the data flown so far",
            field="identification.refine",
            allowed="output-error (or auto, with measured training data)",
        )
    # the rows the refinement fitted: its channels (depth z where its noise is given), surge
    # and input reconstruction
    options = dataclasses.replace(
        options,
        channels=tuple(res.channels) or options.channels,
        surge=res.surge,
        reconstruction=res.reconstruction,
    )
    names = tuple(identification.coefficients)
    theta = np.array([float(identified.coefficients[k]) for k in names])
    mats = information_matrix(records, identified, names, res.sigmas, options, correct_starts=True)
    M = np.sum(mats, axis=0)
    prior = np.zeros(len(names))
    for j, k in enumerate(names):
        if k not in res.free:
            prior[j] = 1.0 / (PRIOR_SD_FACTOR * max(abs(theta[j]), PRIOR_FLOOR)) ** 2
    P = np.diag(prior)
    stderr_now = {
        k: float(c.stderr)
        if c.stderr is not None and c.uncertainty == "output-error" and k in res.free
        else math.nan
        for k, c in identification.coefficients.items()
    }
    judged = tuple(
        k for k, c in identification.coefficients.items() if c.share_pct >= judge_share_pct and k in res.free
    )
    dts = [r.dt for r in records]
    rate = 1.0 / float(np.median(dts))
    basis = DesignBasis(
        identified,
        names,
        theta,
        M + P,
        P,
        stderr_now,
        judged,
        dict(res.sigmas),
        float(speed),
        float(sim_dt),
        rate if rate < 1.0 / sim_dt - 1e-9 else None,
        options,
        pruned_now=tuple(res.pruned),
    )
    basis.stderr_model_now = basis.now()
    return basis
