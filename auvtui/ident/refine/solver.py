"""The output-error fit itself (see :mod:`auvtui.ident.refine`): the solver, its
restarts and pruning, the intervals, the Monte Carlo refits, and the entry point the
pipeline calls (:func:`refine_identification`)."""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import OptimizeResult, least_squares

from ...data.record import RECORD_INDEX, Record
from ...errors import Cancelled, InputError
from ...evaluate.adequacy import Adequacy, add_consistency, residual_adequacy
from ...evaluate.candidates import Candidate
from ...executor import INLINE, ExecutorSpec, TaskTiming, open_executor, run_tasks, task_seeds
from ...model.dynamics import ACCELERATIONS, TERM_BY_NAME
from ...model.vehicle import PHYSICAL, Vehicle, plausible_prime
from ...progress import emit
from ...sim.replay import replay
from ..termsets import free_parameters
from ..uncertainty import (
    Z95,
    Uncertainty,
    at_least_white,
    ci95,
    interval_verdict,
    precision_verdict,
    t95,
)
from .blas import single_threaded_blas
from .jackknife import FoldParts, Groups, consistency, group_rows, jackknife_covariance, leave_one_out
from .options import CHANNELS, MAX_RESTARTS, Progress, RefineOptions, block_samples
from .problem import Problem
from .pruning import JackknifeParts, SandwichParts, backward_prune, fit_intervals
from .windows import (
    Window,
    channel_sigmas,
    estimate_sigma,
    input_noise_sigmas,
    make_windows,
    measured_channel,
    smoothed_channel,
    smoothed_states,
)

#: a channel whose first-fit residual RMS is above this many times its noise sigma is weighted
#: by its residual RMS in the fits that follow (a model error, not noise, sets its level)
SIGMA_RAISE = 1.5
#: the pruned refit is kept when the likelihood-ratio test accepts it at this level
PRUNE_LR_P = 0.05
#: a jackknife needs at least this many training records (else the Cramer-Rao intervals stay)
JACKKNIFE_MIN = 3
#: the lags (s) of the adequacy whiteness test
WHITENESS_S = 2.0

#: what ``chooser`` gets and returns: candidate models -> the best-predicting one
Chooser = Callable[[list[Candidate]], Candidate]

if TYPE_CHECKING:  # pragma: no cover
    from ..results import Identification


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
    channels: tuple[str, ...] = ()  # the channels compared
    reconstruction: str = "linear"  # the inputs between samples (auvtui.sim.inputs)
    surge: bool = False  # 6-DOF: u flown and compared
    # the noise sigma of each channel (given or estimated from the data); ``sigmas`` are the
    # weights of the final fit: the noise, or the first fit's residual RMS where that was far
    # above it (``sigma_raised``)
    noise_sigmas: dict[str, float] = field(default_factory=dict)
    sigma_raised: tuple[str, ...] = ()
    warnings: list[str] = field(default_factory=list)
    adequacy: Adequacy | None = None
    # which fit the result is ("refit", "first fit" or "equation-error start": the lowest
    # training cost, a refit with fewer coefficients counting as lower when the likelihood-ratio
    # test accepts the pruning), with every fit's cost on the final weights
    kept: str = "refit"
    costs: dict[str, float] = field(default_factory=dict)
    # the first fit (every free coefficient), and the pruned refit's model values: candidates
    first_values: dict[str, float] = field(default_factory=dict)
    pruned_values: dict[str, float] | None = None
    held_from: str = "prior"  # where the pruned coefficients' values come from
    started_from: str = "equation-error estimate"  # where the first fit started (or "prior")
    # the values the first fit started from (the prior's for the coefficients the equation error
    # could not tell from zero, options.start_prior)
    start_values: dict[str, float] = field(default_factory=dict)
    # leave-one-record-out values (record label -> free coefficient -> value) of the result
    # and of the first fit (one Gauss-Newton step each, :mod:`.jackknife`)
    folds: dict[str, dict[str, float]] = field(default_factory=dict)
    first_folds: dict[str, dict[str, float]] = field(default_factory=dict)
    # per free coefficient: "Cramer-Rao" or "jackknife", and the quantile of its 95 % interval
    interval_source: dict[str, str] = field(default_factory=dict)
    quantile: dict[str, float] = field(default_factory=dict)
    latency: Any = None  # a latency.LatencyEstimate when latencies are estimated along

    @property
    def normalized_cost(self) -> float:
        """cost / (N/2): about 1 at the noise floor when sigma_c are right (the weights of the
        final fit, so about 1 too where a channel's sigma was raised to its residual level;
        :attr:`adequacy` holds the cost against the noise itself)."""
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
    chooser: Chooser | None = None,
) -> RefineResult:
    """Refine the coefficients ``free`` (prime) by output error on ``records``.

    ``prior`` is the vehicle supplying everything else (known terms, and the value
    of every coefficient not freed); ``start`` the starting values (the
    equation-error estimate); ``sigmas`` per-channel noise standard deviations
    (SI; missing ones estimated from the data). ``chooser`` picks, among candidate
    models, the one whose values the coefficients the intervals reject keep in the refit
    (None: the prior's, as for simulated data, where the prior made the data)."""
    with single_threaded_blas():
        return _refine(records, prior, start, free, sigmas, options, progress, cancel, chooser)


def _capped(sol: OptimizeResult, options: RefineOptions, what: str) -> str | None:
    """The warning for a fit that stopped at its evaluation cap (least_squares status 0)."""
    if getattr(sol, "status", 1) == 0:
        return (
            f"the output-error {what} stopped at its cap of {options.max_nfev} evaluations "
            f"before converging ({sol.message}); the result is the best point reached"
        )
    return None


def _first_start(problem: Problem, eq: np.ndarray, prior: np.ndarray) -> tuple[np.ndarray, str]:
    """Where the first fit starts: the equation-error estimate, or the prior where that fits
    the records better (each with the start-state projection at its own theta). With heave
    and pitch barely excited the equation-error estimates of their coefficients can be far
    off (Z_w +0.01 for -0.3): the fit from there ends in a local minimum hundreds of cost
    units above the data's, its intervals at that point decide the pruning. Leaves
    ``problem``'s projection at the returned theta."""
    problem.start_sensitivity(eq, update=False)
    if np.array_equal(eq, prior):
        return eq, "equation-error estimate"
    c_eq = _cost(problem, eq)
    problem.start_sensitivity(prior, update=False)
    if _cost(problem, prior) < c_eq:
        return prior, "prior"
    problem.start_sensitivity(eq, update=False)
    return eq, "equation-error estimate"


def _cost(problem: Problem, theta: np.ndarray) -> float:
    return 0.5 * float(np.sum(problem.residuals(np.asarray(theta, float)) ** 2))


def _reweighted(
    problem: Problem,
    windows: Sequence[Window],
    sig: Mapping[str, float],
    frac: tuple[float, float],
    title: str,
    block: int,
) -> Problem:
    """``problem`` on the same windows with the channel weights 1 / ``sig``."""
    opts = problem.options
    weight = np.array([1.0 / sig[c] for c in opts.channels])
    wins = [dataclasses.replace(w, weight=weight) for w in windows]
    out = Problem(
        problem.prior, problem.free, wins, opts, problem.progress, problem.cancel, frac, title, block
    )
    out.scale = problem.scale.copy()
    out.x0 = problem.x0.copy()
    out.nfev, out.njev = problem.nfev, problem.njev
    return out


def _noise_rows(
    problem: Problem, r: np.ndarray, fit_sig: Mapping[str, float], noise: Mapping[str, float]
) -> list[np.ndarray]:
    """Per window the rows (m, C) of residual over *noise* sigma (NaN: no measurement)."""
    nch = len(problem.options.channels)
    ratio = np.array([fit_sig[c] / noise[c] for c in problem.options.channels])
    out = []
    for w in range(len(problem.windows)):
        a, b = int(problem.row_off[w]), int(problem.row_off[w + 1])
        rr = r[a:b].reshape(-1, nch) * ratio[None, :]
        cnt = problem.count[(a // nch) : (b // nch)]
        out.append(np.where(cnt > 0, rr, np.nan))
    return out


def _row_rms(problem: Problem, r: np.ndarray, sig: Mapping[str, float]) -> dict[str, float]:
    """Per channel the residual level the fit sees (SI): sigma_c x the RMS of its weighted,
    start-state-projected rows (NaN for a channel without rows)."""
    chans = problem.options.channels
    R = r.reshape(-1, len(chans))
    ok = problem.count > 0
    return {
        c: float(sig[c] * np.sqrt(np.mean(R[ok[:, j], j] ** 2))) if ok[:, j].any() else math.nan
        for j, c in enumerate(chans)
    }


def _folds_dict(
    groups: Groups, folds: Sequence[np.ndarray], names: Sequence[str]
) -> dict[str, dict[str, float]]:
    return {lab: dict(zip(names, map(float, f))) for lab, f in zip(groups.labels, folds)}


def _refine(  # noqa: C901 - one sequence of fits, read top to bottom
    records: Sequence[Record],
    prior: Vehicle,
    start: Mapping[str, float],
    free: Sequence[str],
    sigmas: Mapping[str, float] | None,
    options: RefineOptions,
    progress: Progress | None,
    cancel: threading.Event | None,
    chooser: Chooser | None = None,
) -> RefineResult:
    started = time.perf_counter()
    free = tuple(free)
    if not free:
        raise InputError(
            "no coefficient to refine",
            field="identification.refine",
            allowed="training data that makes some coefficient identifiable",
        )
    labels = [r.label for r in records]
    noise, src = channel_sigmas(records, options.channels, sigmas)
    windows = make_windows(records, noise, options, sigmas, prior)
    dt = min(r.dt for r in records)
    block = block_samples(options.block_s, dt)
    theta_start = np.array([float(start.get(k, parameter_value(prior, k))) for k in free])
    theta_prior = np.array([float(parameter_value(prior, k)) for k in free])
    lo, hi = _bounds(theta_start, theta_prior, options.bound_factor)
    for j, k in enumerate(free):
        if k in PHYSICAL:
            # h and z_G: a span of a few per cent of L, h kept positive (a restoring moment)
            span = max(options.bound_factor * max(abs(theta_start[j]), abs(theta_prior[j])), 0.02 * prior.L)
            lo[j], hi[j] = theta_start[j] - span, theta_start[j] + span
            if k == "h" and theta_prior[j] > 0:
                lo[j] = max(lo[j], 0.1 * theta_prior[j])
    problem = Problem(
        prior,
        free,
        windows,
        options,
        progress,
        cancel,
        (0.0, 0.4),
        f"output-error refinement of {len(free)} coefficients",
        block,
    )
    floor = np.array([0.01 * prior.L if k in PHYSICAL else 1e-8 for k in free])
    problem.scale = np.maximum(np.abs(theta_start), floor)
    cost_start = 0.5 * float(np.sum(problem.raw_residuals(theta_start) ** 2))
    # the coefficients the equation error cannot tell from zero start at the prior's value
    theta_eq = theta_start.copy()
    for j, k in enumerate(free):
        if k in options.start_prior:
            theta_eq[j] = float(np.clip(theta_prior[j], lo[j], hi[j]))
    if options.start_at_prior:
        theta_first, started_from = _first_start(problem, theta_eq, np.clip(theta_prior, lo, hi))
    else:
        problem.start_sensitivity(theta_eq, update=False)
        theta_first, started_from = theta_eq, "equation-error estimate"
    sol = _solve(problem, theta_first, lo, hi)
    warnings = [w for w in [_capped(sol, options, "fit")] if w]
    # the noise of each channel re-estimated from the first fit's residuals: a channel the
    # model cannot bring to its noise floor is weighted by its residual level (else the
    # channel with the smallest noise and the largest model error decides the fit alone)
    sig = dict(noise)
    rms0 = _row_rms(problem, problem.residuals(sol.x), noise)
    raised = tuple(
        c
        for c in options.channels
        if math.isfinite(rms0.get(c, math.nan)) and rms0[c] > SIGMA_RAISE * noise[c]
    )
    if raised:
        sig.update({c: rms0[c] for c in raised})
        problem = _reweighted(
            problem,
            windows,
            sig,
            (0.4, 0.6),
            f"output-error fit, {', '.join(raised)} weighted by their residual",
            block,
        )
        problem.start_sensitivity(sol.x, update=True)
        sol = _solve(problem, sol.x, lo, hi)
        w = _capped(sol, options, "fit with the re-estimated noise")
        if w:
            warnings.append(w)
    theta = sol.x
    J = problem.jacobian(theta)
    r = problem.residuals(theta)
    lag = max(2, round(options.correlation_s / (block * dt)))
    # the first fit's intervals decide the pruning (and are reported for the pruned ones)
    needed = options.intervals or options.prune
    if needed:
        parts = SandwichParts.of(problem, theta, J, lag)
        unc = parts.uncertainty()
    else:
        unc = _no_intervals(len(free), lag)
    groups = group_rows(problem, J, r, labels)
    # the leave-one-record-out folds feed the intervals, the pruning and the report only
    fold_parts = FoldParts.of(J, r, groups.rows) if needed and len(groups.rows) >= 2 else None
    folds = fold_parts.folds(theta) if fold_parts is not None else []
    jack: JackknifeParts | None = None
    adequacy = None
    stderr = at_least_white(unc)
    quant = np.full(len(free), Z95)
    source = ["Cramer-Rao"] * len(free)
    if needed:
        rms1 = _channel_rms(problem, theta, sig)
        white_lag = max(2, round(WHITENESS_S / (block * dt)))
        adequacy = residual_adequacy(
            _noise_rows(problem, r, sig, noise), options.channels, noise, src, rms1, white_lag
        )
        add_consistency(adequacy, consistency(theta, J, r, groups, free, folds, lag))
        if adequacy.failed and len(folds) >= JACKKNIFE_MIN:
            # the Cramer-Rao intervals assume what the tests reject: take the jackknife over the
            # training records where it is wider
            se_j = np.sqrt(np.maximum(np.diag(jackknife_covariance(folds)), 0.0))
            q = t95(len(folds) - 1)
            if fold_parts is not None:
                jack = JackknifeParts(fold_parts, q)
            wider = q * se_j > Z95 * stderr
            stderr = np.where(wider, se_j, stderr)
            quant = np.where(wider, q, quant)
            source = ["jackknife" if w_ else s_ for w_, s_ in zip(wider, source)]
            adequacy.intervals = f"a jackknife over the {len(folds)} training records"
    # the first fit's Jacobian and its per-block copies are done with: not held through the refit
    del J
    groups.blocks = []
    problem.release()
    sol.jac = None
    verdict = {
        k: interval_verdict(float(v), float(se), float(qq))
        for k, v, se, qq in zip(free, theta, stderr, quant)
    }
    # the uninformative ones held one at a time, the intervals of the rest recomputed each time
    # (.pruning): one-shot, a coefficient collinear with absent terms went with them
    order = backward_prune(theta, free, fit_intervals(theta, parts, jack)) if options.prune and needed else ()
    pruned = tuple(k for k in free if k in order)
    keep = tuple(k for k in free if k not in pruned) or free
    if len(keep) == len(free):
        pruned = ()
    first = dict(zip(free, map(float, theta)))
    # the values the rejected coefficients keep: those of the best-predicting candidate among
    # the prior, the equation-error start and the first fit (the prior without a chooser)
    held_from = "prior"
    held = {k: parameter_value(prior, k) for k in pruned}
    held_values: Mapping[str, float] = {}
    if pruned and chooser is not None:
        first_folds = _folds_dict(groups, folds, free) if folds else None
        pick = chooser(
            [
                Candidate("output error (first fit)", "output-error", dict(first), first_folds),
            ]
        )
        held_from = pick.name
        held_values = pick.values
        held = {k: float(pick.values.get(k, parameter_value(prior, k))) for k in pruned}
    # second fit: the window starts corrected at the first fit's theta, the rejected
    # coefficients at their held values
    # the refit's Jacobian and sandwich parts when the judgment left it as it was
    judged_at: tuple[np.ndarray, SandwichParts] | None = None
    for judged in range(2):
        idx = [free.index(k) for k in keep]
        base = prior.with_coefficients(held) if held else prior
        sub = Problem(
            base,
            keep,
            problem.windows,
            options,
            progress,
            cancel,
            (0.6, 1.0),
            f"refit of {len(keep)} coefficients"
            + (f" ({len(pruned)} held at the {held_from})" if pruned else ""),
            block,
            like=problem,
        )
        sub.scale = problem.scale[idx]
        sub.x0 = problem.x0.copy()
        start2 = theta[idx].copy()
        if pruned:
            start2 = np.clip(start2, lo[idx], hi[idx])
        sub.start_sensitivity(start2, update=True)
        sol2 = again = _solve(sub, start2, lo[idx], hi[idx])
        capped2 = _capped(sol2, options, "refit")
        # the window starts were corrected at the first fit's theta: where that was far off
        # (a poor equation-error start), correct them again at the refit and refit, while the
        # cost still drops by more than a unit (a 1-sigma change of one coefficient)
        for _ in range(MAX_RESTARTS):
            before = 0.5 * float(np.sum(sub.residuals(sol2.x) ** 2))
            saved_x0 = sub.x0.copy()
            sub.start_sensitivity(sol2.x, update=True)
            again = _solve(sub, sol2.x, lo[idx], hi[idx])
            after = 0.5 * float(np.sum(sub.residuals(again.x) ** 2))
            # within a unit of the fit before it, the restart is the same fit linearised at
            # start states corrected for its coefficients: kept, or the intervals and the
            # residuals are taken at starts 0.04 units "better" but many sigma off
            if after < before + 1.0:
                sol2 = again
                capped2 = _capped(again, options, "refit")
            else:
                sub.x0 = saved_x0
                sub.start_sensitivity(sol2.x, update=False)
                break
            if before - after < 1.0:
                break
        # the kept ones judged again at the refit (its sandwich intervals, never below the
        # white ones): a coefficient the first fit's point made look determined and the refit
        # does not (a zero-reference constant moment, 3.7e-7 +- 8.4e-7, beside Z_q and Z_w of one
        # vertical zigzag) is held too and the rest refitted once more
        if judged or not (options.prune and needed and options.intervals):
            break
        J2 = sub.jacobian(sol2.x)
        parts2 = SandwichParts.of(sub, sol2.x, J2, lag)
        more = backward_prune(sol2.x, keep, fit_intervals(sol2.x, parts2))
        if not more or len(more) == len(keep):
            judged_at = (J2, parts2)
            break
        # the refit done with is not held through the next one (its Jacobian, cache, projection)
        del J2
        sub.release()
        sol2.jac = again.jac = None
        pruned = tuple(k for k in free if k in pruned or k in more)
        keep = tuple(k for k in free if k not in pruned)
        held.update({k: float(held_values.get(k, parameter_value(prior, k))) for k in more})
    if capped2:
        warnings.append(capped2)
    # the lowest training cost among the equation-error start, the first fit and the refit, on
    # the final weights and start states; the refit has fewer free coefficients and counts as
    # lower when the likelihood-ratio test (its cost rise over the colour-inflated chi-square
    # of the rejected ones) accepts the pruning
    full_refit = np.array([float(sol2.x[keep.index(k)]) if k in keep else held[k] for k in free])
    sub_cost = 0.5 * float(np.sum(sub.residuals(sol2.x) ** 2))
    # the first fit's own problem on the refit's final start states (its projection
    # linearised at the first fit): the fits compared on the same start states
    problem.x0 = sub.x0.copy()
    problem.start_sensitivity(theta, update=False)
    costs = {
        "equation-error start": _cost(problem, theta_start),
        "first fit": _cost(problem, theta),
    }
    if pruned:
        costs["refit"] = sub_cost
    from scipy.stats import chi2 as chi2_dist

    colour = 1.0
    if adequacy is not None and adequacy.channels:
        colour = max(1.0, float(np.median([c.inflation for c in adequacy.channels.values()])))
    accept = bool(pruned) and 2.0 * (sub_cost - costs["first fit"]) / colour <= float(
        chi2_dist.ppf(1.0 - PRUNE_LR_P, len(pruned))
    )
    if not pruned:
        kept = "first fit" if costs["first fit"] <= costs["equation-error start"] else "equation-error start"
        # the refit of every coefficient from the corrected start states is the first fit's
        # continuation: keep it unless it ended above the first fit
        if _cost(sub, sol2.x) <= costs["first fit"]:
            kept = "refit"
    elif accept and sub_cost <= costs["equation-error start"]:
        kept = "refit"
    else:
        kept = "first fit" if costs["first fit"] <= costs["equation-error start"] else "equation-error start"
    pruned_values = None
    if pruned:
        pruned_values = dict(zip(free, map(float, full_refit)))
    values = dict(zip(free, map(float, theta)))
    stderr_d = dict(zip(free, map(float, stderr)))
    white = dict(zip(free, map(float, unc.stderr_white)))
    quantile = dict(zip(free, map(float, quant)))
    interval_source = dict(zip(free, source))
    final_folds: dict[str, dict[str, float]] = {}
    if kept == "refit":
        unc2 = _no_intervals(len(keep), lag)
        folds2: list[np.ndarray] = []
        fold_labels: list[str] = []
        if options.intervals:  # the refit's Jacobian, intervals and folds (not for values only)
            # the Jacobian and sandwich parts the kept ones were judged on, when at this point
            if judged_at is not None:
                J2, p2 = judged_at
            else:
                J2 = sub.jacobian(sol2.x)
                p2 = SandwichParts.of(sub, sol2.x, J2, lag)
            judged_at = None
            r2 = sub.residuals(sol2.x)
            unc2 = p2.uncertainty()
            in_sig = input_noise_sigmas(records, sigmas)
            if np.any(in_sig > 0):
                extra = sub.input_noise_covariance(sol2.x, J2, in_sig, options.smooth_s)
                cov = unc2.covariance + extra
                unc2 = Uncertainty(
                    np.sqrt(np.maximum(np.diag(cov), 0.0)), unc2.stderr_white, cov, unc2.max_lag
                )
            groups2 = group_rows(sub, J2, r2, labels)
            folds2 = leave_one_out(sol2.x, J2, r2, groups2) if len(groups2.rows) >= 2 else []
            fold_labels = list(groups2.labels)
        se2 = at_least_white(unc2)
        q2 = np.full(len(keep), Z95)
        src2 = ["Cramer-Rao"] * len(keep)
        if adequacy is not None and adequacy.failed and len(folds2) >= JACKKNIFE_MIN and options.intervals:
            se_j = np.sqrt(np.maximum(np.diag(jackknife_covariance(folds2)), 0.0))
            q = t95(len(folds2) - 1)
            wider = q * se_j > Z95 * se2
            se2 = np.where(wider, se_j, se2)
            q2 = np.where(wider, q, q2)
            src2 = ["jackknife" if w_ else s_ for w_, s_ in zip(wider, src2)]
        for k, v, se, w_, qq, ss in zip(keep, sol2.x, se2, unc2.stderr_white, q2, src2):
            values[k], stderr_d[k], white[k] = float(v), float(se), float(w_)
            quantile[k], interval_source[k] = float(qq), ss
            verdict[k] = interval_verdict(float(v), float(se), float(qq))
        final_folds = {
            lab: {**{k: held[k] for k in pruned}, **dict(zip(keep, map(float, f)))}
            for lab, f in zip(fold_labels, folds2)
        }
        final_problem, final_theta, final_unc, final_sol = sub, sol2.x, unc2, sol2
        model_values = {k: (held[k] if k in pruned else values[k]) for k in free}
    else:
        if kept == "equation-error start":
            values = dict(zip(free, map(float, theta_start)))
            warnings.append(
                "the output-error fits ended above the cost of their equation-error start: the "
                "refined values are the equation-error estimate"
            )
        pruned = ()
        model_values = dict(values)
        final_folds = _folds_dict(groups, folds, free) if folds and kept == "first fit" else {}
        final_problem, final_theta, final_unc, final_sol = (
            problem,
            np.array([values[k] for k in free]),
            unc,
            sol,
        )
        for k in free:
            verdict[k] = interval_verdict(values[k], stderr_d[k], quantile[k])
    in_sig = input_noise_sigmas(records, sigmas)
    input_sigmas = dict(zip(("dr", "ds", "db"), map(float, in_sig)))
    nfev, njev = final_problem.nfev + sub.nfev, final_problem.njev + sub.njev
    rr = final_problem.residuals(final_theta)
    cost = 0.5 * float(np.sum(rr**2))
    rms = _channel_rms(final_problem, final_theta, sig)
    emit(progress, "refine", 1.0, "output-error refinement done")
    return RefineResult(
        free=free,
        start=dict(zip(free, map(float, theta_start))),
        values=values,
        model_values=model_values,
        stderr=stderr_d,
        stderr_white=white,
        ci95={k: ci95(values[k], stderr_d[k], quantile[k]) for k in free},
        verdict=verdict,
        pruned=pruned,
        sigmas=sig,
        sigma_source={c: ("residual" if c in raised else src[c]) for c in options.channels},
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
        channels=tuple(options.channels),
        reconstruction=options.reconstruction,
        surge=options.surge,
        noise_sigmas=dict(noise),
        sigma_raised=raised,
        warnings=warnings,
        adequacy=adequacy,
        kept=kept,
        costs=costs,
        first_values=first,
        pruned_values=pruned_values,
        held_from=held_from,
        started_from=started_from,
        start_values=dict(zip(free, map(float, theta_first))),
        folds=final_folds,
        first_folds=_folds_dict(groups, folds, free) if folds else {},
        interval_source=interval_source,
        quantile=quantile,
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
MC_NOISE = ("auto", "white", "residuals")
MC_BLOCK_S = 5.0  # block length of the residual bootstrap (s)


def block_bootstrap_index(n: int, block: int, rng: np.random.Generator) -> np.ndarray:
    """Indices 0..n-1 of a circular moving-block bootstrap: blocks of ``block`` consecutive
    samples starting at random positions, laid end to end to length ``n``."""
    block = max(1, min(int(block), n))
    starts = rng.integers(0, n, size=-(-n // block))
    idx = (starts[:, None] + np.arange(block)[None, :]).ravel()[:n]
    return idx % n


def bootstrap_residuals(e: np.ndarray, pick: np.ndarray, dt: float, rng: np.random.Generator) -> np.ndarray:
    """A block bootstrap of one channel's residuals ``e`` (NaN: no measurement there): ``e[pick]``
    when every sample is measured (``pick`` from :func:`block_bootstrap_index`), else the
    channel's own samples' residuals redrawn in blocks of about :data:`MC_BLOCK_S` of them and
    put back at those samples, 0 elsewhere (a channel logged more slowly than the grid: the
    fit counts it at its own samples only, and the zeros between must not dilute them)."""
    own = np.isfinite(e)
    if own.all():
        return e[pick]
    out = np.zeros_like(e)
    e_own = e[own]
    if e_own.size:
        block = max(2, round(MC_BLOCK_S / dt * e_own.size / e.size))
        out[own] = e_own[block_bootstrap_index(e_own.size, block, rng)]
    return out


def monte_carlo_refit(
    clean: Sequence[tuple[Record, Any]],
    prior: Vehicle,
    start: Mapping[str, float],
    names: Sequence[str],
    sigmas: Mapping[str, float],
    options: RefineOptions,
    out_sigmas: Mapping[str, float],
    in_sig: np.ndarray,
    stream: np.random.SeedSequence,
    noise: str = "white",
) -> list[float]:
    """One Monte Carlo seed (a task of :func:`monte_carlo`): the records flown by the refined
    model (``clean``: each record and its flight) with noise on the compared channels
    (``white``: of ``out_sigmas``; ``residuals``: a block bootstrap of the fit's residuals)
    and ``in_sig`` on the deflections, drawn from ``stream`` (a SeedSequence), refitted from
    ``start``. Returns the refitted values of ``names``."""
    rng = np.random.default_rng(stream)
    synth = []
    for rec, flown in clean:
        states = np.array(rec.states, dtype=float)
        u = np.array(rec.u, dtype=float)
        acc = None if rec.accelerations is None else np.array(rec.accelerations, dtype=float)
        if noise == "residuals":
            pick = block_bootstrap_index(rec.n, max(2, round(MC_BLOCK_S / rec.dt)), rng)
        for c in options.channels:
            if not rec.has(c) or (c in ACCELERATIONS and acc is None):
                continue
            model = np.asarray(flown[c], dtype=float)
            if noise == "residuals":
                noisy = model + bootstrap_residuals(measured_channel(rec, c) - model, pick, rec.dt, rng)
            else:
                noisy = model + rng.normal(0.0, out_sigmas[c], rec.n)
            if c == "u":
                u = noisy
            elif c in RECORD_INDEX:
                states[:, RECORD_INDEX[c]] = noisy
            elif acc is not None:
                acc[:, ACCELERATIONS.index(c)] = noisy
        defl = np.array(rec.deflections, dtype=float)
        if np.any(in_sig > 0):  # the logged inputs are noisy too (errors in variables)
            defl = defl + rng.normal(size=defl.shape) * in_sig[None, :]
        synth.append(dataclasses.replace(rec, states=states, deflections=defl, u=u, accelerations=acc))
    res = refine(synth, prior, start, names, sigmas, options)
    return [res.values[name] for name in names]


def monte_carlo_tasks(
    records: Sequence[Record],
    prior: Vehicle,
    result: RefineResult,
    n: int,
    seed: int | np.random.SeedSequence = 0,
    options: RefineOptions = RefineOptions(),
    noise: str = "auto",
) -> tuple[tuple[str, ...], str, list[tuple]]:
    """(the refitted coefficients, the noise model, one argument tuple of
    :func:`monte_carlo_refit` per seed) of :func:`monte_carlo`."""
    if noise not in MC_NOISE:
        raise InputError(
            f"unknown Monte Carlo noise {noise!r}", field="--monte-carlo", allowed=", ".join(MC_NOISE)
        )
    if noise == "auto":
        noise = "residuals" if result.adequacy is not None and result.adequacy.failed else "white"
    names = tuple(k for k in result.free if k not in result.pruned)
    fitted = prior.with_coefficients(result.model_values)
    clean = []
    for rec in records:
        x0 = np.append(
            smoothed_states(rec, options.smooth_s)[0], smoothed_channel(rec, "u", options.smooth_s)[0]
        )
        flown = replay(
            fitted, rec, x0, errors="return", surge=options.surge, reconstruction=options.reconstruction
        )
        if flown.meta["status"].ok:
            clean.append((rec, flown))
    if not clean:
        raise InputError(
            "the refined model diverges on every training record",
            field="--monte-carlo",
            allowed="a run whose refined model flies",
        )
    in_sig = input_noise_sigmas(records, result.input_sigmas)
    start = {k: result.values[k] for k in names}
    # the refits need only their values: no intervals (the fits do not depend on them)
    quick = dataclasses.replace(
        options, prune=False, max_nfev=8, intervals=False, start_at_prior=False, start_prior=()
    )
    sigmas = {**result.input_sigmas, **result.sigmas}
    # one task per seed, each with its own random stream: the same numbers on any executor
    tasks = [
        (clean, prior, start, names, sigmas, quick, dict(result.sigmas), in_sig, child, noise)
        for child in task_seeds(seed, n)
    ]
    return names, noise, tasks


def monte_carlo(
    records: Sequence[Record],
    prior: Vehicle,
    result: RefineResult,
    n: int,
    seed: int | np.random.SeedSequence = 0,
    options: RefineOptions = RefineOptions(),
    progress: Progress | None = None,
    cancel: threading.Event | None = None,
    executor: ExecutorSpec | None = None,
    noise: str = "auto",
    timings: list[TaskTiming] | None = None,
) -> dict[str, Any]:
    """The spread of the refined coefficients over ``n`` noise seeds (a parametric
    bootstrap that works for simulated and logged records alike): each record's
    inputs are flown with the refined model from the record's smoothed start, noise is
    added to the compared channels, and the kept coefficients are refitted from the
    refined values. ``noise``: ``white`` (of the fit's sigma_c), ``residuals`` (a moving-block
    bootstrap of the fit's own residuals, blocks of :data:`MC_BLOCK_S` taken at the same
    instants in every channel, so the draws keep the residuals' colour and their
    correlation across channels) or ``auto`` (``residuals`` when the adequacy tests failed,
    else ``white``). Draw k uses child k of ``seed`` (an int or a ``numpy.random.SeedSequence``)
    and is refitted on ``executor`` (default: in this process), so the draws are independent
    and the numbers do not depend on where they ran. Returns the summary stored in
    ``result.monte_carlo``: ``n``, ``noise``, ``stderr`` per coefficient, ``ratio`` (MC /
    analytic), ``median_ratio``, ``disagree`` (ratio outside 1/2 .. 2). ``timings``: a list
    that gets each seed's :class:`~auvtui.executor.TaskTiming` (measured where it ran)."""
    names, noise, tasks = monte_carlo_tasks(records, prior, result, n, seed, options, noise)
    emit(progress, "refine", 0.0, f"Monte Carlo over {n} seeds on {(executor or INLINE).describe()}")

    def done(k: int, total: int) -> None:
        emit(progress, "refine", k / max(total, 1), f"Monte Carlo seed {k} of {total} refitted")

    try:
        with open_executor(executor or INLINE, tasks=n) as pool:
            draws = run_tasks(pool, monte_carlo_refit, tasks, cancel=cancel, done=done, timings=timings)
    except Cancelled:
        raise Cancelled("Monte Carlo cancelled") from None
    D = np.array(draws)
    sd = D.std(axis=0, ddof=1) if n > 1 else np.full(len(names), math.nan)
    ratio = {
        k: float(sd[j] / result.stderr[k]) if result.stderr[k] > 0 else math.nan for j, k in enumerate(names)
    }
    finite = [r for r in ratio.values() if math.isfinite(r)]
    summary = {
        "n": int(n),
        "noise": noise,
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
        if not c.excited or c.identified is None or c.selected is False:
            continue
        if c.name in CONTROL_INPUT and not moved[CONTROL_INPUT[c.name]]:
            continue
        if TERM_BY_NAME[c.name].is_constant or (math.isfinite(c.vif) and c.vif <= vmax):
            out.append(c.name)
    return tuple(out)


def undetermined(identification: Identification, coefficients: Sequence[str]) -> tuple[str, ...]:
    """The coefficients the equation error cannot tell from zero (its 95 % interval includes
    zero or is wider than the value): the refinement's first fit starts them at the prior's
    value. From two horizontal zigzags heave and pitch are barely excited (Z_w +0.004 for -0.3,
    M_w +0.0006 for +0.1, their intervals [-0.41, 0.42] and [-0.006, 0.007]): a fit started
    there ended wherever the flat valley of those terms let it, with the intervals and the
    pruning of that point."""
    out = []
    for k in coefficients:
        c = identification.coefficients[k]
        if c.identified is not None and c.stderr is not None and interval_verdict(c.identified, c.stderr):
            out.append(k)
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
    seed: int | np.random.SeedSequence = 0,
    chooser: Chooser | None = None,
    executor: ExecutorSpec | None = None,
    latency: Sequence[str] = (),
) -> Identification:
    """``identification`` (equation error) refined by output error on ``records``: a
    new Identification whose coefficients carry the refined values, output-error
    stderr and 95 % intervals, and the interval verdict as their identifiability;
    ``.refinement`` holds the :class:`RefineResult` and the model it applies. ``chooser``:
    see :func:`refine`. ``latency``: channels whose latency is estimated along
    (:mod:`auvtui.ident.refine.latency`)."""
    ident_options = identification.options
    options = refine_options(ident_options, records, sigmas, options)
    coefficients = free_coefficients(identification, records)
    physical = free_parameters(ident_options, prior)
    free = coefficients + physical
    moved = moved_surfaces(records)
    # every free coefficient has an identified value (free_coefficients)
    start = {k: v for k in coefficients if (v := identification.coefficients[k].identified) is not None}
    options = dataclasses.replace(options, start_prior=undetermined(identification, coefficients))
    # the terms stepwise selection left out are 0 in the model the refinement flies
    # (and the geometry the equation error estimated: the strip cross-flow extent)
    left_out = identification.left_out() | identification.geometry
    base = prior.with_coefficients(left_out) if left_out else prior
    if latency:  # the latencies of these channels estimated along (auvtui.ident.refine.latency)
        from .latency import refine_with_latency

        res, records = refine_with_latency(
            refine, records, base, start, free, latency, sigmas, options, progress, cancel, chooser
        )
    else:
        res = refine(records, base, start, free, sigmas, options, progress, cancel, chooser)
    if monte_carlo_n > 0:
        res.monte_carlo = monte_carlo(
            records, base, res, monte_carlo_n, seed, options, progress, cancel, executor=executor
        )
    coefs = {}
    for name, c in identification.coefficients.items():
        if name not in res.values and c.selected is False:
            coefs[name] = c
            continue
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
        q = res.quantile.get(name, Z95)
        verdict = res.verdict[name] or precision_verdict(
            res.values[name], res.stderr[name], getattr(identification.options, "interval_pct", 5.0), q
        )
        reason = verdict
        held = None
        if name in res.pruned:
            if res.held_from == "prior":
                reason += "; kept at the prior in the refined model"
            else:
                held = res.model_values[name]
                reason += f"; the refined model holds its value in the {res.held_from}"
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
            uncertainty="output-error"
            + (" jackknife" if res.interval_source.get(name) == "jackknife" else ""),
            identifiable=not verdict,
            reason=reason,
            stderr_mc=mc,
            # what apply_to puts in the model: the prior for a pruned or implausible value
            kept_at_prior=(name in res.pruned and held is None)
            or not plausible_prime(res.model_values[name]),
            held=held,
        )
    for name in physical:
        coefs[name] = _physical_result(name, prior, res, identification)
    return dataclasses.replace(
        identification,
        coefficients=coefs,
        refinement=res,
        seconds=identification.seconds + res.seconds,
        warnings=list(identification.warnings) + list(res.warnings),
    )


def parameter_value(vehicle: Vehicle, name: str) -> float:
    """The prior's value of a free parameter: a coefficient, an added-mass term, h or z_G."""
    if name in PHYSICAL:
        return float(getattr(vehicle, name))
    if name in vehicle.added_mass:
        return float(vehicle.added_mass[name])
    return float(vehicle.coefficients[name])


#: the equation each physical parameter is reported under, and what it stands for
_PHYSICAL_ROLE = {"h": ("K", "restoring m g h (roll and pitch)"), "z_G": ("K", "rigid-body m z_G terms")}


def _physical_result(name: str, prior: Vehicle, res: RefineResult, identification: Identification) -> Any:
    """A freed physical parameter (h, z_G, an added-mass term) as a coefficient result."""
    from ...model.dynamics import ADDED_MASS_BY_NAME, DOFS6
    from ..identify import CoefficientResult

    if name in ADDED_MASS_BY_NAME:
        a = ADDED_MASS_BY_NAME[name]
        dof, regressor = DOFS6[a.row], "added mass (Eq. 1)"
    else:
        dof, regressor = _PHYSICAL_ROLE[name]
    verdict = res.verdict[name] or precision_verdict(
        res.values[name], res.stderr[name], getattr(identification.options, "interval_pct", 5.0)
    )
    reason = verdict + ("; kept at the prior in the refined model" if name in res.pruned else "")
    return CoefficientResult(
        name,
        dof,
        regressor,
        parameter_value(prior, name),
        res.values[name],
        math.nan,
        math.nan,
        True,
        not verdict,
        reason or "freed in output error",
        stderr=res.stderr[name],
        ci95=res.ci95[name],
        uncertainty="output-error",
        start=parameter_value(prior, name),
        verdict="identified" if not verdict else "not identifiable",
        reference_is_truth=next(iter(identification.coefficients.values())).reference_is_truth
        if identification.coefficients
        else True,
        kept_at_prior=name in res.pruned,
    )


#: ``inputs: auto`` reconstructs the servo path for records logged at this interval or longer
#: (33 Hz or slower): at 50 Hz linear interpolation leaves 0.05 bound sd of bias on the
#: rich-training fit, at 10 Hz 1.5 (benchmarks/bench_input_bias.py)
AUTO_SERVO_MIN_DT = 0.03


def refine_options(
    ident_options: Any,
    records: Sequence[Record],
    sigmas: Mapping[str, float] | None,
    options: RefineOptions,
) -> RefineOptions:
    """The refinement's settings for these identification options and records: surge
    flown in 6-DOF, the input reconstruction (``auto``: the servo path for simulated records
    with clean deflections logged at :data:`AUTO_SERVO_MIN_DT` or slower, linear otherwise) and the channels compared (``auto``: the
    defaults, u in 6-DOF, and z when every record has it and its noise level is given; the
    accelerometer channels when listed); the first fit's start at the prior on logs only."""
    model = getattr(ident_options, "model", "5dof")
    surge = model == "6dof"
    inputs = getattr(ident_options, "inputs", "auto")
    if inputs == "auto":
        clean = not np.any(input_noise_sigmas(records, sigmas) > 0)
        slow = min(r.dt for r in records) >= AUTO_SERVO_MIN_DT
        inputs = "servo" if clean and slow and not any(r.is_log for r in records) else "linear"
    listed = getattr(ident_options, "output_channels", None)
    given = dict(sigmas or {})
    if listed is not None:
        channels = tuple(listed)
        for c in channels:
            if not any(r.has(c) for r in records):
                raise InputError(
                    f"channel {c} is in no training record",
                    field="identification.output_channels",
                    allowed="channels the training logs have",
                )
    else:
        # depth when every record has it and its noise is given; the accelerometer channels
        # only when listed (they add about 5 % of information for half again the replay work)
        channels = CHANNELS + (("u",) if surge else ())
        if all(r.has("z") for r in records) and given.get("z", 0.0) > 0.0:
            channels = channels + ("z",)
    # the first fit may start at the prior only on logs: there the prior is a user's rough
    # model; a simulated run was made by the prior, and a fit started at the answer measures
    # nothing (rich-training at 10 Hz: median error 0.703 % from the truth, 0.489 % from the
    # equation-error estimate, which is where a real fit starts)
    at_prior = options.start_at_prior and any(r.is_log for r in records)
    return dataclasses.replace(
        options, surge=surge, reconstruction=inputs, channels=channels, start_at_prior=at_prior
    )
