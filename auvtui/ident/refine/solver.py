"""The output-error fit itself (see :mod:`auvtui.ident.refine`): the solver, its
restarts and pruning, the intervals, the Monte Carlo refits, and the entry point the
pipeline calls (:func:`refine_identification`)."""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import OptimizeResult, least_squares

from ...data.record import RECORD_INDEX, Record
from ...errors import Cancelled, InputError
from ...model.dynamics import TERM_BY_NAME
from ...model.vehicle import Vehicle, plausible_prime
from ...progress import emit
from ...sim.replay import replay_many
from ..uncertainty import Uncertainty, ci95, interval_verdict, precision_verdict, sandwich
from .blas import single_threaded_blas
from .options import MAX_RESTARTS, Progress, RefineOptions
from .problem import Problem
from .windows import channel_sigmas, estimate_sigma, input_noise_sigmas, make_windows, smoothed_states

if TYPE_CHECKING:  # pragma: no cover
    from ..identify import Identification


@dataclass
class RefineResult:
    """What the refinement did. ``values``: every free coefficient's estimate
    (prime); ``model_values``: the coefficients the refined model uses (pruned
    ones back at the prior); ``stderr`` / ``ci95`` per free coefficient."""

    free: tuple[str, ...]
    start: dict[str, float]
    values: dict[str, float]
    model_values: dict[str, float]
    stderr: dict[str, float]
    stderr_white: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    verdict: dict[str, str]
    pruned: tuple[str, ...]
    sigmas: dict[str, float]
    sigma_source: dict[str, str]
    cost_start: float
    cost: float
    n_residuals: int
    n_windows: int
    nfev: int
    njev: int
    max_lag: int
    status: str
    seconds: float
    residual_rms: dict[str, float] = field(default_factory=dict)
    monte_carlo: dict[str, Any] | None = None  # see monte_carlo()
    input_sigmas: dict[str, float] = field(default_factory=dict)  # dr, ds, db noise used

    @property
    def normalized_cost(self) -> float:
        """cost / (N/2): about 1 at the noise floor when sigma_c are right."""
        return self.cost / (0.5 * self.n_residuals) if self.n_residuals else math.nan


def _no_intervals(p: int, lag: int) -> Uncertainty:
    nan = np.full(p, math.nan)
    return Uncertainty(nan, nan.copy(), np.full((p, p), math.nan), lag)


def _bounds(start: np.ndarray, prior: np.ndarray, factor: float) -> tuple[np.ndarray, np.ndarray]:
    span = factor * np.maximum(np.maximum(np.abs(start), np.abs(prior)), 1e-5)
    return start - span, start + span


def _solve(problem: Problem, theta0: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> OptimizeResult:
    opts = problem.options
    theta0 = np.clip(theta0, lo + 1e-12 * (hi - lo), hi - 1e-12 * (hi - lo))
    return least_squares(
        problem.residuals,
        theta0,
        jac=problem.jacobian,
        bounds=(lo, hi),
        method="trf",
        x_scale="jac",
        ftol=opts.ftol,
        xtol=opts.xtol,
        gtol=opts.gtol,
        max_nfev=opts.max_nfev,
    )


def refine(
    records: Sequence[Record],
    prior: Vehicle,
    start: Mapping[str, float],
    free: Sequence[str],
    sigmas: Mapping[str, float] | None = None,
    options: RefineOptions = RefineOptions(),
    progress: Progress | None = None,
    cancel: threading.Event | None = None,
) -> RefineResult:
    """Refine the coefficients ``free`` (prime) by output error on ``records``.

    ``prior`` is the vehicle supplying everything else (known terms, and the value
    of every coefficient not freed); ``start`` the starting values (the
    equation-error estimate); ``sigmas`` per-channel noise standard deviations
    (SI; missing ones estimated from the data)."""
    with single_threaded_blas():
        return _refine(records, prior, start, free, sigmas, options, progress, cancel)


def _refine(
    records: Sequence[Record],
    prior: Vehicle,
    start: Mapping[str, float],
    free: Sequence[str],
    sigmas: Mapping[str, float] | None,
    options: RefineOptions,
    progress: Progress | None,
    cancel: threading.Event | None,
) -> RefineResult:
    started = time.perf_counter()
    free = tuple(free)
    if not free:
        raise InputError(
            "no coefficient to refine",
            field="identification.refine",
            allowed="training data that makes some coefficient identifiable",
        )
    sig, src = channel_sigmas(records, options.channels, sigmas)
    windows = make_windows(records, sig, options, sigmas)
    dt = min(r.dt for r in records)
    block = max(1, round(options.block_s / dt))
    theta_start = np.array([float(start.get(k, prior.coefficients[k])) for k in free])
    theta_prior = np.array([float(prior.coefficients[k]) for k in free])
    lo, hi = _bounds(theta_start, theta_prior, options.bound_factor)
    problem = Problem(
        prior,
        free,
        windows,
        options,
        progress,
        cancel,
        (0.0, 0.6),
        f"output-error refinement of {len(free)} coefficients",
        block,
    )
    problem.scale = np.maximum(np.abs(theta_start), 1e-8)
    cost_start = 0.5 * float(np.sum(problem.raw_residuals(theta_start) ** 2))
    problem.start_sensitivity(theta_start, update=False)
    sol = _solve(problem, theta_start, lo, hi)
    theta = sol.x
    J = problem.jacobian(theta)
    lag = max(2, round(options.correlation_s / (block * dt)))
    # the first fit's intervals decide the pruning (and are reported for the pruned ones)
    needed = options.intervals or options.prune
    unc = sandwich(problem.blocks(theta, J), max_lag=lag) if needed else _no_intervals(len(free), lag)
    verdict = {k: interval_verdict(float(v), float(s)) for k, v, s in zip(free, theta, unc.stderr)}
    pruned = tuple(k for k in free if verdict[k]) if options.prune else ()
    keep = tuple(k for k in free if k not in pruned) or free
    if len(keep) == len(free):
        pruned = ()
    # second fit: the window starts corrected at the first fit's theta, the uninformative
    # coefficients back at the prior
    idx = [free.index(k) for k in keep]
    sub = Problem(
        prior,
        keep,
        windows,
        options,
        progress,
        cancel,
        (0.6, 1.0),
        f"refit of {len(keep)} coefficients" + (f" ({len(pruned)} at the prior)" if pruned else ""),
        block,
    )
    sub.scale = problem.scale[idx]
    sub.x0 = problem.x0.copy()
    start2 = theta[idx].copy()
    if pruned:
        start2 = np.clip(start2, lo[idx], hi[idx])
    sub.start_sensitivity(start2, update=True)
    sol2 = _solve(sub, start2, lo[idx], hi[idx])
    # the window starts were corrected at the first fit's theta: where that was far off
    # (a poor equation-error start), correct them again at the refit and refit, while the
    # cost still drops by more than a unit (a 1-sigma change of one coefficient)
    for _ in range(MAX_RESTARTS):
        before = 0.5 * float(np.sum(sub.residuals(sol2.x) ** 2))
        saved_x0 = sub.x0.copy()
        sub.start_sensitivity(sol2.x, update=True)
        again = _solve(sub, sol2.x, lo[idx], hi[idx])
        after = 0.5 * float(np.sum(sub.residuals(again.x) ** 2))
        if after < before:
            sol2 = again
        else:
            sub.x0 = saved_x0
            sub.start_sensitivity(sol2.x, update=False)
            break
        if before - after < 1.0:
            break
    J2 = sub.jacobian(sol2.x)
    unc2 = (
        sandwich(sub.blocks(sol2.x, J2), max_lag=lag) if options.intervals else _no_intervals(len(keep), lag)
    )
    in_sig = input_noise_sigmas(records, sigmas)
    input_sigmas = dict(zip(("dr", "ds", "db"), map(float, in_sig)))
    if np.any(in_sig > 0) and options.intervals:
        extra = sub.input_noise_covariance(sol2.x, J2, in_sig, options.smooth_s)
        cov = unc2.covariance + extra
        unc2 = Uncertainty(np.sqrt(np.maximum(np.diag(cov), 0.0)), unc2.stderr_white, cov, unc2.max_lag)
    values = dict(zip(free, map(float, theta)))
    stderr = dict(zip(free, map(float, unc.stderr)))
    white = dict(zip(free, map(float, unc.stderr_white)))
    for k, v, se, w in zip(keep, sol2.x, unc2.stderr, unc2.stderr_white):
        values[k], stderr[k], white[k] = float(v), float(se), float(w)
        verdict[k] = interval_verdict(float(v), float(se))
    final_problem, final_theta, final_unc, final_sol = sub, sol2.x, unc2, sol2
    nfev, njev = problem.nfev + sub.nfev, problem.njev + sub.njev
    model_values = {k: (float(prior.coefficients[k]) if k in pruned else values[k]) for k in free}
    r = final_problem.residuals(final_theta)
    cost = 0.5 * float(np.sum(r**2))
    rms = _channel_rms(final_problem, final_theta, sig)
    emit(progress, "refine", 1.0, "output-error refinement done")
    return RefineResult(
        free=free,
        start=dict(zip(free, map(float, theta_start))),
        values=values,
        model_values=model_values,
        stderr=stderr,
        stderr_white=white,
        ci95={k: ci95(values[k], stderr[k]) for k in free},
        verdict=verdict,
        pruned=pruned,
        sigmas=sig,
        sigma_source=src,
        cost_start=cost_start,
        cost=cost,
        n_residuals=final_problem.rows,
        n_windows=len(windows),
        nfev=nfev,
        njev=njev,
        max_lag=final_unc.max_lag,
        status=str(final_sol.message),
        seconds=time.perf_counter() - started,
        residual_rms=rms,
        input_sigmas=input_sigmas,
    )


def _channel_rms(problem: Problem, theta: np.ndarray, sig: Mapping[str, float]) -> dict[str, float]:
    """RMS of the fine-grid output error per channel (SI), from the fitted start states."""
    sim = problem._fly(problem.fine, np.asarray(theta, float)[None])[0]
    e = np.where(problem.finite, problem.ymeas - sim, np.nan)
    return {
        c: float(np.sqrt(np.nanmean(e[:, j] ** 2))) if problem.finite[:, j].any() else math.nan
        for j, c in enumerate(problem.options.channels)
    }


MC_DISAGREE = 2.0  # MC spread and analytic stderr disagree when their ratio leaves 1/2 .. 2


def monte_carlo(
    records: Sequence[Record],
    prior: Vehicle,
    result: RefineResult,
    n: int,
    seed: int = 0,
    options: RefineOptions = RefineOptions(),
    progress: Progress | None = None,
    cancel: threading.Event | None = None,
) -> dict[str, Any]:
    """The spread of the refined coefficients over ``n`` noise seeds (a parametric
    bootstrap that works for simulated and logged records alike): each record's
    inputs are flown with the refined model from the record's smoothed start, white
    noise of the fit's sigma_c is added to the compared channels, and the kept
    coefficients are refitted from the refined values. Returns the summary stored in
    ``result.monte_carlo``: ``n``, ``stderr`` per coefficient, ``ratio`` (MC /
    analytic), ``median_ratio``, ``disagree`` (ratio outside 1/2 .. 2)."""
    names = tuple(k for k in result.free if k not in result.pruned)
    fitted = prior.with_coefficients(result.model_values)
    cols = [RECORD_INDEX[c] for c in options.channels]
    clean = []
    for rec in records:
        x0 = smoothed_states(rec, options.smooth_s)[0]
        X, status = replay_many([fitted], rec, x0)
        if status[0].ok:
            clean.append((rec, X[0]))
    if not clean:
        raise InputError(
            "the refined model diverges on every training record",
            field="--monte-carlo",
            allowed="a run whose refined model flies",
        )
    rng = np.random.default_rng(seed)
    in_sig = input_noise_sigmas(records, result.input_sigmas)
    start = {k: result.values[k] for k in names}
    # the refits need only their values: no intervals (the fits do not depend on them)
    quick = dataclasses.replace(options, prune=False, max_nfev=8, intervals=False)
    sigmas = {**result.input_sigmas, **result.sigmas}

    def datasets() -> Iterator[list[Record]]:
        """The noisy copies of the records, seed after seed (one in memory at a time)."""
        for _ in range(n):
            synth = []
            for rec, X in clean:
                states = np.array(rec.states, dtype=float)
                for j, c in zip(cols, options.channels):
                    if rec.has(c):
                        states[:, j] = X[:, j] + rng.normal(0.0, result.sigmas[c], rec.n)
                defl = np.array(rec.deflections, dtype=float)
                if np.any(in_sig > 0):  # the logged inputs are noisy too (errors in variables)
                    defl = defl + rng.normal(size=defl.shape) * in_sig[None, :]
                synth.append(dataclasses.replace(rec, states=states, deflections=defl))
            yield synth

    draws = []
    for k, synth in enumerate(datasets()):
        if cancel is not None and cancel.is_set():
            raise Cancelled("Monte Carlo cancelled")
        emit(progress, "refine", k / max(n, 1), f"Monte Carlo seed {k + 1} of {n}")
        res = refine(synth, prior, start, names, sigmas, quick, cancel=cancel)
        draws.append([res.values[name] for name in names])
    D = np.array(draws)
    sd = D.std(axis=0, ddof=1) if n > 1 else np.full(len(names), math.nan)
    ratio = {
        k: float(sd[j] / result.stderr[k]) if result.stderr[k] > 0 else math.nan for j, k in enumerate(names)
    }
    finite = [r for r in ratio.values() if math.isfinite(r)]
    summary = {
        "n": int(n),
        "stderr": {k: float(sd[j]) for j, k in enumerate(names)},
        "ratio": ratio,
        "median_ratio": float(np.median(finite)) if finite else math.nan,
        "disagree": [
            k for k, r in ratio.items() if math.isfinite(r) and not 1 / MC_DISAGREE <= r <= MC_DISAGREE
        ],
    }
    emit(progress, "refine", 1.0, f"Monte Carlo over {n} seeds done")
    return summary


#: the deflection in each control term's regressor
CONTROL_INPUT = {"Y_dr": "dr", "N_dr": "dr", "Z_ds": "ds", "M_ds": "ds", "Z_db": "db", "M_db": "db"}


MOVED_SNR = 10.0  # a surface counts as moved when its RMS swing exceeds 10 x its noise


def moved_surfaces(records: Sequence[Record]) -> dict[str, bool]:
    """Whether each deflection really moves in the records: its standard deviation
    above ``MOVED_SNR`` x its white-noise level (:func:`estimate_sigma`). A surface
    held at zero but logged with noise is not an input the data can identify."""
    out = {}
    for name in ("dr", "ds", "db"):
        moved = False
        for r in records:
            x = np.asarray(r[name], float)
            x = x[np.isfinite(x)]
            if len(x) < 5:
                continue
            sd = float(np.std(x))
            noise = estimate_sigma(x)
            if sd > 0 and sd > MOVED_SNR * (noise if math.isfinite(noise) else 0.0):
                moved = True
        out[name] = moved
    return out


def free_coefficients(identification: Identification, records: Sequence[Record]) -> tuple[str, ...]:
    """The coefficients the refinement frees: every excited one whose regressor is
    not hopelessly collinear (VIF within the threshold; the constant u^2 terms
    too) and, for a control term, whose surface really moves. Share is not asked:
    on noisy data the equation-error share of a term is itself noisy; the
    output-error intervals decide instead."""
    vmax = identification.options.vif_threshold
    moved = moved_surfaces(records)
    out = []
    for c in identification.coefficients.values():
        if not c.excited or c.identified is None:
            continue
        if c.name in CONTROL_INPUT and not moved[CONTROL_INPUT[c.name]]:
            continue
        if TERM_BY_NAME[c.name].is_constant or (math.isfinite(c.vif) and c.vif <= vmax):
            out.append(c.name)
    return tuple(out)


def refine_identification(
    identification: Identification,
    records: Sequence[Record],
    prior: Vehicle,
    sigmas: Mapping[str, float] | None = None,
    options: RefineOptions = RefineOptions(),
    progress: Progress | None = None,
    cancel: threading.Event | None = None,
    monte_carlo_n: int = 0,
    seed: int = 0,
) -> Identification:
    """``identification`` (equation error) refined by output error on ``records``: a
    new Identification whose coefficients carry the refined values, output-error
    stderr and 95 % intervals, and the interval verdict as their identifiability;
    ``.refinement`` holds the :class:`RefineResult` and the model it applies."""
    free = free_coefficients(identification, records)
    moved = moved_surfaces(records)
    # every free coefficient has an identified value (free_coefficients)
    start = {k: v for k in free if (v := identification.coefficients[k].identified) is not None}
    res = refine(records, prior, start, free, sigmas, options, progress, cancel)
    if monte_carlo_n > 0:
        res.monte_carlo = monte_carlo(records, prior, res, monte_carlo_n, seed, options, progress, cancel)
    coefs = {}
    for name, c in identification.coefficients.items():
        if name not in res.values:
            if c.excited and c.identified is not None:
                why = c.reason or "not refined"
                if name in CONTROL_INPUT and not moved[CONTROL_INPUT[name]]:
                    why = f"not excited: {CONTROL_INPUT[name]} does not move above its noise"
                c = dataclasses.replace(
                    c,
                    identifiable=False,
                    start=c.identified,
                    reason=why + "; kept at the prior",
                    kept_at_prior=True,
                )
            coefs[name] = c
            continue
        verdict = res.verdict[name] or precision_verdict(
            res.values[name], res.stderr[name], getattr(identification.options, "interval_pct", 5.0)
        )
        reason = verdict
        if name in res.pruned:
            reason += "; kept at the prior in the refined model"
        mc = res.monte_carlo["stderr"].get(name) if res.monte_carlo else None
        if mc is not None and res.monte_carlo and name in res.monte_carlo["disagree"]:
            reason = (reason + "; " if reason else "") + (
                f"Monte Carlo spread {mc:.3g} disagrees with the stderr {res.stderr[name]:.3g}"
            )
        coefs[name] = dataclasses.replace(
            c,
            identified=res.values[name],
            start=c.identified,
            stderr=res.stderr[name],
            ci95=res.ci95[name],
            uncertainty="output-error",
            identifiable=not verdict,
            reason=reason,
            stderr_mc=mc,
            # what apply_to puts in the model: the prior for a pruned or implausible value
            kept_at_prior=name in res.pruned or not plausible_prime(res.model_values[name]),
        )
    return dataclasses.replace(
        identification, coefficients=coefs, refinement=res, seconds=identification.seconds + res.seconds
    )
