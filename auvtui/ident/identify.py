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

import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .. import checks
from ..errors import Cancelled, InputError
from ..model.dynamics import DOF_NAMES, DOFS, TERM_BY_NAME, TERMS_BY_DOF, regressors, rigid_body_restoring
from ..model.vehicle import MAX_PRIME, Vehicle, mass_matrix_prime, plausible_prime
from ..progress import ProgressCallback, emit
from .solvers import SOLVERS, FitDiagnostics, fit_linear
from .uncertainty import ci95, interval_verdict, precision_verdict, sandwich

if TYPE_CHECKING:  # pragma: no cover
    from ..data.record import AnyRecord
    from .refine import RefineResult

DERIVATIVE_METHODS = ("auto", "paper", "central", "savgol", "measured")
#: the Savitzky-Golay window of ``savgol_window_s: null`` (auto): this many seconds, but at
#: least 2 savgol_order + 3 samples (measured on the low preset: README, "Noise and outliers")
AUTO_SAVGOL_WINDOW_S = 0.5
DESPIKE_MODES = ("auto", "on", "off")
#: ``identification.refine``: ``none`` keeps the equation-error estimate; ``output-error``
#: refines it against the measured trajectories (:mod:`auvtui.ident.refine`); ``auto`` (the default)
#: is ``output-error`` on measured data (a log, or a run with sensor noise) and ``none`` on
#: noise-free runs, where the equation error is already exact
REFINE_METHODS = ("auto", "none", "output-error")
EXCITATION_FLOOR = 1e-9  # a regressor whose RMS is below this (prime) is not excited
VERDICTS = ("identified", "not identifiable", "not excited", "fit failed", "implausible")
EQUATION_VERDICTS = ("converged", "fallback", "failed", "not excited")
COLLINEAR_VIF = 10.0  # VIF above this is reported as collinear (a warning, not a verdict)


@dataclass(frozen=True)
class IdentifyOptions:
    """How to identify: derivative method, solver and its settings, the equations
    and terms, and the identifiability thresholds. (Sessions use the checked
    subclass :class:`auvtui.sessions.session.IdentificationSettings`.)"""

    derivatives: str = "auto"
    solver: str = "ols"  # best with the despiking filter on (README, "Noise and outliers")
    C: float | None = None
    epsilon: float | None = None
    ridge_alpha: float = 1e-6
    dofs: tuple[str, ...] = DOFS
    terms: tuple[str, ...] | None = None
    share_threshold_pct: float = 1.0
    vif_threshold: float = 1000.0
    savgol_window_s: float | None = None  # None: auto, from the sample interval
    savgol_order: int = 3  # cubic: better than quartic on noisy data (README)
    constant_terms: bool = False
    refine: str = "auto"
    interval_pct: float = 5.0  # flagged identifiable only with a 95 % interval within +- this % of the value
    despike: str = "auto"  # auto (measured data only) | on | off: Hampel pre-filter
    despike_window: int = 7  # samples (odd)
    despike_threshold: float = 3.0  # scaled MADs

    def __post_init__(self) -> None:
        """The solver and its C and epsilon are checked here, once for every caller."""
        checks.choice(self.solver, "solver", SOLVERS)
        checks.choice(self.refine, "refine", REFINE_METHODS)
        object.__setattr__(
            self,
            "interval_pct",
            checks.number(
                self.interval_pct,
                "interval_pct",
                lo=0.0,
                lo_open=True,
                hi=1000.0,
                allowed="a half-width in % of the value, 0 < interval_pct <= 1000",
            ),
        )
        if self.C is not None:
            object.__setattr__(self, "C", checks.svr_C(self.C, "C"))
        if self.epsilon is not None:
            object.__setattr__(
                self, "epsilon", checks.svr_epsilon(self.epsilon, "epsilon", hi=checks.EPSILON_MAX)
            )


@dataclass
class PrimeData:
    """Prime states, controls and accelerations of pooled samples."""

    v: np.ndarray
    w: np.ndarray
    p: np.ndarray
    q: np.ndarray
    r: np.ndarray
    phi: np.ndarray
    theta: np.ndarray
    dr: np.ndarray
    ds: np.ndarray
    db: np.ndarray
    acc: np.ndarray  # (n, 5) prime v_dot .. r_dot
    U: np.ndarray  # (n,) the speed each sample is scaled by (its surge u), m/s

    @property
    def n(self) -> int:
        return len(self.v)


def _forward(x: np.ndarray, h: float) -> np.ndarray:
    return (x[1:] - x[:-1]) / h


def _central4(x: np.ndarray, h: float) -> np.ndarray:
    return (-x[4:] + 8 * x[3:-1] - 8 * x[1:-3] + x[:-4]) / (12 * h)


def auto_savgol_window_s(dt: float, order: int) -> float:
    """The automatic Savitzky-Golay window for sample interval ``dt``:
    :data:`AUTO_SAVGOL_WINDOW_S`, but at least ``2 order + 3`` samples (9 for the default
    cubic: 0.9 s at 10 Hz, 1.8 s at 5 Hz)."""
    need = (2 * order + 3) | 1
    return max(AUTO_SAVGOL_WINDOW_S, need * dt)


def savgol_window_samples(window_s: float | None, dt: float, order: int) -> int:
    """The odd number of samples of a Savitzky-Golay window of ``window_s`` seconds
    (None: :func:`auto_savgol_window_s`); raises InputError when it is too short for the
    polynomial order."""
    if window_s is None:
        window_s = auto_savgol_window_s(dt, order)
    win = int(round(window_s / dt)) | 1
    need = max(5, order + 2)
    if win < need:
        raise InputError(
            f"window of {window_s:g} s is {win} samples at dt = {dt:g} s, too short for order {order}",
            field="identification.savgol_window_s",
            allowed=f"a window of at least {need} samples ({need * dt:g} s)",
        )
    return win


#: the channels identification reads from a record, in the column order of its arrays
ID_CHANNELS = ("v", "w", "p", "q", "r", "phi", "theta", "dr", "ds", "db", "u")
_REQUIRED = ("u", "v", "w", "p", "q", "r", "phi", "theta")
SURGE_VARIATION_PCT = 10.0  # above this (max - min over mean) the report warns
LOW_SURGE_FRACTION = 0.5  # samples below this fraction of a record's median surge are left out


def record_channels(record: AnyRecord) -> np.ndarray:
    """(n, 11) array of :data:`ID_CHANNELS` of a :class:`~auvtui.data.record.Record` (or a
    SimResult: both answer ``record["v"]``). A deflection that was not logged (NaN,
    a surface the vehicle does not have) counts as 0; a missing state is an error."""
    cols = []
    for name in ID_CHANNELS:
        col = np.asarray(record[name], dtype=float)
        if not np.all(np.isfinite(col)):
            if name in ("dr", "ds", "db") and np.all(np.isnan(col)):
                col = np.zeros_like(col)
            else:
                bad = int(np.flatnonzero(~np.isfinite(col))[0])
                raise InputError(
                    f"{record.label}: channel {name} is missing or not finite (sample {bad})",
                    field="training",
                    allowed="records with finite "
                    + ", ".join(_REQUIRED)
                    + " (a log needs every one of them)",
                )
        cols.append(col)
    return np.column_stack(cols)


def resolve_derivatives(method: str, results: Sequence) -> str:
    """The method ``auto`` stands for: ``savgol`` for measured data (a log or a noisy
    measurement model), ``central`` (exact to 4th order) for noise-free simulated runs."""
    if method != "auto":
        return method
    from ..data.record import is_measured

    return "savgol" if any(is_measured(r) for r in results) else "central"


def resolve_refine(method: str, records: Sequence) -> str:
    """``none`` or ``output-error``: what ``identification.refine`` means for these records
    (``auto``: output-error when any record is measured, see :func:`resolve_derivatives`)."""
    if method != "auto":
        return method
    from ..data.record import is_measured

    return "output-error" if any(is_measured(r) for r in records) else "none"


def estimate_accelerations(
    record: AnyRecord, method: str, window_s: float | None = None, order: int = 3
) -> tuple[np.ndarray, np.ndarray]:
    """(channels aligned with the estimate (m, 11), columns :data:`ID_CHANNELS`;
    accelerations (m, 5) v_dot .. r_dot), SI. Derivatives are taken of the
    dimensional states (design sketch section 3: never of v/U)."""
    method = resolve_derivatives(method, [record])
    X = record_channels(record)
    V = X[:, :5]
    h = record.dt
    if method == "paper":
        return X[:-1], _forward(V, h)
    if method == "central":
        return X[2:-2], _central4(V, h)
    if method == "measured":
        if record.accelerations is None:
            raise InputError(
                f"{record.label} has no measured accelerations",
                field="identification.derivatives",
                allowed="central, savgol or paper (or a log with v_dot .. r_dot)",
            )
        return X, np.asarray(record.accelerations, dtype=float)
    if method == "savgol":
        win = savgol_window_samples(window_s, h, order)
        if win > len(X):
            raise InputError(
                f"window of {win} samples ({win * h:g} s) is longer than the run",
                field="identification.savgol_window_s",
            )
        from scipy.signal import savgol_filter  # here: scipy.signal takes a second to import

        smooth = savgol_filter(X, win, order, axis=0, mode="interp")
        if np.ptp(X[:, -1]) == 0.0:
            smooth[:, -1] = X[:, -1]  # constant surge stays exact (no round-off from smoothing)
        acc = savgol_filter(V, win, order, deriv=1, delta=h, axis=0, mode="interp")
        half = win // 2
        return smooth[half:-half], acc[half:-half]
    raise InputError(
        f"unknown derivative method {method!r}",
        field="identification.derivatives",
        allowed=", ".join(DERIVATIVE_METHODS),
    )


def surge_warning(record: AnyRecord, u: np.ndarray | None = None) -> str | None:
    """The warning when surge varies by more than :data:`SURGE_VARIATION_PCT` over a
    record (the model's Eq. 2-6 assume near-constant surge), else None."""
    u = np.asarray(record["u"] if u is None else u, dtype=float)
    mean = float(np.mean(u))
    if not mean > 0:
        return f"{record.label}: mean surge {mean:.3g} m/s; the model needs forward speed"
    spread = 100.0 * float(np.max(u) - np.min(u)) / mean
    if spread > SURGE_VARIATION_PCT:
        return (
            f"{record.label}: surge varies by {spread:.0f} % ({np.min(u):.3g} to {np.max(u):.3g} "
            f"m/s, mean {mean:.3g}); the model assumes near-constant surge, so coefficients "
            "may depend on the speed range"
        )
    return None


def prime_data(
    results: Sequence,
    method: str,
    window_s: float | None = None,
    order: int = 3,
    warnings: list[str] | None = None,
) -> PrimeData:
    """Pool the records' samples in prime units, each sample scaled by its own surge
    speed U = u(t) (so u' = 1): v' = v/U, p' = p L/U, v_dot' = v_dot L/U^2 ... from
    the dimensional derivatives. Samples below :data:`LOW_SURGE_FRACTION` of a
    record's median surge are left out (and counted in ``warnings``)."""
    method = resolve_derivatives(method, results)
    cols: dict[str, list[np.ndarray]] = {
        k: [] for k in ("v", "w", "p", "q", "r", "phi", "theta", "dr", "ds", "db")
    }
    accs, speeds = [], []
    ci = {k: i for i, k in enumerate(ID_CHANNELS)}
    for res in results:
        L = res.L
        X, A = estimate_accelerations(res, method, window_s, order)
        U = X[:, ci["u"]]
        keep = LOW_SURGE_FRACTION * np.median(U) <= U
        keep &= U > 0
        if not np.all(keep):
            if warnings is not None:
                warnings.append(
                    f"{res.label}: {int(np.sum(~keep))} of {len(U)} samples with surge "
                    f"below {LOW_SURGE_FRACTION:g} x the median ({np.median(U):.3g} m/s) "
                    "left out of identification"
                )
            X, A, U = X[keep], A[keep], U[keep]
        if warnings is not None:
            text = surge_warning(res, U) if len(U) else None
            if text:
                warnings.append(text)
        lin, ang = U, U / L
        for k, scale in (("v", lin), ("w", lin), ("p", ang), ("q", ang), ("r", ang)):
            cols[k].append(X[:, ci[k]] / scale)
        for k in ("phi", "theta", "dr", "ds", "db"):
            cols[k].append(X[:, ci[k]])
        acc_scale = np.column_stack([L / U**2, L / U**2, L**2 / U**2, L**2 / U**2, L**2 / U**2])
        accs.append(A * acc_scale)
        speeds.append(U)
    return PrimeData(
        **{k: np.concatenate(v) for k, v in cols.items()}, acc=np.concatenate(accs), U=np.concatenate(speeds)
    )


def condition(results: Sequence, options: IdentifyOptions) -> tuple[list, dict[str, int] | None]:
    """The training runs as identification uses them: Hampel-despiked when
    ``options.despike`` is ``on``, or ``auto`` and the data are measured (a log, or a run
    through a noisy measurement model). Returns (runs, {channel: samples replaced} or None)."""
    from ..data.conditioning import despike
    from ..data.record import is_measured

    mode = options.despike
    if mode not in DESPIKE_MODES:
        raise InputError(
            f"unknown despike mode {mode!r}", field="identification.despike", allowed=", ".join(DESPIKE_MODES)
        )
    if mode == "off" or (mode == "auto" and not any(is_measured(r) for r in results)):
        return list(results), None
    total: dict[str, int] = {}
    out = []
    for r in results:
        clean, counts = despike(r, options.despike_window, options.despike_threshold)
        out.append(clean)
        for c, k in counts.items():
            total[c] = total.get(c, 0) + k
    return out, total


def regressor_matrix(data: PrimeData, names: Sequence[str]) -> np.ndarray:
    """Eq. (8)-(9): the regressor rows of the named terms (prime, u' = 1)."""
    reg = regressors(1.0, data.v, data.w, data.p, data.q, data.r, data.dr, data.ds, data.db)
    n = data.n
    return (
        np.column_stack([np.broadcast_to(np.asarray(reg[TERM_BY_NAME[k].index], float), (n,)) for k in names])
        if names
        else np.zeros((n, 0))
    )


def targets(data: PrimeData, vehicle: Vehicle, speed: float | None = None) -> dict[str, np.ndarray]:
    """Eq. (7): left side of each DOF, the known inertial, rigid-body and restoring
    terms moved over, in prime units (``vehicle`` gives the known terms). The
    restoring term m' g h / U^2 uses each sample's own speed (``speed``, if given,
    overrides it with one constant)."""
    M = mass_matrix_prime(vehicle)
    lhs = data.acc @ M.T  # row i: sum_j M[i, j] acc_j
    U = data.U if speed is None else speed
    mgh = vehicle.m * vehicle.g * vehicle.h / U**2
    mzg = vehicle.m * vehicle.zg_prime  # prime m' z_G' (the rates are prime, u' = 1)
    g = rigid_body_restoring(
        1.0,
        data.v,
        data.w,
        data.p,
        data.q,
        data.r,
        data.phi,
        data.theta,
        vehicle.m,
        vehicle.Ix,
        vehicle.Iy,
        vehicle.Iz,
        mgh,
        mzg,
    )
    return {d: lhs[:, i] - np.asarray(g[i]) for i, d in enumerate(DOFS)}


def vif(X: np.ndarray) -> np.ndarray:
    """Variance inflation factor of each column (centred, with intercept)."""
    n, d = X.shape
    if d == 0:
        return np.zeros(0)
    if d == 1:
        return np.ones(1)
    Z = X - X.mean(axis=0)
    sd = Z.std(axis=0)
    out = np.full(d, np.inf)
    ok = sd > 0
    if ok.sum() == 1:
        out[ok] = 1.0
        return out
    if ok.sum() == 0:
        return out
    R = np.corrcoef(Z[:, ok], rowvar=False)
    try:
        inv = np.linalg.inv(R)
        vals = np.diag(inv)
        vals = np.where(vals < 1.0, np.inf if np.linalg.cond(R) > 1e14 else 1.0, vals)
    except np.linalg.LinAlgError:
        vals = np.full(ok.sum(), np.inf)
    out[ok] = vals
    return out


@dataclass
class CoefficientResult:
    name: str
    dof: str
    regressor: str
    reference: float | None
    identified: float | None  # None: not excited, nothing to identify
    share_pct: float
    vif: float
    excited: bool
    identifiable: bool
    reason: str
    # uncertainty: standard error and 95 % interval of ``identified``, and where they
    # come from (``uncertainty``: "equation-error" regression or "output-error");
    # ``start``: the equation-error value an output-error refinement started from;
    # ``stderr_mc``: the spread over Monte Carlo noise seeds (``--monte-carlo N``)
    stderr: float | None = None
    ci95: tuple[float, float] | None = None
    uncertainty: str = ""
    start: float | None = None
    stderr_mc: float | None = None
    # the outcome, one of VERDICTS: identified, not identifiable, not excited, fit failed,
    # implausible (only "identified" and "not identifiable" values enter the identified model)
    verdict: str = ""
    reference_is_truth: bool = True  # False for measured data: the reference is only the prior
    # after an output-error refinement: the refined model holds the prior (``reference``) for
    # this coefficient, not ``identified`` (pruned, not refined, or an implausible refit)
    kept_at_prior: bool = False

    @property
    def status(self) -> str:
        """The verdict as it stands now (a later refinement may change ``identified`` and
        ``identifiable``): one of VERDICTS."""
        if self.verdict in ("fit failed", "not excited"):
            return self.verdict
        if not self.excited:
            return "not excited"
        if self.identified is not None and not abs(self.identified) <= MAX_PRIME:
            return "implausible"
        if self.verdict == "implausible":
            return "implausible"
        return "identified" if self.identifiable else "not identifiable"

    @property
    def usable(self) -> bool:
        """The value is a real estimate (it enters the identified model)."""
        return self.status in ("identified", "not identifiable")

    @property
    def collinear(self) -> bool:
        """VIF above 10, the usual rule of thumb for strong collinearity: the value
        is fragile under noise even when noise-free data pins it down."""
        return bool(self.vif > COLLINEAR_VIF)

    @property
    def error_pct(self) -> float | None:
        """Error of the fit ``identified`` against the reference, only when the reference
        is the truth (simulated data)."""
        return self._error_of(self.identified)

    @property
    def model_value(self) -> float | None:
        """The value the identified model holds (what ``identified-model.yaml`` writes):
        the prior when :attr:`kept_at_prior`, else ``identified`` (None: not excited)."""
        if self.identified is None:
            return None
        return self.reference if self.kept_at_prior else self.identified

    @property
    def model_error_pct(self) -> float | None:
        """:attr:`error_pct` of :attr:`model_value`."""
        return self._error_of(self.model_value)

    def _error_of(self, value: float | None) -> float | None:
        if not self.reference_is_truth:
            return None
        if value is None or self.reference is None or self.reference == 0.0:
            return None
        return 100.0 * abs(value - self.reference) / abs(self.reference)


@dataclass
class DofResult:
    dof: str
    terms: tuple[str, ...]
    condition_number: float
    diagnostics: FitDiagnostics | None
    excited: bool
    note: str = ""
    # converged, fallback, failed or not excited (see EQUATION_VERDICTS)
    verdict: str = ""


@dataclass
class Identification:
    options: IdentifyOptions
    coefficients: dict[str, CoefficientResult]
    dofs: dict[str, DofResult]
    n_samples: int
    seconds: float
    warnings: list[str] = field(default_factory=list)
    refinement: RefineResult | None = None  # set by auvtui.ident.refine.refine_identification
    despiked: dict[str, int] | None = None  # channel: samples the Hampel filter replaced (None: off)
    derivatives_used: str = ""  # the method ``auto`` resolved to, e.g. "savgol 0.5 s"

    @property
    def usable(self) -> bool:
        """At least one coefficient was identified: the run produced a result."""
        return any(c.status == "identified" for c in self.coefficients.values())

    def kept_reference(self) -> list[str]:
        """Excited coefficients whose identified value was not used (fit failed or implausible)."""
        return [k for k, c in self.coefficients.items() if c.excited and not c.usable]

    def identified_values(self) -> dict[str, float]:
        return {k: c.identified for k, c in self.coefficients.items() if c.identified is not None}

    def apply_to(self, vehicle: Vehicle, name: str | None = None) -> Vehicle:
        """``vehicle`` with the identified coefficients (excited ones only; a term
        the data did not excite, whose fit failed or whose value is implausible keeps
        its reference value). After an output-error refinement: the refined model
        (coefficients not refined keep the value of ``vehicle``, the prior; an
        implausible refined value too)."""
        if self.refinement is not None:
            values = {k: v for k, v in self.refinement.model_values.items() if plausible_prime(v)}
            return vehicle.with_coefficients(values, name=name or f"{vehicle.name}-identified")
        updates = {
            k: c.identified
            for k, c in self.coefficients.items()
            if c.excited and c.usable and c.identified is not None
        }
        return vehicle.with_coefficients(updates, name=name or f"{vehicle.name}-identified")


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
        names = [t.name for t in TERMS_BY_DOF[dof]]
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


def _term_names(options: IdentifyOptions, dof: str) -> tuple[str, ...]:
    """The terms of ``dof`` identified: ``options.terms`` when given, else every term of the
    DOF except the optional constants (those with ``options.constant_terms``)."""
    terms = TERMS_BY_DOF[dof]
    if options.terms is not None:
        return tuple(t.name for t in terms if t.name in options.terms)
    return tuple(t.name for t in terms if not t.optional or options.constant_terms)


def identify(  # noqa: C901 - to be split below complexity 20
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
    something; for measured logs it is only the prior and no error % is given."""
    started = time.perf_counter()
    reference = vehicle if reference is None else reference
    if not results:
        raise InputError("no training data", field="training", allowed="at least one maneuver")
    for name in options.terms or ():
        if name not in TERM_BY_NAME:
            raise InputError(
                f"unknown coefficient name {name!r}",
                field="identification.terms",
                allowed=", ".join(TERM_BY_NAME),
            )
    if reference_is_truth is None:
        reference_is_truth = not any(getattr(r, "is_log", False) for r in results)
    truth = bool(reference_is_truth)
    warnings: list[str] = []
    method = resolve_derivatives(options.derivatives, results)
    used = method
    if method == "savgol":
        win = savgol_window_samples(options.savgol_window_s, results[0].dt, options.savgol_order)
        used = f"savgol {win * results[0].dt:.3g} s ({win} samples, order {options.savgol_order})"
    results, despiked = condition(results, options)
    data = prime_data(results, method, options.savgol_window_s, options.savgol_order, warnings=warnings)
    most_terms = max(len(_term_names(options, d)) for d in options.dofs)
    if data.n < max(20, 2 * most_terms + 2):
        raise InputError(
            f"{data.n} samples per equation are too few to identify {most_terms} coefficients",
            field="training",
            allowed="longer or more maneuvers (at least 20 samples, and twice the number of coefficients)",
        )
    # each sample is scaled by its own surge speed, so records of any speeds pool directly
    T = targets(data, vehicle)
    coefs: dict[str, CoefficientResult] = {}
    dofs: dict[str, DofResult] = {}
    for i, dof in enumerate(options.dofs):
        if cancel is not None and cancel.is_set():
            raise Cancelled("identification cancelled")
        emit(
            progress,
            "identify",
            i / len(options.dofs),
            f"identifying {dof} ({len(_term_names(options, dof))} terms)",
            equation=dof,
        )
        names = _term_names(options, dof)
        X = regressor_matrix(data, names)
        y = T[dof]
        rms = np.sqrt(np.mean(X * X, axis=0)) if len(names) else np.zeros(0)
        const = [k for k, n in enumerate(names) if TERM_BY_NAME[n].is_constant]
        excited = [k for k, n in enumerate(names) if k not in const and rms[k] > EXCITATION_FLOOR]
        values = np.zeros(len(names))
        diag = None
        note = ""
        stderrs: dict[str, float] = {}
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
            vifs = np.full(len(names), np.nan)
            vifs[excited] = vif(Xe)
            ses = _regression_stderr(Xe, y, values[excited], values[const[0]] if const else None)
            for j, k in enumerate(excited):
                stderrs[names[k]] = float(ses[j])
            for k in const:
                stderrs[names[k]] = float(ses[-1])
        else:
            cond = math.nan
            vifs = np.full(len(names), np.nan)
            note = "no term of this equation is excited by the training data"
        failed = diag is not None and (not diag.converged or not np.all(np.isfinite(values)))
        if failed and diag is not None:
            note = (
                f"the {diag.solver} fit did not converge (try a smaller C or a larger "
                "epsilon): its values are not estimates"
            )
            dof_verdict = "failed"
        elif diag is None:
            dof_verdict = "not excited"
        elif diag.fallback:
            note = f"{diag.fallback_reason}: the values are from the {diag.fallback} fallback"
            dof_verdict = "fallback"
        else:
            dof_verdict = "converged"
        force = X @ np.where(np.isfinite(values), values, 0.0)
        total = float(np.sqrt(np.mean(force**2)))
        for k, name in enumerate(names):
            term = TERM_BY_NAME[name]
            part = float(np.sqrt(np.mean((X[:, k] * values[k]) ** 2)))
            share = 100.0 * part / total if total > 0 and math.isfinite(part) else 0.0
            if k in const:
                excited_k = bool(excited)
                reason = "constant at constant speed: fitted as the intercept"
                ok = excited_k and not failed and share >= options.share_threshold_pct
                if failed:
                    reason = "the fit did not converge"
                elif not ok:
                    reason = (
                        f"share {share:.2g} % < {options.share_threshold_pct:g} % (fitted as the intercept)"
                    )
                vif_k = math.nan
            else:
                excited_k = k in excited
                vif_k = float(vifs[k])
                if not excited_k:
                    reason = f"not excited: regressor {term.regressor} is zero in the training data"
                    ok = False
                elif failed:
                    reason = "the fit did not converge"
                    ok = False
                elif not share >= options.share_threshold_pct:
                    reason = f"share {share:.2g} % < {options.share_threshold_pct:g} %"
                    ok = False
                elif not vif_k <= options.vif_threshold:
                    reason = f"collinear: VIF {vif_k:.3g} > {options.vif_threshold:g}"
                    ok = False
                else:
                    reason = ""
                    ok = True
            ref = reference.coefficients.get(name) if reference is not None else None
            value = float(values[k]) if excited_k else None
            se = stderrs.get(name) if value is not None else None
            if ok and se is not None and value is not None:
                interval = interval_verdict(value, se) or precision_verdict(value, se, options.interval_pct)
                if interval:
                    ok, reason = False, f"equation-error {interval}"
            if not excited_k:
                verdict = "not excited"
            elif failed:
                verdict = "fit failed"
            elif value is not None and not abs(value) <= MAX_PRIME:
                verdict, ok = "implausible", False
                reason = (
                    f"implausible: |{value:.3g}| > {MAX_PRIME:g} in prime units (the "
                    "identified model keeps the reference value)"
                )
            else:
                verdict = "identified" if ok else "not identifiable"
            coefs[name] = CoefficientResult(
                name,
                dof,
                term.regressor,
                ref,
                value,
                share,
                vif_k,
                excited_k,
                ok,
                reason,
                stderr=se,
                ci95=ci95(value, se) if se is not None and value is not None else None,
                uncertainty="equation-error" if se is not None else "",
                verdict=verdict,
                reference_is_truth=truth,
            )
        dofs[dof] = DofResult(dof, names, cond, diag, bool(excited), note, dof_verdict)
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
    )
