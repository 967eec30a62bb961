"""The data side of Eq. (7)-(9): training records pooled into prime samples
(:class:`PrimeData`), their accelerations by one of :data:`DERIVATIVE_METHODS`, the
regressor matrix of the named terms (Eq. 8-9), the left sides of Eq. (7) and the
regressors' variance inflation factors."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..model.dynamics import DOFS, SURGE, TERM_BY_NAME, all_regressors, rigid_body_restoring, surge_rigid_body
from ..model.vehicle import Vehicle, mass_matrix6, mass_matrix_prime
from .options import DERIVATIVE_METHODS, DESPIKE_MODES, IdentifyOptions

if TYPE_CHECKING:  # pragma: no cover
    from ..data.record import AnyRecord

#: the Savitzky-Golay window of ``savgol_window_s: null`` (auto): this many seconds, but at
#: least 2 savgol_order + 3 samples (measured on the low preset: docs/measurement.md, "Noise and outliers")
AUTO_SAVGOL_WINDOW_S = 0.5
EXCITATION_FLOOR = 1e-9  # a regressor whose RMS is below this (prime) is not excited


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
    n_prop: np.ndarray | None = None  # (n,) prime propeller speed n' = n L / U (n in rev/s)
    c: np.ndarray | None = None  # (n,) prime sqrt(g L) / U of the speed-independent terms
    u_dot: np.ndarray | None = None  # (n,) prime u_dot' = u_dot L / U^2 (the surge equation's)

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
ID_CHANNELS = ("v", "w", "p", "q", "r", "phi", "theta", "dr", "ds", "db", "u", "n")
_REQUIRED = ("u", "v", "w", "p", "q", "r", "phi", "theta")
SURGE_VARIATION_PCT = 10.0  # above this (max - min over mean) the report warns
LOW_SURGE_FRACTION = 0.5  # samples below this fraction of a record's median surge are left out


#: the columns of :data:`ID_CHANNELS` that are differentiated: v, w, p, q, r and u
V_COLUMNS = (0, 1, 2, 3, 4, 10)


def channel_windows(record: AnyRecord, order: int, win: int) -> dict[int, int]:
    """Column of :data:`ID_CHANNELS` -> its own automatic Savitzky-Golay window (grid samples),
    for the channels a multi-rate log sampled more slowly than its grid
    (:func:`auvtui.data.record.sampled_at`) where ``win`` grid samples hold fewer than the
    ``2 order + 3`` own samples :func:`auto_savgol_window_s` asks for: a 10 Hz DVL on a 50 Hz
    grid is smoothed over 0.9 s as on its own 10 Hz grid, not over the IMU's 0.5 s (5 own
    samples, whose cubic's derivative and values are far noisier than the grid's channels)."""
    from ..data.record import sampled_at

    meta = getattr(record, "meta", None) or {}
    own = meta.get("log_dt") or {}
    h = float(record.dt)
    out: dict[int, int] = {}
    for j, name in enumerate(ID_CHANNELS):
        if name not in own or sampled_at(record, name) is None:
            continue
        wide = int(round(auto_savgol_window_s(float(own[name]), order) / h)) | 1
        if wide > win:
            out[j] = wide
    return out


def record_channels(record: AnyRecord) -> np.ndarray:
    """(n, 11) array of :data:`ID_CHANNELS` of a :class:`~auvtui.data.record.Record` (or a
    SimResult: both answer ``record["v"]``). A deflection that was not logged (NaN,
    a surface the vehicle does not have) counts as 0; a missing state is an error."""
    cols: list[np.ndarray] = []
    for name in ID_CHANNELS:
        if name == "n":
            rpm = getattr(record, "rpm", None)
            cols.append(
                np.zeros(len(cols[0])) if rpm is None else np.nan_to_num(np.asarray(rpm, float)) / 60.0
            )
            continue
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
    """(channels aligned with the estimate (m, 12), columns :data:`ID_CHANNELS`;
    accelerations (m, 6) v_dot .. r_dot and u_dot), SI. Derivatives are taken of the
    dimensional states (design sketch section 3: never of v/U)."""
    method = resolve_derivatives(method, [record])
    X = record_channels(record)
    V = X[:, list(V_COLUMNS)]  # v, w, p, q, r and u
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
        # no sensor logs u_dot here: it is differenced (the surge equation's only)
        u_dot = np.gradient(X[:, 10], h) if len(X) > 1 else np.zeros(len(X))
        return X, np.column_stack([np.asarray(record.accelerations, dtype=float), u_dot])
    if method == "savgol":
        win = savgol_window_samples(window_s, h, order)
        if win > len(X):
            raise InputError(
                f"window of {win} samples ({win * h:g} s) is longer than the run",
                field="identification.savgol_window_s",
            )
        from scipy.signal import savgol_filter  # here: scipy.signal takes a second to import

        smooth = savgol_filter(X, win, order, axis=0, mode="interp")
        acc = savgol_filter(V, win, order, deriv=1, delta=h, axis=0, mode="interp")
        if window_s is None:  # a channel logged more slowly: as many of its own samples
            for j, wide in channel_windows(record, order, win).items():
                if wide <= len(X):
                    smooth[:, j] = savgol_filter(X[:, j], wide, order, mode="interp")
                    if j in V_COLUMNS:
                        k = V_COLUMNS.index(j)
                        acc[:, k] = savgol_filter(V[:, k], wide, order, deriv=1, delta=h, mode="interp")
        if np.ptp(X[:, -1]) == 0.0:
            smooth[:, -1] = X[:, -1]  # constant surge stays exact (no round-off from smoothing)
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
    g: float = 9.81,
) -> PrimeData:
    """Pool the records' samples in prime units, each sample scaled by its own surge
    speed U = u(t) (so u' = 1): v' = v/U, p' = p L/U, v_dot' = v_dot L/U^2 ... from
    the dimensional derivatives. Samples below :data:`LOW_SURGE_FRACTION` of a
    record's median surge are left out (and counted in ``warnings``)."""
    method = resolve_derivatives(method, results)
    cols: dict[str, list[np.ndarray]] = {
        k: [] for k in ("v", "w", "p", "q", "r", "phi", "theta", "dr", "ds", "db")
    }
    accs, speeds, props, refs, surge_acc = [], [], [], [], []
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
        accs.append(A[:, :5] * acc_scale)
        surge_acc.append(A[:, 5] * L / U**2)
        props.append(X[:, ci["n"]] * L / U)
        refs.append(np.sqrt(g * L) / U)
        speeds.append(U)
    return PrimeData(
        **{k: np.concatenate(v) for k, v in cols.items()},
        acc=np.concatenate(accs),
        U=np.concatenate(speeds),
        n_prop=np.concatenate(props),
        c=np.concatenate(refs),
        u_dot=np.concatenate(surge_acc),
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


def regressor_matrix(data: PrimeData, names: Sequence[str], extent: float = 1.0) -> np.ndarray:
    """Eq. (8)-(9): the regressor rows of the named terms (prime, u' = 1; the propeller
    speed n' = n L / U and c' = sqrt(g L) / U of each sample; the strip cross-flow
    integrals over ``extent`` x L, the hull length 1 in the prime system)."""
    n_prop = data.n_prop if data.n_prop is not None else 0.0
    c = data.c if data.c is not None else 1.0
    reg = all_regressors(
        1.0,
        data.v,
        data.w,
        data.p,
        data.q,
        data.r,
        data.dr,
        data.ds,
        data.db,
        n_prop,
        data.phi,
        data.theta,
        c,
        extent,
    )
    n = data.n
    return (
        np.column_stack([np.broadcast_to(np.asarray(reg[TERM_BY_NAME[k].index], float), (n,)) for k in names])
        if names
        else np.zeros((n, 0))
    )


def targets(
    data: PrimeData, vehicle: Vehicle, speed: float | None = None, surge: bool = False
) -> dict[str, np.ndarray]:
    """Eq. (7): left side of each DOF, the known inertial, rigid-body and restoring
    terms moved over, in prime units (``vehicle`` gives the known terms). The
    restoring term m' g h / U^2 uses each sample's own speed (``speed``, if given,
    overrides it with one constant). With ``surge`` (6-DOF) the 6x6 Eq. (1) is used (the
    pitch row gains m' z_G' u_dot') and the surge equation's left side is added as "X"."""
    if surge:
        M6 = mass_matrix6(vehicle)
        u_dot = data.u_dot if data.u_dot is not None else np.zeros(data.n)
        acc6 = np.column_stack([data.acc, u_dot])
        lhs6 = acc6 @ M6.T
        lhs = lhs6[:, :5]
    else:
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
    out = {d: lhs[:, i] - np.asarray(g[i]) for i, d in enumerate(DOFS)}
    if surge:
        out[SURGE] = (
            lhs6[:, 5]
            - np.asarray(surge_rigid_body(1.0, data.v, data.w, data.p, data.q, data.r, vehicle.m, mzg))
            + 0.0 * data.v
        )
    return out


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
