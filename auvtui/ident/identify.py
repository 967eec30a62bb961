"""Identification of the viscous coefficients: the paper's Eq. (7)-(9), with identifiability.

For each equation (DOF) the paper moves everything known to the left side and
writes the rest as coefficients times regressors, non-dimensional (prime)::

    Eq. (7), sway:  (m' - Y_vdot') v_dot' - Y_pdot' p_dot' - Y_rdot' r_dot'
                    + m' u' r' - m' w' p'                       = Y(k) . C_Y

and likewise heave, roll, pitch, yaw (:func:`targets`); Eq. (8)-(9) are the
regressor rows ``Y(k)`` (:func:`regressor_matrix`, the simulator's own
:func:`auvtui.model.dynamics.regressors`) and coefficient vectors ``C_Y ...``. Prime
variables: v' = v/U, p' = p L/U, v_dot' = v_dot L/U^2, p_dot' = p_dot L^2/U^2,
forces / (0.5 rho L^2 U^2), moments / (0.5 rho L^3 U^2); the restoring term
becomes m' g h / U^2.

Accelerations come from the data by one of :data:`DERIVATIVE_METHODS`:

* ``paper``: forward differences (x(k+1) - x(k)) / h, regressors at k (Eq. 7 exactly);
* ``central``: 4th-order central differences, regressors at the same sample;
* ``savgol``: Savitzky-Golay smoothing and derivative (scipy), regressors smoothed alike;
* ``measured``: the logged accelerations (as an IMU / model log gives them);
* ``auto`` (the default): ``savgol`` for measured data (a log, or a run through a noisy
  measurement model), ``central`` for noise-free simulated runs. The Savitzky-Golay window
  ``savgol_window_s: null`` is chosen from the sample interval (:func:`auto_savgol_window_s`).

Measured data are despiked first (Hampel filter, :mod:`auvtui.data.conditioning`; ``despike:
auto | on | off``).

Identifiability (design notes sections 2-3): a coefficient's *force share* is
RMS(coefficient x regressor) / RMS(total hydrodynamic force of its DOF) over the
training data, with the identified coefficients; its *variance inflation factor*
is VIF_j = 1 / (1 - R_j^2) of its regressor against the others (diagonal of the
inverse correlation matrix); per DOF the *condition number* of the RMS-scaled
regressor matrix. A coefficient is *identifiable* when its regressor is excited,
its share is at least ``share_threshold_pct`` and its VIF at most
``vif_threshold``; otherwise the reason is given instead of an error. A VIF above
10 (the usual rule of thumb) is reported as *collinear*: noise-free data still
pins such a value down, noisy data will not.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import Cancelled, InputError
from ..model.dynamics import ADDED_MASS_BY_NAME, DOF_NAMES, DOFS, TERM_BY_NAME, TERMS_BY_DOF
from ..model.vehicle import CROSS_FLOW_EXTENT, MAX_PRIME, Vehicle
from ..progress import ProgressCallback, emit
from .equation import (  # noqa: F401 - the data side of Eq. (7)-(9), importable from here as before
    AUTO_SAVGOL_WINDOW_S,
    EXCITATION_FLOOR,
    ID_CHANNELS,
    LOW_SURGE_FRACTION,
    SURGE_VARIATION_PCT,
    PrimeData,
    auto_savgol_window_s,
    condition,
    estimate_accelerations,
    prime_data,
    record_channels,
    regressor_matrix,
    resolve_derivatives,
    resolve_refine,
    savgol_window_samples,
    surge_warning,
    targets,
    vif,
)
from .options import DERIVATIVE_METHODS, DESPIKE_MODES, REFINE_METHODS, IdentifyOptions  # noqa: F401
from .results import (  # noqa: F401 - the results, importable from here as before
    COLLINEAR_VIF,
    EQUATION_VERDICTS,
    VERDICTS,
    CoefficientResult,
    DofResult,
    Identification,
)
from .solvers import FitDiagnostics, fit_linear
from .stepwise import StepwiseResult, stepwise
from .termsets import (
    SELECT,
    SEVERAL_SPEEDS,
    TermSet,
    free_parameters,
    identified_dofs,
    replaced_terms,
    speed_spread,
    term_set,
)
from .uncertainty import ci95, interval_verdict, precision_verdict, sandwich

PRIOR_UNEXPLAINED_PCT = 10.0  # a kept equation whose prior leaves more than this unexplained warns


def prior_mismatch_warnings(
    data: PrimeData, T: dict[str, np.ndarray], vehicle: Vehicle, options: IdentifyOptions
) -> list[str]:
    """Partial identification check: every equation *not* in ``options.dofs`` keeps the
    prior's (``vehicle``'s) coefficients. When the training data excite that equation
    and the prior leaves more than :data:`PRIOR_UNEXPLAINED_PCT` of its left side
    unexplained, and a least-squares fit of its own terms would leave under half of
    that, the prior disagrees with the data: the coupled model mixes identified and
    wrong equations (a lateral-only fit on foreign data made the coupled roll
    diverge), so say which equation and by how much."""
    out = []
    for dof in DOFS:
        if dof in options.dofs:
            continue
        y = T[dof]
        scale = float(np.sqrt(np.mean(y * y)))
        names = [t.name for t in TERMS_BY_DOF[dof] if t.group in ("seed", "extension", "constant")]
        X = regressor_matrix(data, names)
        if not scale > EXCITATION_FLOOR or not np.all(np.isfinite(X)):
            continue
        c = np.array([vehicle.coefficients.get(n, 0.0) for n in names])
        prior_pct = 100.0 * float(np.sqrt(np.mean((y - X @ c) ** 2))) / scale
        sol, *_ = np.linalg.lstsq(X, y, rcond=None)
        fit_pct = 100.0 * float(np.sqrt(np.mean((y - X @ sol) ** 2))) / scale
        if prior_pct > PRIOR_UNEXPLAINED_PCT and fit_pct < 0.5 * prior_pct:
            out.append(
                f"equation {dof} ({DOF_NAMES[dof]}) is not identified and keeps the prior "
                f"coefficients of {vehicle.name}, which leave {prior_pct:.0f} % of its "
                f"left side unexplained on the training data (a fit of its own terms "
                f"leaves {fit_pct:.0f} %): the prior disagrees with the data, so the coupled "
                f"identified model may be wrong or diverge; add {dof} to "
                "identification.dofs"
            )
    return out


def _regression_stderr(X: np.ndarray, y: np.ndarray, w: np.ndarray, c0: float | None) -> np.ndarray:
    """Standard errors of the regression coefficients ``w`` (and the intercept ``c0``,
    last) of ``y ~ X w + c0``: the least-squares covariance at the estimate, corrected
    for coloured residuals (:func:`auvtui.ident.uncertainty.sandwich`). For the SVR it is
    the covariance of the least-squares fit through the same point, an approximation;
    it does not see the bias noisy regressors cause (errors in variables)."""
    G = X if c0 is None else np.column_stack([X, np.ones(len(X))])
    e = y - X @ w - (0.0 if c0 is None else c0)
    if len(e) <= G.shape[1] or not np.all(np.isfinite(e)):
        return np.full(G.shape[1], math.nan)
    return sandwich([(e, G)]).stderr


def has_propeller(results: Sequence) -> bool:
    """Whether every record logs the propeller speed (``rpm``): thrust and torque terms
    then come from it (:func:`auvtui.ident.termsets.full_term_set`)."""
    return bool(results) and all(getattr(r, "rpm", None) is not None for r in results)


def _select(
    data: PrimeData, names: tuple[str, ...], y: np.ndarray, extent: float = 1.0
) -> tuple[tuple[str, ...], tuple[str, ...], StepwiseResult]:
    """(terms kept, terms left out, the selection) of one equation by stepwise regression
    (:mod:`auvtui.ident.stepwise`): the constant terms are the intercept, always in; an
    unexcited term is left for the fit to report as such."""
    X = regressor_matrix(data, names, extent)
    rms = np.sqrt(np.mean(X * X, axis=0))
    const = [n for n in names if TERM_BY_NAME[n].is_constant]
    cand = [k for k, n in enumerate(names) if n not in const and rms[k] > EXCITATION_FLOOR]
    quiet = [n for k, n in enumerate(names) if n not in const and not rms[k] > EXCITATION_FLOOR]
    sel = stepwise(X[:, cand], y, intercept=bool(const))
    chosen = {names[cand[j]] for j in sel.selected}
    keep = tuple(n for n in names if n in chosen or n in const or n in quiet)
    return keep, tuple(n for n in names if n not in keep), sel


def zero_result(
    name: str, dof: str, reason: str, reference: Vehicle, reference_is_truth: bool
) -> CoefficientResult:
    """A term the identified model holds at 0 (``reason`` says why): not identifiable, not
    selected."""
    return CoefficientResult(
        name,
        dof,
        TERM_BY_NAME[name].regressor,
        reference.coefficients.get(name),
        0.0,
        0.0,
        math.nan,
        True,
        False,
        f"{reason}: 0 in the identified model",
        verdict="not identifiable",
        reference_is_truth=reference_is_truth,
        selected=False,
    )


def left_out_result(
    name: str, dof: str, selection: StepwiseResult, reference: Vehicle, reference_is_truth: bool
) -> CoefficientResult:
    """A term stepwise selection left out: 0 in the identified model."""
    reason = f"left out by stepwise selection (least PSE {selection.pse:.3g})"
    return zero_result(name, dof, reason, reference, reference_is_truth)


def replaced_result(
    name: str, by: str, dof: str, reference: Vehicle, reference_is_truth: bool
) -> CoefficientResult:
    """A seed term a structure replaces (``by`` takes its place): 0 in the identified model."""
    reason = f"replaced by {by} ({TERM_BY_NAME[by].regressor})"
    return zero_result(name, dof, reason, reference, reference_is_truth)


#: the equations whose own inertia (the diagonal added-mass term) the equation error can
#: estimate: their restoring moment m g h fixes the scale (see :func:`added_mass_corrected`)
EE_INERTIA_ROWS = ("K", "M")


def added_mass_corrected(
    data: PrimeData,
    dof: str,
    X: np.ndarray,
    names: Sequence[str],
    y: np.ndarray,
    vehicle: Vehicle,
    freed: Sequence[str],
) -> tuple[np.ndarray, dict[str, float]]:
    """The left side of equation ``dof`` with the freed added-mass terms of its row estimated
    along: the left side was formed with the prior's mass matrix, so an added-mass term that is
    off by d adds d x its acceleration to it (Eq. 1: M_prior acc = M_true acc + (added_true -
    added_prior) acc_col). The joint least-squares fit on the regressors and these
    accelerations gives d; the left side minus the d x acceleration columns is returned
    (least squares on it gives the joint fit's coefficients) with the added-mass values
    (prior + d, prime).

    A row's own inertia (its diagonal term) is estimated only in the restoring rows K and M:
    an equation of motion holds at any scale, and in Y, Z and N the only fixed terms that
    would set the scale (m u r, m u q, (Iy - Ix) p q) are the seed's regressors or nearly
    zero, so the diagonal term and the row's coefficients would trade against each other
    (scaled together they predict the same motion); m g h fixes K's and M's scale."""
    row = DOFS.index(dof) if dof in DOFS else None
    mine = [
        a
        for a in (ADDED_MASS_BY_NAME[n] for n in freed)
        if a.row == row and (a.col != a.row or dof in EE_INERTIA_ROWS)
    ]
    if not mine:
        return y, {}
    A = np.column_stack([data.acc[:, a.col] for a in mine])
    cols = [X] + ([np.ones((len(y), 1))] if any(TERM_BY_NAME[n].is_constant for n in names) else [])
    full = np.column_stack(cols + [A])
    scale = np.sqrt(np.mean(full * full, axis=0))
    scale[scale == 0] = 1.0
    beta = np.linalg.lstsq(full / scale, y, rcond=None)[0] / scale
    d = beta[-len(mine) :]
    return y - A @ d, {a.name: float(vehicle.added_mass[a.name] + d[k]) for k, a in enumerate(mine)}


#: the extents (fractions of L) tried for the strip cross-flow integrals: a hull's effective
#: cross-flow length is not its nominal length (rounded ends carry little, fins and a shroud
#: add at the tail, and a prior's L may be another vehicle's)
STRIP_EXTENTS = tuple(0.6 + 0.05 * k for k in range(25))  # 0.6 .. 1.8


def strip_extent(
    data: PrimeData,
    structure: TermSet,
    T: dict[str, np.ndarray],
    dofs: Sequence[str],
    vehicle: Vehicle,
    freed: Sequence[str] = (),
) -> float | None:
    """The extent e (stations -e L/2 .. e L/2) of the strip cross-flow integrals by profile
    least squares: for a given e every equation with a strip term is fitted by least squares
    (with the freed added mass of its row, as the fit itself); the criterion is the sum over
    those equations of n log(residual sum of squares), the Gaussian likelihood with each
    equation's own noise level. Its least value on :data:`STRIP_EXTENTS` is refined by
    Brent's method between the neighbours. None when the structure has no strip term. The
    extent enters the regressors nonlinearly (where the pivot point lies on the hull), so it
    is found here once and then held, like the prior's mass properties."""
    from scipy.optimize import minimize_scalar

    eqs = [d for d in dofs if any(TERM_BY_NAME[n].group == "strip_cross_flow" for n in structure.of(d))]
    if not eqs:
        return None

    def criterion(e: float) -> float:
        total = 0.0
        for dof in eqs:
            names = structure.of(dof)
            X = regressor_matrix(data, names, e)
            y, _ = added_mass_corrected(data, dof, X, names, T[dof], vehicle, freed)
            cols = [X] + ([np.ones((len(y), 1))] if any(TERM_BY_NAME[n].is_constant for n in names) else [])
            G = np.column_stack(cols)
            ok = np.all(np.isfinite(G), axis=1) & np.isfinite(y)
            scale = np.sqrt(np.mean(G[ok] ** 2, axis=0))
            scale[~(scale > 0)] = 1.0
            beta = np.linalg.lstsq(G[ok] / scale, y[ok], rcond=None)[0]
            rss = float(np.sum((y[ok] - (G[ok] / scale) @ beta) ** 2))
            total += int(ok.sum()) * math.log(max(rss, 1e-300))
        return total

    crit = [criterion(e) for e in STRIP_EXTENTS]
    j = int(np.argmin(crit))
    lo, hi = STRIP_EXTENTS[max(j - 1, 0)], STRIP_EXTENTS[min(j + 1, len(crit) - 1)]
    found = minimize_scalar(criterion, bounds=(lo, hi), method="bounded", options={"xatol": 1e-7})
    return float(found.x) if found.success and found.fun <= crit[j] else float(STRIP_EXTENTS[j])


@dataclass
class EquationFit:
    """One equation's regression, Eq. (7) = Eq. (8)-(9) x the coefficients: the values of
    its terms ``names`` (regressors ``X``), the indices of the excited terms and of the
    constant ones (the intercept), the fit's diagnostics, its condition number, VIFs and
    standard errors, and the equation's verdict (one of EQUATION_VERDICTS) with its note."""

    names: tuple[str, ...]
    X: np.ndarray
    values: np.ndarray
    excited: list[int]
    const: list[int]
    diag: FitDiagnostics | None
    cond: float
    vifs: np.ndarray
    stderrs: dict[str, float]
    failed: bool
    verdict: str
    note: str

    def share_pct(self) -> list[float]:
        """Each term's share of the equation's hydrodynamic force (RMS over the samples)."""
        X, values = self.X, self.values
        force = X @ np.where(np.isfinite(values), values, 0.0)
        total = float(np.sqrt(np.mean(force**2)))
        out = []
        for k in range(len(self.names)):
            part = float(np.sqrt(np.mean((X[:, k] * values[k]) ** 2)))
            out.append(100.0 * part / total if total > 0 and math.isfinite(part) else 0.0)
        return out


def _equation_verdict(diag: FitDiagnostics | None, failed: bool) -> tuple[str, str]:
    """(verdict, note) of an equation's fit."""
    if failed and diag is not None:
        note = (
            f"the {diag.solver} fit did not converge (try a smaller C or a larger "
            "epsilon): its values are not estimates"
        )
        return "failed", note
    if diag is None:
        return "not excited", "no term of this equation is excited by the training data"
    if diag.fallback:
        return "fallback", f"{diag.fallback_reason}: the values are from the {diag.fallback} fallback"
    return "converged", ""


def fit_equation(
    names: tuple[str, ...],
    X: np.ndarray,
    y: np.ndarray,
    options: IdentifyOptions,
    cancel: threading.Event | None = None,
) -> EquationFit:
    """Fit one equation: ``y`` (its left side, Eq. 7) on the regressors ``X`` of the terms
    ``names``; the unexcited terms stay 0, the constant ones are the intercept."""
    rms = np.sqrt(np.mean(X * X, axis=0)) if len(names) else np.zeros(0)
    const = [k for k, n in enumerate(names) if TERM_BY_NAME[n].is_constant]
    excited = [k for k, n in enumerate(names) if k not in const and rms[k] > EXCITATION_FLOOR]
    values = np.zeros(len(names))
    diag = None
    stderrs: dict[str, float] = {}
    vifs = np.full(len(names), np.nan)
    cond = math.nan
    if excited:
        Xe = X[:, excited]
        w, c0, diag = fit_linear(
            Xe,
            y,
            solver=options.solver,
            constant=1.0 if const else None,
            C=options.C,
            epsilon=options.epsilon,
            ridge_alpha=options.ridge_alpha,
            cancel=cancel,
        )
        values[excited] = w
        for k in const:
            values[k] = c0
        scaled = Xe / rms[excited]
        sv = np.linalg.svd(scaled, compute_uv=False)
        cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
        vifs[excited] = vif(Xe)
        ses = _regression_stderr(Xe, y, values[excited], values[const[0]] if const else None)
        for j, k in enumerate(excited):
            stderrs[names[k]] = float(ses[j])
        for k in const:
            stderrs[names[k]] = float(ses[-1])
    failed = diag is not None and (not diag.converged or not np.all(np.isfinite(values)))
    verdict, note = _equation_verdict(diag, failed)
    return EquationFit(names, X, values, excited, const, diag, cond, vifs, stderrs, failed, verdict, note)


def _screen(
    fit: EquationFit, k: int, share: float, options: IdentifyOptions
) -> tuple[bool, float, bool, str]:
    """(excited, VIF, identifiable so far, reason) of term ``k`` of ``fit``, before its
    interval is looked at: excitation, the fit, the share and the VIF."""
    threshold = options.share_threshold_pct
    if k in fit.const:
        excited = bool(fit.excited)
        ok = excited and not fit.failed and share >= threshold
        if fit.failed:
            reason = "the fit did not converge"
        elif not ok:
            reason = f"share {share:.2g} % < {threshold:g} % (fitted as the intercept)"
        else:
            reason = "constant at constant speed: fitted as the intercept"
        return excited, math.nan, ok, reason
    vif_k = float(fit.vifs[k])
    if k not in fit.excited:
        regressor = TERM_BY_NAME[fit.names[k]].regressor
        return False, vif_k, False, f"not excited: regressor {regressor} is zero in the training data"
    if fit.failed:
        return True, vif_k, False, "the fit did not converge"
    if not share >= threshold:
        return True, vif_k, False, f"share {share:.2g} % < {threshold:g} %"
    if not vif_k <= options.vif_threshold:
        return True, vif_k, False, f"collinear: VIF {vif_k:.3g} > {options.vif_threshold:g}"
    return True, vif_k, True, ""


def coefficient_result(
    fit: EquationFit,
    k: int,
    share: float,
    dof: str,
    options: IdentifyOptions,
    reference: Vehicle,
    reference_is_truth: bool,
) -> CoefficientResult:
    """The verdict on term ``k`` of an equation's fit: screened (:func:`_screen`), then its
    equation-error interval judged, then its value checked for plausibility."""
    name = fit.names[k]
    excited, vif_k, ok, reason = _screen(fit, k, share, options)
    value = float(fit.values[k]) if excited else None
    se = fit.stderrs.get(name) if value is not None else None
    if ok and se is not None and value is not None:
        interval = interval_verdict(value, se) or precision_verdict(value, se, options.interval_pct)
        if interval:
            ok, reason = False, f"equation-error {interval}"
    if not excited:
        verdict = "not excited"
    elif fit.failed:
        verdict = "fit failed"
    elif value is not None and not abs(value) <= MAX_PRIME:
        verdict, ok = "implausible", False
        reason = (
            f"implausible: |{value:.3g}| > {MAX_PRIME:g} in prime units (the "
            "identified model keeps the reference value)"
        )
    else:
        verdict = "identified" if ok else "not identifiable"
    return CoefficientResult(
        name,
        dof,
        TERM_BY_NAME[name].regressor,
        reference.coefficients.get(name),
        value,
        share,
        vif_k,
        excited,
        ok,
        reason,
        stderr=se,
        ci95=ci95(value, se) if se is not None and value is not None else None,
        uncertainty="equation-error" if se is not None else "",
        verdict=verdict,
        reference_is_truth=reference_is_truth,
    )


def _check_request(results: Sequence, options: IdentifyOptions) -> None:
    if not results:
        raise InputError("no training data", field="training", allowed="at least one maneuver")
    for name in options.terms if isinstance(options.terms, tuple) else ():
        if name not in TERM_BY_NAME:
            raise InputError(
                f"unknown coefficient name {name!r}",
                field="identification.terms",
                allowed=", ".join(TERM_BY_NAME),
            )


def _derivatives_used(method: str, results: Sequence, options: IdentifyOptions) -> str:
    """The derivative method as the report names it (a Savitzky-Golay window in s and samples)."""
    if method != "savgol":
        return method
    win = savgol_window_samples(options.savgol_window_s, results[0].dt, options.savgol_order)
    return f"savgol {win * results[0].dt:.3g} s ({win} samples, order {options.savgol_order})"


def identify(
    results: Sequence,
    vehicle: Vehicle,
    options: IdentifyOptions = IdentifyOptions(),
    reference: Vehicle | None = None,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
    reference_is_truth: bool | None = None,
) -> Identification:
    """Identify the coefficients of ``options.dofs`` from pooled training runs.

    ``vehicle`` supplies the known terms (mass, inertia, added mass, h);
    ``reference`` (default: ``vehicle``) supplies the reference values reported
    next to the identified ones. ``results`` are Records (:class:`~auvtui.data.record.Record`) (or
    SimResults); ``reference_is_truth`` (default: no result is a log, ``Record.is_log``) says
    whether the reference is the truth the data came from, so that an error % means
    something; for measured logs it is only the prior and no error % is given.

    Each equation is fitted on its own (:func:`fit_equation`), then each of its
    coefficients is judged (:func:`coefficient_result`)."""
    started = time.perf_counter()
    original = results
    reference = vehicle if reference is None else reference
    _check_request(results, options)
    if reference_is_truth is None:
        reference_is_truth = not any(getattr(r, "is_log", False) for r in results)
    truth = bool(reference_is_truth)
    warnings: list[str] = []
    method = resolve_derivatives(options.derivatives, results)
    used = _derivatives_used(method, results, options)
    results, despiked = condition(results, options)
    data = prime_data(
        results, method, options.savgol_window_s, options.savgol_order, warnings=warnings, g=vehicle.g
    )
    spread = speed_spread(results)
    several = spread >= SEVERAL_SPEEDS
    if "speed_damping" in options.extra_terms and not several:
        warnings.append(
            f"speed_damping: the training surge spans {100 * spread:.0f} % of its mean (less than "
            f"{100 * SEVERAL_SPEEDS:.0f} %): at one speed the speed-independent damping is the "
            "u-proportional damping, so it is not added; train at several speeds"
        )
    structure = term_set(options, has_propeller(results), several)
    dof_list = identified_dofs(options)
    most_terms = max(len(structure.of(d)) for d in dof_list)
    if data.n < max(20, 2 * most_terms + 2):
        raise InputError(
            f"{data.n} samples per equation are too few to identify {most_terms} coefficients",
            field="training",
            allowed="longer or more maneuvers (at least 20 samples, and twice the number of coefficients)",
        )
    # each sample is scaled by its own surge speed, so records of any speeds pool directly
    T = targets(data, vehicle, surge=options.model == "6dof")
    coefs: dict[str, CoefficientResult] = {}
    dofs: dict[str, DofResult] = {}
    selections: dict[str, StepwiseResult] = {}
    freed_added_mass = tuple(n for n in free_parameters(options, vehicle) if n in ADDED_MASS_BY_NAME)
    added_mass: dict[str, float] = {}
    extent = strip_extent(data, structure, T, dof_list, vehicle, freed_added_mass)
    geometry = {} if extent is None else {CROSS_FLOW_EXTENT: extent}
    length = vehicle.cross_flow_extent if extent is None else extent
    for i, dof in enumerate(dof_list):
        if cancel is not None and cancel.is_set():
            raise Cancelled("identification cancelled")
        names = structure.of(dof)
        emit(
            progress,
            "identify",
            i / len(dof_list),
            f"identifying {dof} ({len(names)} terms)",
            equation=dof,
        )
        left_out: tuple[str, ...] = ()
        if options.terms == SELECT and names:
            names, left_out, selections[dof] = _select(data, names, T[dof], length)
        X = regressor_matrix(data, names, length)
        target = T[dof]
        if freed_added_mass:
            target, found = added_mass_corrected(data, dof, X, names, target, vehicle, freed_added_mass)
            added_mass |= found
        fit = fit_equation(names, X, target, options, cancel)
        for k, share in enumerate(fit.share_pct()):
            coefs[names[k]] = coefficient_result(fit, k, share, dof, options, reference, truth)
            if dof in selections:
                coefs[names[k]] = dataclasses.replace(coefs[names[k]], selected=True)
        for name in left_out:
            coefs[name] = left_out_result(name, dof, selections[dof], reference, truth)
        for name, by in replaced_terms(options).items():
            if TERM_BY_NAME[name].dof == dof and by in names:
                coefs[name] = replaced_result(name, by, dof, reference, truth)
        dofs[dof] = DofResult(dof, names, fit.cond, fit.diag, bool(fit.excited), fit.note, fit.verdict)
    if added_mass:
        try:
            vehicle.with_coefficients(added_mass)
        except InputError as exc:  # e.g. a mass matrix that is not positive definite
            plain = dataclasses.replace(
                options, free=tuple(n for n in options.free if n != "added_mass" and n not in added_mass)
            )
            out = identify(original, vehicle, plain, reference, progress, cancel, reference_is_truth)
            out.warnings.insert(
                0,
                f"the equation error's added-mass estimate is not usable ({exc.problem}): "
                "fitted with the prior's added mass",
            )
            return dataclasses.replace(out, options=options)
    warnings += prior_mismatch_warnings(data, T, vehicle, options)
    emit(progress, "identify", 1.0, "identification done")
    return Identification(
        options,
        coefs,
        dofs,
        data.n,
        time.perf_counter() - started,
        warnings,
        despiked=despiked,
        derivatives_used=used,
        term_set=TermSet("selected", tuple(k for k, c in coefs.items() if c.selected))
        if selections
        else structure,
        selection=selections,
        added_mass=added_mass,
        geometry=geometry,
    )
