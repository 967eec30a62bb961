"""Linear-in-the-parameters solvers with one interface: ``svr``, ``svr-fast``, ``ols``, ``ridge``,
``huber``.

Each solver fits ``y ~ X w (+ b)`` for one equation of motion and returns the
coefficients in the units of ``X`` and ``y`` (here: prime).

Scaling. Columns of ``X`` and the target are divided by their root-mean-square
(not centred: centring would mix the intercept into every coefficient). The
solvers work on the scaled problem; coefficients map back as
``w_j = w_scaled_j * rms(y) / rms(x_j)``. This makes ``C`` and ``epsilon``
scale-free: ``epsilon`` is a fraction of rms(y) and ``C`` weighs residuals of a
target of unit size.

Intercept. The equations have no free constant except the u^2 terms (Z_uu,
M_uu), which are constant at constant speed. A constant column is therefore
never passed to the solver as a regressor (it would fight the intercept for the
same degree of freedom): with ``constant_column`` set, the solver fits an
intercept and that coefficient is ``b / value_of_the_constant``. Without a
constant term ``svr-fast``, ``ols`` and ``ridge`` fit no intercept at all;
libsvm's SMO (``svr``) always has one, and it is reported in
``FitDiagnostics.intercept`` (it should be near 0; a large one means a missing
term or biased data).

SVR. ``svr`` is scikit-learn's libsvm ``SVR(kernel="linear")``: the paper's SMO on
the dual of Eq. (10), w = sum_i x_i (alpha_i - beta_i). ``svr-fast``
(:mod:`auvtui.ident.svr`) solves the same problem exactly in the primal, in time
linear in the number of samples.

Huber. ``huber`` is scikit-learn's ``HuberRegressor`` (epsilon 1.35, no penalty): squared
loss for small residuals, absolute loss beyond 1.35 robust scale estimates, with the scale
fitted jointly; the usual robust-regression baseline to compare the SVR's claim with.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import Cancelled, InputError

if TYPE_CHECKING:
    from multiprocessing.connection import Connection

SOLVERS = ("svr", "svr-fast", "ols", "ridge", "huber")
HUBER_EPSILON = 1.35  # scikit-learn's default: 95 % efficiency on Gaussian residuals
# scale-free defaults per solver (C, epsilon as a fraction of rms(y)): the exact solver
# affords a thin tube (bias ~ 1e-6 of the force); libsvm's SMO slows down steeply as the
# tube thins and C grows, so it gets the thicker tube it can finish with
DEFAULTS = {"svr-fast": (10.0, 1e-6), "svr": (1.0, 1e-3)}
DEFAULT_RIDGE_ALPHA = 1e-6


@dataclass(frozen=True)
class FitDiagnostics:
    solver: str
    n_samples: int
    intercept: float  # in target units (0 when none was fitted)
    rms_residual: float  # in target units
    r2: float
    n_support: int | None  # SVR only
    iterations: int | None
    seconds: float
    converged: bool = True
    # set when the requested solver did not converge and another one gave the values
    fallback: str | None = None
    fallback_reason: str = ""


def _libsvm_fit(
    Xs: np.ndarray, ys: np.ndarray, C: float, eps: float, tol: float, max_iter: int
) -> tuple[np.ndarray, float, int, int]:
    from sklearn.svm import SVR

    model = SVR(kernel="linear", C=C, epsilon=eps, tol=tol, max_iter=max_iter, cache_size=500)
    model.fit(Xs, ys)
    coef = np.asarray(model.coef_, dtype=float).ravel()
    return (
        coef,
        float(model.intercept_[0]),
        int(model.support_.size),
        int(model.n_iter_[0]) if np.ndim(model.n_iter_) else int(model.n_iter_),
    )


PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """In a child process: ask Linux to send SIGKILL when the parent dies
    (``prctl(PR_SET_PDEATHSIG)``), and exit at once if it already has. Elsewhere
    a no-op (the parent's handlers still terminate the child)."""
    import ctypes
    import ctypes.util
    import os
    import signal
    import sys

    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


def _libsvm_child(  # pragma: no cover - child
    conn: Connection,
    Xs: np.ndarray,
    ys: np.ndarray,
    C: float,
    eps: float,
    tol: float,
    max_iter: int,
    parent_pid: int | None = None,
) -> None:
    import signal

    # the parent's Python handlers (SIGTERM -> unwind) must not run in the worker
    for name in ("SIGTERM", "SIGHUP", "SIGINT"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)
    if parent_pid is not None:
        die_with_parent(parent_pid)
    try:
        conn.send(("ok", _libsvm_fit(Xs, ys, C, eps, tol, max_iter)))
    except BaseException as exc:  # noqa: BLE001 - report anything to the parent
        conn.send(("error", repr(exc)))
    finally:
        conn.close()


def _libsvm_cancellable(
    Xs: np.ndarray,
    ys: np.ndarray,
    C: float,
    eps: float,
    tol: float,
    max_iter: int,
    cancel: threading.Event | None,
) -> tuple[np.ndarray, float, int, int]:
    """libsvm cannot be interrupted from Python; with a cancel event the fit runs
    in a child process that is terminated when the event is set."""
    if cancel is None:
        return _libsvm_fit(Xs, ys, C, eps, tol, max_iter)
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    import os

    proc = ctx.Process(
        target=_libsvm_child, args=(child, Xs, ys, C, eps, tol, max_iter, os.getpid()), daemon=True
    )
    proc.start()
    child.close()
    done = False
    try:
        while True:
            if cancel.is_set():
                raise Cancelled("fit cancelled")
            if parent.poll(0.05):
                status, payload = parent.recv()
                done = True
                if status != "ok":
                    raise RuntimeError(f"libsvm failed: {payload}")
                return payload
            if not proc.is_alive() and not parent.poll(0):
                raise RuntimeError("libsvm worker exited without a result")
    finally:
        # cancel, an error or a signal (SIGTERM unwinds through here): the worker goes too
        if not done and proc.is_alive():
            proc.kill()
        proc.join(timeout=1.0)
        if proc.is_alive():
            proc.kill()
            proc.join(timeout=1.0)
        parent.close()


def fit_linear(
    X: np.ndarray,
    y: np.ndarray,
    *,
    solver: str = "svr-fast",
    constant: float | None = None,
    C: float | None = None,
    epsilon: float | None = None,
    ridge_alpha: float = DEFAULT_RIDGE_ALPHA,
    cancel: threading.Event | None = None,
    svr_tol: float = 1e-5,
) -> tuple[np.ndarray, float, FitDiagnostics]:
    """Fit ``y = X w + b``; returns (w, constant coefficient or 0, diagnostics).

    ``constant``: the value of the constant regressor (u'^2 = 1 in prime) when the
    equation has one; its coefficient is fitted as the intercept / constant.
    ``C`` (> 0) and ``epsilon`` (>= 0, fraction of rms(y)) apply to the SVR solvers; they
    are checked where they enter (:class:`~auvtui.ident.options.IdentifyOptions`,
    :func:`~auvtui.ident.svr.fit_linear_svr`), not here."""
    if solver not in SOLVERS:
        raise InputError(
            f"unknown solver {solver!r}", field="identification.solver", allowed=", ".join(SOLVERS)
        )
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    n, d = X.shape
    if n < d + 2:
        raise InputError(
            f"{n} samples for {d} coefficients",
            field="training",
            allowed="more samples than coefficients (longer or more maneuvers)",
        )
    default_C, default_eps = DEFAULTS.get(solver, (1.0, 0.0))
    C = default_C if C is None else float(C)
    eps_rel = default_eps if epsilon is None else float(epsilon)
    sx = np.sqrt(np.mean(X * X, axis=0))
    sx[sx == 0] = 1.0
    sy = float(np.sqrt(np.mean(y * y))) or 1.0
    Xs = X / sx
    ys = y / sy
    fit_b = constant is not None
    started = time.perf_counter()
    n_support = iterations = None
    converged = True
    fallback, fallback_reason = None, ""
    if solver == "ols" or solver == "ridge":
        A = np.column_stack([Xs, np.ones(n)]) if fit_b else Xs
        if solver == "ols":
            sol, *_ = np.linalg.lstsq(A, ys, rcond=None)
        else:
            if not ridge_alpha > 0:
                raise InputError(
                    f"ridge_alpha must be positive, got {ridge_alpha!r}",
                    field="identification.ridge_alpha",
                    allowed="> 0",
                )
            G = A.T @ A / n
            reg = ridge_alpha * np.eye(A.shape[1])
            if fit_b:
                reg[-1, -1] = 0.0  # the intercept is not shrunk
            sol = np.linalg.solve(G + reg, A.T @ ys / n)
        ws, bs = (sol[:-1], sol[-1]) if fit_b else (sol, 0.0)
    elif solver == "huber":
        from sklearn.linear_model import HuberRegressor

        if cancel is not None and cancel.is_set():
            raise Cancelled("fit cancelled")
        model = HuberRegressor(epsilon=HUBER_EPSILON, alpha=0.0, fit_intercept=fit_b, max_iter=500)
        import warnings

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            model.fit(Xs, ys)
        ws = np.asarray(model.coef_, dtype=float)
        bs = float(model.intercept_) if fit_b else 0.0
        iterations = int(model.n_iter_)
        converged = not any("ConvergenceWarning" in type(w.message).__name__ for w in caught)
    elif solver == "svr-fast":
        from .svr import fit_linear_svr

        res = fit_linear_svr(Xs, ys, C=C, epsilon=eps_rel, fit_intercept=fit_b, cancel=cancel)
        ws, bs = res.coef, res.intercept
        n_support, iterations, converged = res.n_support, res.iterations, res.converged
        if not converged or not (np.all(np.isfinite(ws)) and math.isfinite(bs)):
            # an explicit fallback, reported: the exact least-squares fit of the same problem
            fallback = "ols"
            fallback_reason = (
                f"svr-fast did not converge in {res.iterations} iterations "
                f"(KKT violation {res.kkt_violation:.2g})"
            )
            A = np.column_stack([Xs, np.ones(n)]) if fit_b else Xs
            sol, *_ = np.linalg.lstsq(A, ys, rcond=None)
            ws, bs = (sol[:-1], sol[-1]) if fit_b else (sol, 0.0)
            converged = True
    else:  # libsvm SMO
        ws, bs, n_support, iterations = _libsvm_cancellable(Xs, ys, C, eps_rel, svr_tol, -1, cancel)
    seconds = time.perf_counter() - started
    w = ws * sy / sx
    b = bs * sy
    resid = y - X @ w - b
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(resid @ resid) / ss if ss > 0 else 1.0
    diag = FitDiagnostics(
        solver,
        n,
        float(b),
        float(np.sqrt(np.mean(resid**2))),
        r2,
        n_support,
        iterations,
        seconds,
        converged,
        fallback,
        fallback_reason,
    )
    const_coef = b / constant if constant is not None else 0.0
    return w, float(const_coef), diag
