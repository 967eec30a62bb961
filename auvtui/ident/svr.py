"""Exact, fast epsilon-SVR with a linear kernel (few features, many samples).

Problem
-------
For data ``X`` (n x d) and ``y`` (n,) we solve exactly the primal problem that
libsvm's epsilon-SVR solves with a linear kernel (scikit-learn
``SVR(kernel="linear", C=C, epsilon=eps)``)::

    minimize over (w, b):  0.5 * ||w||^2 + C * sum_i max(0, |y_i - x_i.w - b| - eps)

``b`` is not regularized; with ``fit_intercept=False`` it is fixed at 0.  The
dual (Eq. (10) of the identification paper) has ``w = sum_i x_i theta_i`` with
``theta_i = alpha_i - beta_i`` in ``[-C, C]`` and ``sum_i theta_i = 0`` (the
last condition only with an intercept).  ``w`` is always unique (the problem
is strongly convex in ``w``); ``b`` may not be.

Method
------
``d`` is tiny (1 to ~12) and ``n`` is large, so everything works in the
(d+1)-dimensional primal space and no n x n matrix is ever formed; every
iteration costs O(n d^2).

1. *Smoothing + Newton.*  Each hinge ``max(0, s)`` of the loss (``s = r - eps``
   and ``s = -r - eps`` with ``r = y - X w - b``) is replaced by the C^1
   piecewise-quadratic function that equals ``(s + mu/2)^2 / (2 mu)`` for
   ``|s| < mu/2`` and ``max(0, s)`` elsewhere.  The smoothed objective is
   minimized by a finite Newton method: Hessian ``I + (C/mu) X_B^T X_B`` over
   the samples ``B`` in the quadratic band (plus the intercept row), and a
   line search on the directional derivative, which is increasing and
   piecewise linear.  On a fixed piece the smoothed objective is quadratic, so
   a stage ends when a full step keeps the band unchanged.  ``mu`` starts
   from the least-squares fit (the band then holds about half the samples) and
   shrinks by 10 to 100 per stage, aiming at a band of about ``d + 3``
   samples.  The smoothed solution gives ``theta_i = C * (h'(r_i - eps) -
   h'(-r_i - eps))`` in ``[-C, C]`` and a guess of which samples lie inside
   the tube, outside it, or on its edge.

2. *Exact active-set polish.*  At the optimum every sample is in one of five
   sets: inside the tube (``theta_i = 0``), above it (``theta_i = +C``),
   below it (``theta_i = -C``), or on the upper/lower edge (``r_i = +-eps``,
   ``theta_i`` free in ``[0, C]`` / ``[-C, 0]``; in ``[-C, C]`` when
   ``eps = 0``).  For a given partition the KKT conditions are the small linear
   system ``w = X_S^T theta_S + C (sum_{O+} x_i - sum_{O-} x_i)``,
   ``x_i.w + b = y_i -+ eps`` on the edge set ``S`` and ``sum theta = 0``.  It
   is solved through a QR/SVD of the |S| x (d+1) matrix ``[X_S, 1]`` (least
   squares for ``(w, b)``, minimum-change correction for ``theta_S``), which
   also copes with rank-deficient ``X``, duplicated samples, ``n < d`` and
   more edge samples than unknowns.  The polish is a primal active-set method
   on the dual, warm-started from step 1: step towards the solution of the
   system, stop at the first ``theta_i`` that reaches a bound (that sample
   leaves the edge set); if the edge equations are inconsistent, move
   ``theta_S`` along the least-squares residual (a direction of zero curvature
   and strict descent of the dual) to the first bound; once the system is
   solved exactly, samples whose residual contradicts their set (inside but
   ``|r| > eps``, above but ``r < eps``, ...) join the edge set, the worst
   first and only as many as keep the edge set at most one sample
   over-determined (releasing all of them at once can cycle).  Every step
   lowers the dual objective or keeps it and shrinks the edge set.  The
   polish starts once the band holds at most ``2 (d + 1) + 2`` samples and
   may then use the rest of the iteration budget; for degenerate data whose
   band stops shrinking with ``mu`` (e.g. noise-free data with ``eps = 0``)
   it is also tried briefly on the whole band.

3. *Shrinking* (n >= 20,000).  Once the band is small, samples farther than
   ``10 mu`` from both tube edges keep their multiplier (0 inside, +-C
   outside) for the rest of the fit; the remaining stages and the polish run
   on the other samples, the fixed ones entering through constant gradient
   terms.  The resulting partition is then polished again on all samples, so
   a wrong guess costs time, never exactness.

One *iteration* (``iterations``, ``max_iter``, ``progress``, ``cancel``) is one
Newton step or one active-set step; each costs O(n d^2) at most (active-set
steps that only move samples out of the edge set cost O(|S| d^2)).  Typical
fits take 10 to 30 iterations; hard cases (very large C with a tiny eps,
where the solution sits on a few tube edges with ``|theta_i| << C``) take
up to about 100.

All products with the n x d matrix go through row blocks small enough for
single-threaded BLAS (multi-threaded OpenBLAS stalls on a loaded machine) and
the small systems use column equilibration and direct LAPACK calls.

Why the result is exact
-----------------------
The problem is convex, so the KKT conditions are necessary and sufficient.
The polish returns ``(w, b, theta)`` with ``w = X^T theta`` (``coef`` equals
``X.T @ dual_coef`` up to rounding; ``coef`` itself comes from the small
system, which is the more accurate of the two when C is large), ``sum theta =
0``, ``|theta_i| <= C`` and
``theta_i`` in the subdifferential ``C * d max(0, |r| - eps)`` at ``r_i`` for
every sample.  That is optimality, up to floating-point rounding, and is
checked on the returned result.

Convergence test (``tol``)
--------------------------
``kkt_violation`` is the largest of

* ``max_i dist(r_i, R(theta_i)) / s_r``, where ``R(theta_i)`` is the set of
  residuals that ``theta_i`` allows (``|r| <= eps`` for ``theta_i = 0``,
  ``r = eps`` for ``0 < theta_i < C``, ``r >= eps`` for ``theta_i = C``,
  mirrored for negative ``theta_i``) and ``s_r`` is a robust scale of ``y``:
  ``max(1.4826 * median(|y - median(y)|), eps)`` (upper medians; the mean
  absolute deviation if that is 0, ``max(max|y|, 1)`` if that is 0 too);
* ``max(0, max_i |theta_i| - C) / C`` (always 0 by construction);
* ``|sum_i theta_i| / (C n)`` (with an intercept);
* ``max_j |w_j - (X^T theta)_j| / (C * max_j sum_i |x_ij| + max_j |w_j|)``.

These are invariant to scaling ``X``, ``y`` and ``C`` consistently.  The fit
has ``converged`` when ``kkt_violation <= max(tol, rounding level)``, where the
rounding level is ``64 * machine_eps * (max|y| + sum_j max_i|x_ij| |w_j| +
|b|) / s_r`` (the accuracy residuals can be computed with).  Inside the
polish a residual counts as contradicting its set beyond ``1e-3 * tol * s_r``
(or 16 times the rounding level), i.e. the polish aims at the exact optimum;
only if the budget runs out first does it settle for its last exact solve
whose violations were all within ``tol * s_r``.  A ``theta_i`` beyond its
bound by more than rounding (``64 * machine_eps * C``) always stops the step
at that bound.  In practice the returned point is the exact optimum up to
floating-point rounding (``kkt_violation`` around 1e-15);
``converged=False`` (only if ``max_iter`` runs out) returns the last smoothed
point, with ``coef = X.T @ dual_coef``: close to, but not exactly, optimal.

Non-unique intercept
--------------------
When ``b`` is not unique (for example when every sample fits inside the tube,
then ``w = 0``), every ``b`` in an interval is optimal.  We return the midpoint
of that interval (libsvm, too, takes the middle of its feasible range when it
has no free support vector); for the all-inside case it is
``(max(y) - eps + min(y) + eps) / 2``.  The interval is found exactly from the
2n breakpoints ``y_i - x_i.w -+ eps``.
"""

from __future__ import annotations

import math
import numbers
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import lapack as _lapack

from .. import checks
from ..errors import Cancelled, InputError
from ..progress import ProgressCallback, emit

__all__ = ["LinearSVRResult", "svr_objective", "fit_linear_svr"]

_MACH = float(np.finfo(float).eps)

# Sample classes used by the polish.
_INSIDE, _EDGE_UP, _EDGE_LO, _ABOVE, _BELOW = 0, 1, -1, 2, -2
#: a solution (w, b, theta): weights, intercept, the samples' multipliers
_Solution = tuple[np.ndarray, float, np.ndarray]


@dataclass(frozen=True)
class LinearSVRResult:
    """Solution of the linear epsilon-SVR primal (see the module docstring)."""

    coef: np.ndarray  # (d,)
    intercept: float
    objective: float  # primal objective at (coef, intercept)
    dual_coef: np.ndarray  # (n,) theta_i = alpha_i - beta_i in [-C, C]; coef == X.T @ dual_coef
    n_support: int  # count of |theta_i| > 0
    iterations: int
    converged: bool
    kkt_violation: float  # scale-free max KKT violation at the end (module docstring)


# --------------------------------------------------------------------------- input checks


def _as_matrix(X: Any) -> np.ndarray:
    try:
        A = np.asarray(X, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"not a numeric array ({exc})",
            field="X",
            allowed="2-D array of finite numbers, shape (n_samples, n_features)",
        ) from None
    if A.ndim != 2:
        raise InputError(
            f"must be 2-D, got shape {A.shape}",
            field="X",
            allowed="2-D array of shape (n_samples, n_features)",
        )
    if A.shape[0] < 1 or A.shape[1] < 1:
        raise InputError(
            f"needs at least one sample and one feature, got shape {A.shape}",
            field="X",
            allowed="shape (n_samples >= 1, n_features >= 1)",
        )
    if not np.all(np.isfinite(A)):
        raise InputError("contains NaN or infinite values", field="X", allowed="finite numbers")
    return A


def _as_target(y: Any, n: int) -> np.ndarray:
    try:
        v = np.asarray(y, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"not a numeric array ({exc})", field="y", allowed="1-D array of finite numbers"
        ) from None
    if v.ndim == 2 and v.shape[1] == 1:
        v = v[:, 0]
    if v.ndim != 1:
        raise InputError(
            f"must be 1-D, got shape {v.shape}", field="y", allowed="1-D array of length n_samples"
        )
    if v.shape[0] != n:
        raise InputError(
            f"has {v.shape[0]} values but X has {n} rows",
            field="y",
            allowed=f"length {n} (one value per row of X)",
        )
    if not np.all(np.isfinite(v)):
        raise InputError("contains NaN or infinite values", field="y", allowed="finite numbers")
    return np.ascontiguousarray(v)


def _validate(
    X: ArrayLike, y: ArrayLike, C: float, epsilon: float
) -> tuple[np.ndarray, np.ndarray, float, float]:
    Xa = _as_matrix(X)
    ya = _as_target(y, Xa.shape[0])
    Cf = checks.number(C, "C", lo=0.0, lo_open=True, allowed="finite number > 0")
    ef = checks.svr_epsilon(epsilon, "epsilon", relative=False)
    return Xa, ya, Cf, ef


# --------------------------------------------------------------------------- public helpers


def svr_objective(
    X: ArrayLike, y: ArrayLike, coef: ArrayLike, intercept: float, C: float, epsilon: float
) -> float:
    """Primal objective ``0.5 ||w||^2 + C sum max(0, |y - X w - b| - eps)``."""
    Xa, ya, Cf, ef = _validate(X, y, C, epsilon)
    w = np.asarray(coef, dtype=float).reshape(-1)
    if w.shape[0] != Xa.shape[1]:
        raise InputError(
            f"has {w.shape[0]} values but X has {Xa.shape[1]} columns",
            field="coef",
            allowed=f"length {Xa.shape[1]}",
        )
    b = float(intercept)
    r = ya - Xa @ w - b
    return float(0.5 * (w @ w) + Cf * np.maximum(np.abs(r) - ef, 0.0).sum())


def _intercept_interval(s: np.ndarray, eps: float) -> tuple[float, float]:
    """Interval of minimizers of ``b -> sum_i max(0, |s_i - b| - eps)``.

    The function is piecewise linear with slope -n at -inf, rising by 1 at each
    of the 2n breakpoints ``s_i -+ eps``; its minimizers are between the n-th
    and (n+1)-th smallest breakpoints.
    """
    n = s.shape[0]
    brk = np.concatenate([s - eps, s + eps])
    part = np.partition(brk, [n - 1, n])
    return float(part[n - 1]), float(part[n])


def _median(a: np.ndarray) -> float:
    """The upper median (a scale heuristic: no averaging of the middle pair)."""
    k = a.shape[0] // 2
    return float(np.partition(a, k)[k])


def _residual_scale(y: np.ndarray, eps: float) -> float:
    """Robust scale of y used to make tolerances scale-free (module docstring)."""
    dev = y - _median(y)
    np.abs(dev, out=dev)
    s = 1.4826 * _median(dev)
    if s <= 0.0:
        s = float(dev.mean())
    s = max(s, eps)
    if s <= 0.0:
        s = max(float(np.max(np.abs(y))), 1.0)
    return s


# --------------------------------------------------------------------------- small dense algebra
# Direct LAPACK calls: the systems here are at most (d+1) x (d+1) and the
# overhead of the numpy.linalg wrappers dominated their cost.


def _spd_solve(H: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Solve H x = g for symmetric positive (semi)definite H; least squares if singular."""
    _, x, info = _lapack.dposv(H, g)
    if info != 0:
        x = np.linalg.lstsq(H, g, rcond=None)[0]
    return x


def _svd(A: np.ndarray, full: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u, s, vt, info = _lapack.dgesdd(A, compute_uv=1, full_matrices=1 if full else 0)
    if info != 0:
        u, s, vt = np.linalg.svd(A, full_matrices=full)
    return u, s, vt


# --------------------------------------------------------------------------- solver
#
# OpenBLAS runs a matrix-vector product on several threads once it has more
# than about 9,000 elements; on a loaded machine those threads stall for
# milliseconds.  Products with the n x d data matrix are therefore done in row
# blocks below that size (single-threaded, and predictable).
_BLAS_SERIAL = 8192
#
# Large-array arithmetic below uses explicit ``out=`` buffers: expressions that
# build large temporaries were measurably slower here.
#
# Shrinking: once the band is small, samples far from both tube edges keep
# their multiplier (0 inside, +-C outside) for the rest of the fit.  Problems
# with at least _SHRINK_MIN_N samples then continue on the samples within
# _SHRINK_MARGIN * mu of an edge, the others entering only through constant
# terms of the gradient; the exact polish that follows is checked on all
# samples, so a wrong guess costs time, never exactness.
_SHRINK_MIN_N = 20_000
_SHRINK_MARGIN = 10.0


class _Budget:
    """Iteration count, cancel event and progress callback, shared by the
    solver and its shrunk copies."""

    def __init__(
        self, max_iter: int, cancel: threading.Event | None, progress: ProgressCallback | None
    ) -> None:
        self.iterations = 0
        self.max_iter = max_iter
        self.cancel = cancel
        self.progress = progress
        self.fraction = 0.0

    def tick(self, message: str) -> bool:
        """Count one iteration; False when the budget is exhausted."""
        if self.cancel is not None and self.cancel.is_set():
            raise Cancelled("linear SVR fit cancelled")
        if self.iterations >= self.max_iter:
            return False
        self.iterations += 1
        emit(self.progress, "fit", min(self.fraction, 0.99), message)
        return True

    @property
    def exhausted(self) -> bool:
        return self.iterations >= self.max_iter


class _Solver:
    def __init__(
        self,
        X: np.ndarray,
        y: np.ndarray,
        C: float,
        eps: float,
        fit_intercept: bool,
        tol: float,
        budget: _Budget,
        *,
        s_r: float | None = None,
        g_off: np.ndarray | None = None,
        s_off: float = 0.0,
        child: bool = False,
    ) -> None:
        # Column-major: fast (blocked) matrix-vector products; row gathers are as fast.
        self.Xf = np.asfortranarray(X)
        self.X = self.Xf
        self.y, self.C, self.eps = y, C, eps
        self.n, self.d = X.shape
        self.icpt = bool(fit_intercept)
        self.tol = tol
        self.budget = budget
        self._tick = budget.tick
        # Constant gradient terms of the samples fixed by shrinking:
        # g_off = sum x_i theta_i and s_off = sum theta_i over those samples.
        self.g_off = np.zeros(self.d) if g_off is None else g_off
        self.s_off = float(s_off)
        self.child = child
        self.shrink = True
        self.s_r = _residual_scale(y, eps) if s_r is None else s_r
        self.ymax = float(np.max(np.abs(y)))
        absX = np.abs(self.Xf)
        self.col_max = absX.max(axis=0)
        self.col_abs = absX.sum(axis=0)
        del absX
        self.p = self.d + (1 if self.icpt else 0)
        # Column equilibration of the small KKT systems (1 / rms of each column).
        rms = np.sqrt(np.einsum("ij,ij->j", self.Xf, self.Xf) / self.n)
        zscale = np.ones(self.p)
        zscale[: self.d] = np.where(rms > 0, 1.0 / np.where(rms > 0, rms, 1.0), 1.0)
        self.zscale = zscale
        self.tol_theta = max(tol, 64 * _MACH) * C
        n = self.n
        # Row blocks for matrix-vector products (see _BLAS_SERIAL).
        rows = max(1, _BLAS_SERIAL // max(self.d, 1))
        self._blocks = [(s, min(s + rows, n)) for s in range(0, n, rows)]
        self._acc = np.empty((len(self._blocks), self.d))
        self._qu = np.empty(n)
        self._ql = np.empty(n)
        self._th = np.empty(n)
        self._tmp = np.empty(n)

    # ---- bookkeeping
    def _round_r(self, w: np.ndarray, b: float) -> float:
        return 64 * _MACH * (self.ymax + float(self.col_max @ np.abs(w)) + abs(b))

    def _tol_r(self, w: np.ndarray, b: float) -> float:
        return max(self.tol * self.s_r, self._round_r(w, b))

    # ---- products with X, in blocks small enough for single-threaded BLAS
    def _mv(self, w: np.ndarray, out: np.ndarray) -> np.ndarray:
        """out = X @ w."""
        Xf = self.Xf
        for s, e in self._blocks:
            np.matmul(Xf[s:e], w, out=out[s:e])
        return out

    def _rmv(self, v: np.ndarray) -> np.ndarray:
        """X.T @ v."""
        Xf, acc = self.Xf, self._acc
        for i, (s, e) in enumerate(self._blocks):
            np.matmul(Xf[s:e].T, v[s:e], out=acc[i])
        return acc.sum(axis=0)

    def _dot(self, a: np.ndarray, b: np.ndarray) -> float:
        n = a.shape[0]
        if n <= _BLAS_SERIAL:
            return float(a @ b)
        return float(
            sum(float(a[s : s + _BLAS_SERIAL] @ b[s : s + _BLAS_SERIAL]) for s in range(0, n, _BLAS_SERIAL))
        )

    @staticmethod
    def _gram(A: np.ndarray, Aw: np.ndarray, out: np.ndarray) -> np.ndarray:
        """out = Aw.T @ A, in row blocks."""
        m, d = A.shape
        rows = max(1, 65536 // max(d * d, 1))  # small blocks: single-threaded gemm
        if m <= rows:
            np.matmul(Aw.T, A, out=out)
            return out
        out[...] = 0.0
        for s in range(0, m, rows):
            out += Aw[s : s + rows].T @ A[s : s + rows]
        return out

    def _wgram(self, wt: np.ndarray, out: np.ndarray) -> np.ndarray:
        """out = X.T @ diag(wt) @ X, in row blocks."""
        Xf, n = self.Xf, self.n
        rows = max(1, 200_000 // max(self.d * self.d, 1))  # small gemms, few calls
        out[...] = 0.0
        for s in range(0, n, rows):
            Xb = Xf[s : s + rows]
            out += (Xb * wt[s : s + rows, None]).T @ Xb
        return out

    def _residual(self, w: np.ndarray, b: float, out: np.ndarray | None = None) -> np.ndarray:
        """r = y - X w - b."""
        out = np.empty(self.n) if out is None else out
        self._mv(w, out)
        np.subtract(self.y, out, out=out)
        if b:
            out -= b
        return out

    # ---- smoothed problem
    def _smooth_theta(self, r: np.ndarray, mu: float) -> np.ndarray:
        """theta_i = C (h'(r_i - eps) - h'(-r_i - eps)) into the theta buffer."""
        a = self.eps - 0.5 * mu
        k = self.C / mu
        C = self.C
        th, qu, ql = self._th, self._qu, self._ql
        if a >= 0.0:  # the two quadratic bands do not overlap
            np.abs(r, out=qu)
            np.subtract(qu, a, out=qu)
            np.multiply(qu, k, out=qu)
            np.maximum(qu, 0.0, out=qu)
            np.minimum(qu, C, out=qu)  # |theta|
            np.copysign(qu, r, out=th)
        else:
            np.subtract(r, a, out=qu)
            np.multiply(qu, k, out=qu)
            np.maximum(qu, 0.0, out=qu)
            np.minimum(qu, C, out=qu)
            np.add(r, a, out=ql)
            np.multiply(ql, -k, out=ql)
            np.maximum(ql, 0.0, out=ql)
            np.minimum(ql, C, out=ql)
            np.subtract(qu, ql, out=th)
        return th

    def _band(self, mu: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Samples in the quadratic band and their Hessian weights (None: all 1)."""
        C, qu, ql = self.C, self._qu, self._ql
        if self.eps - 0.5 * mu >= 0.0:
            inb = qu > 0.0
            inb &= qu < C
            return inb.nonzero()[0], None
        bu = (qu > 0.0) & (qu < C)
        bl = (ql > 0.0) & (ql < C)
        B = np.flatnonzero(bu | bl)
        return B, bu[B].astype(float) + bl[B]

    def _newton_system(
        self,
        w: np.ndarray,
        th: np.ndarray,
        B: np.ndarray,
        nw: np.ndarray | None,
        cmu: float,
        H: np.ndarray,
        grad: np.ndarray,
        gtol: tuple[float, float],
    ) -> bool:
        """The gradient ``grad`` and Hessian ``H`` of the smoothed objective at (w, b) on
        the piece of band ``B`` (Hessian weights ``nw``, None: all 1); False when the
        point is stationary to rounding level (``gtol``: the b and w tolerances)."""
        X, d = self.X, self.d
        gw = grad[:d]
        np.subtract(w, self._rmv(th), out=gw)
        gw -= self.g_off
        if B.size > self.n // 8:
            # Large band: weighted products over all rows, no gathered copy.
            wt = np.zeros(self.n)
            wt[B] = cmu if nw is None else cmu * nw
            self._wgram(wt, H[:d, :d])
            hbb = float(wt.sum())
            colsum = self._rmv(wt) if self.icpt else None
        else:
            XB = X[B]
            if nw is None:
                XBw = XB * cmu
                hbb = cmu * B.size
            else:
                XBw = XB * (cmu * nw)[:, None]
                hbb = cmu * float(nw.sum())
            self._gram(XB, XBw, H[:d, :d])
            colsum = XBw.sum(axis=0) if self.icpt else None
        H[:d, :d].flat[:: d + 1] += 1.0
        gtol_b, gtol_w = gtol
        if self.icpt:
            grad[d] = -(float(th.sum()) + self.s_off)
            H[:d, d] = colsum
            H[d, :d] = colsum
            # No sample in the band: the objective is linear in b locally; damp the b step.
            H[d, d] = hbb if hbb > 0 else cmu
            return not (abs(grad[d]) <= gtol_b and np.abs(gw).max() <= gtol_w)
        return not np.abs(gw).max() <= gtol_w

    def _line_search(
        self, r: np.ndarray, r_try: np.ndarray, dr: np.ndarray, ws: float, ss: float, f0: float, mu: float
    ) -> float:
        """The step length t along the Newton direction (residual change ``dr``) from the
        residuals ``r``; ``r_try`` and the theta buffer hold the residuals and multipliers
        at r - t dr when it returns.

        Line search on phi'(t) (increasing, piecewise linear): find a bracket [lo, hi]
        with phi'(lo) <= 0 < phi'(hi) (doubling t beyond 1 while phi' < 0), then regula
        falsi (Illinois) until |phi'(t)| <= 0.1 |phi'(0)|."""
        tmp = self._tmp

        def dphi(t: float) -> float:
            np.multiply(dr, t, out=tmp)
            np.subtract(r, tmp, out=r_try)
            return ws + t * ss - self._dot(self._smooth_theta(r_try, mu), dr)

        t = 1.0
        ft = dphi(t)
        lo, flo = 0.0, f0
        while ft < 0.1 * f0 and t < 1e8:
            lo, flo = t, ft
            t *= 4.0
            ft = dphi(t)
        if ft > 0.1 * -f0:
            hi, fhi = t, ft
            side = 0
            for _ls in range(40):
                t = hi - fhi * (hi - lo) / (fhi - flo)
                if not (lo < t < hi):
                    t = 0.5 * (lo + hi)
                ft = dphi(t)
                if abs(ft) <= 0.1 * -f0 or hi - lo <= 1e-14 * hi:
                    break
                if ft > 0:
                    hi, fhi = t, ft
                    if side == 1:
                        flo *= 0.5  # Illinois modification
                    side = 1
                else:
                    lo, flo = t, ft
                    if side == -1:
                        fhi *= 0.5
                    side = -1
        return t

    def _newton_stage(
        self,
        w: np.ndarray,
        b: float,
        r: np.ndarray,
        mu: float,
        max_steps: int,
        hint: np.ndarray | None = None,
    ) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Minimize the mu-smoothed objective from (w, b) with residuals r.

        Finite Newton method: on the current piece (fixed sets of samples in the
        quadratic band and beyond it) the smoothed objective is quadratic, so a
        full step that stays on the piece is exact.  Returns (w, b, r, theta,
        above, below, B): smoothed multipliers, masks of the samples beyond the
        band on either side, and the band samples.

        ``hint`` (the band of the previous, wider stage) replaces the band in
        the Hessian of the first step.  After mu shrinks, the samples of the old
        band usually still form the right piece, but the current residuals
        still sit where the wider band put them, often outside the new band;
        the hinted step lands on the new minimizer of that piece directly
        (any positive definite matrix gives a descent direction, and the line
        search keeps the step safe).
        """
        C, d, p = self.C, self.d, self.p
        r = r.copy()
        r_try = np.empty(self.n)
        cmu = C / mu
        th = self._smooth_theta(r, mu)
        B, nw = self._band(mu)
        H = np.empty((p, p))
        grad = np.empty(p)
        gtol = (1e-13 * C * self.n, 1e-13 * (C * self.col_abs.max() + float(np.abs(w).max())))
        for _ in range(max_steps):
            if not self._tick("smoothing Newton"):
                break
            if hint is not None:
                B, nw, hint = hint, None, None
            if not self._newton_system(w, th, B, nw, cmu, H, grad, gtol):
                break  # stationary to rounding level
            step = _spd_solve(H, grad)
            np.negative(step, out=step)
            f0 = float(grad @ step)
            if not f0 < 0.0:
                break
            sw = step[:d]
            sb = float(step[d]) if self.icpt else 0.0
            dr = self._mv(sw, np.empty(self.n))
            if sb:
                dr += sb
            ws = float(w @ sw) - float(self.g_off @ sw) - self.s_off * sb
            ss = float(sw @ sw)
            t = self._line_search(r, r_try, dr, ws, ss, f0, mu)
            w = w + t * sw
            b = b + t * sb
            r, r_try = r_try, r
            th = self._th
            B_new, nw = self._band(mu)
            same = t == 1.0 and np.array_equal(B_new, B)
            B = B_new
            if same:
                break
        return w, b, r, th.copy(), th >= C, th <= -C, B

    # ---- exact polish
    def _bounds(self, cS: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Box [lo, hi] of theta for edge samples of classes cS."""
        C = self.C
        if self.eps == 0.0:
            return np.full(cS.shape, -C), np.full(cS.shape, C)
        up = cS == _EDGE_UP
        return np.where(up, 0.0, -C), np.where(up, C, 0.0)

    def _solve_restricted(
        self, S: np.ndarray, t: np.ndarray, theta0: np.ndarray, g: np.ndarray, c0: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Solve the KKT system of one partition (see module docstring).

        Returns (z, theta_star, rho): the primal (w[, b]) minimizing the restricted
        objective over the least-squares solutions of [X_S 1] z = t, the edge
        multipliers closest to theta0 that satisfy the stationarity equations, and
        the least-squares residual rho (nonzero iff the edge equations are
        inconsistent).
        """
        d, p = self.d, self.p
        m = S.size
        # Work in equilibrated coordinates z = D zh, D = diag(zscale): the
        # system matrix is A D, the objective matrix D E D, and the linear term D G.
        D = self.zscale
        A = np.empty((m, p))
        A[:, :d] = self.X[S]
        if self.icpt:
            A[:, d] = 1.0
        A *= D
        if m > 8 * p:
            Q, R = np.linalg.qr(A)
            Ur, s, Vt = _svd(R, False)
            U = Q @ Ur
        else:
            U, s, Vt = _svd(A, m < p)
        rank = int(np.count_nonzero(s > s[0] * max(m, p) * _MACH)) if s.size and s[0] > 0 else 0
        U = U[:, :rank]
        sr = s[:rank]
        Vr = Vt[:rank].T
        z = Vr @ ((U.T @ t) / sr) if rank else np.zeros(p)
        rho = t - A @ z
        rho -= U @ (U.T @ rho)  # the exact LS residual is orthogonal to range(A)
        G = np.empty(p)
        G[:d] = g
        Ediag = D * D
        if self.icpt:
            G[d] = -c0
            Ediag[d] = 0.0
        G *= D
        if rank < p:
            N = Vt[rank:].T
            M = N.T @ (Ediag[:, None] * N)
            for _ in range(2):  # one step of iterative refinement
                z = z + N @ _spd_solve(M, N.T @ (G - Ediag * z))
        e = Ediag * z - G - A.T @ theta0
        theta_star = theta0 + U @ ((Vr.T @ e) / sr) if rank else theta0.copy()
        return z * D, theta_star, rho

    def _active_set(self, cls: np.ndarray, theta: np.ndarray, budget: int) -> _Solution | None:
        """Exact polish from a partition: a primal active-set method on the dual.

        ``cls`` gives each sample's set, ``theta`` the multipliers (used as the
        starting values on the edge set).  Returns (w, b, theta) when every KKT
        condition holds within the tolerance, None when the budget runs out.
        """
        X, y, C, eps, n = self.X, self.y, self.C, self.eps, self.n
        cls = cls.copy()
        theta = theta.copy()
        theta[cls == _INSIDE] = 0.0
        theta[cls == _ABOVE] = C
        theta[cls == _BELOW] = -C
        S = np.flatnonzero(np.abs(cls) == 1)
        cS = cls[S]
        thS = np.clip(theta[S], *self._bounds(cS))  # a feasible start
        theta[S] = 0.0  # theta now holds the fixed part
        g = self._rmv(theta) + self.g_off  # maintained incrementally below
        c0 = -(float(theta.sum()) + self.s_off)
        tol_th = self.tol_theta
        snap_th = 64 * _MACH * C
        # Allowed residual interval of every sample (edge samples: unrestricted).
        # The polish aims at exactness: a residual counts as off its set beyond
        # tol_s (1000 times stricter than tol, or rounding).  If the budget runs
        # out first, the last exact solve whose violations were all within
        # tol * s_r (the convergence test) is returned instead.
        tol_l0 = self.tol * self.s_r
        tol_s0 = 1e-3 * tol_l0
        fallback = None
        # indexed by class + 2: below, lower edge, inside, upper edge, above
        lo_tbl = np.array([-np.inf, -np.inf, -eps, -np.inf, eps])
        hi_tbl = np.array([-eps, np.inf, eps, np.inf, np.inf])
        ci = cls.astype(np.intp) + 2
        r_lo = lo_tbl[ci]
        r_hi = hi_tbl[ci]
        r = np.empty(n)
        w = np.zeros(self.d)
        b = 0.0
        for _ in range(budget):
            if not self._tick("active-set polish"):
                return None
            if S.size == 0:
                if self.child and self.icpt:
                    return None  # the parent, which sees every sample, finds b
                w = g.copy()
                if self.icpt:
                    self._residual(w, 0.0, out=r)
                    lo_b, hi_b = _intercept_interval(r, eps)
                    b = 0.5 * (lo_b + hi_b)
                else:
                    b = 0.0
            else:
                tS = y[S] - eps * cS
                lo, hi = self._bounds(cS)
                z, th_star, rho = self._solve_restricted(S, tS, thS, g, c0)
                w = z[: self.d]
                b = float(z[self.d]) if self.icpt else 0.0
                tol_r = max(tol_s0, 16.0 * self._round_r(w, b))
                if np.abs(rho).max() > tol_r:
                    # Inconsistent edge equations: the dual decreases linearly along rho.
                    delta, cap = rho, np.inf
                else:
                    delta, cap = th_star - thS, 1.0
                pos = delta > 0.0
                neg = delta < 0.0
                a = np.full(S.size, np.inf)
                a[pos] = (hi[pos] - thS[pos]) / delta[pos]
                a[neg] = (lo[neg] - thS[neg]) / delta[neg]
                if cap == 1.0:
                    # Overshoots at rounding level do not block a full step (they
                    # are clipped; anything larger is a real bound).
                    tgt = th_star
                    a[(tgt <= hi + snap_th) & (tgt >= lo - snap_th)] = np.inf
                np.maximum(a, 0.0, out=a)
                alpha = float(a.min())
                if alpha < cap:
                    block = a <= alpha * (1.0 + 1e-12) + 1e-300
                    new = np.clip(thS + alpha * delta, lo, hi)
                    hit_hi = pos[block]
                    lo_blk, hi_blk = lo[block], hi[block]
                    th_out = np.where(hit_hi, hi_blk, lo_blk)
                    cls_out = np.where(
                        hit_hi,
                        np.where(hi_blk >= C, _ABOVE, _INSIDE),
                        np.where(lo_blk <= -C, _BELOW, _INSIDE),
                    ).astype(np.int8)
                    out = S[block]
                    cls[out] = cls_out
                    theta[out] = th_out
                    ci = cls_out.astype(np.intp) + 2
                    r_lo[out] = lo_tbl[ci]
                    r_hi[out] = hi_tbl[ci]
                    g += X[out].T @ th_out
                    c0 -= float(th_out.sum())
                    keep = ~block
                    S, cS, thS = S[keep], cS[keep], new[keep]
                    continue
                thS = np.clip(th_star, lo, hi)
            # The restricted system is solved exactly: check the fixed samples.
            self._residual(w, b, out=r)
            rnd = self._round_r(w, b)
            tol_r = max(tol_s0, 16.0 * rnd)
            over = np.maximum(r_lo - r, r - r_hi)
            viol = over > tol_r
            unbalanced = S.size == 0 and self.icpt and abs(c0) > tol_th * max(1.0, math.sqrt(n))
            if unbalanced:
                # Unbalanced with no edge sample: samples sitting on the edge join it.
                viol |= np.abs(np.abs(r) - eps) <= tol_r
            rel = np.flatnonzero(viol)
            if rel.size == 0:
                theta[S] = thS
                return w, b, theta
            if not unbalanced and float(over[rel].max()) <= max(tol_l0, rnd):
                th_fb = theta.copy()
                th_fb[S] = thS
                fallback = (w.copy(), b, th_fb)
            # Release the worst violators only, few enough that the edge set
            # stays at most one sample over-determined: releasing all of them
            # at once can cycle (they return to their bounds at once).
            k = max(1, self.p + 1 - S.size)
            if rel.size > k:
                rel = np.sort(rel[np.argpartition(-over[rel], k - 1)[:k]])
            th_rel = theta[rel]
            cr = cls[rel]
            new_c = np.where(
                cr == _ABOVE,
                _EDGE_UP,
                np.where(cr == _BELOW, _EDGE_LO, np.where(r[rel] > 0, _EDGE_UP, _EDGE_LO)),
            ).astype(np.int8)
            cls[rel] = new_c
            theta[rel] = 0.0
            r_lo[rel] = -np.inf
            r_hi[rel] = np.inf
            g -= X[rel].T @ th_rel
            c0 += float(th_rel.sum())
            S = np.concatenate([S, rel])
            cS = np.concatenate([cS, new_c])
            thS = np.concatenate([thS, th_rel])
        return fallback

    # ---- KKT measure
    def kkt(
        self, w: np.ndarray, b: float, theta: np.ndarray, r: np.ndarray | None = None
    ) -> tuple[float, float]:
        """(scale-free KKT violation, rounding floor of it); see the module docstring."""
        C, eps = self.C, self.eps
        if r is None:
            r = self._residual(w, b)
        lower = np.where(theta > 0, eps, np.where(theta <= -C, -np.inf, -eps))
        upper = np.where(theta < 0, -eps, np.where(theta >= C, np.inf, eps))
        np.subtract(lower, r, out=lower)
        np.subtract(r, upper, out=upper)
        v = max(float(lower.max()), float(upper.max()), 0.0) / self.s_r
        v = max(v, max(0.0, float(np.abs(theta).max()) - C) / C)
        if self.icpt:
            v = max(v, abs(float(theta.sum())) / (C * self.n))
        gap = float(np.abs(w - self._rmv(theta)).max())
        v = max(v, gap / (C * float(self.col_abs.max()) + float(np.abs(w).max()) + 1e-300))
        return v, self._round_r(w, b) / self.s_r

    # ---- driver
    def _finish(self, w: np.ndarray, b: float, theta: np.ndarray, converged_hint: bool) -> LinearSVRResult:
        C, eps = self.C, self.eps
        # Snap multipliers that rounding left a hair away from a bound.
        snap = 64 * _MACH * C
        theta = theta.copy()
        theta[np.abs(theta) <= snap] = 0.0
        theta[theta >= C - snap] = C
        theta[theta <= -C + snap] = -C
        at = np.abs(theta)
        free = bool(np.any((at > 0.0) & (at < C)))
        if self.icpt and converged_hint and not free:
            # No free multiplier: b may be non-unique.
            lo_b, hi_b = _intercept_interval(self._residual(w, 0.0), eps)
            if hi_b - lo_b > self._tol_r(w, b):
                # b is not unique: take the midpoint of the optimal interval.
                b_mid = 0.5 * (lo_b + hi_b)
                r = self._residual(w, b_mid)
                th_mid = np.where(r > eps, C, np.where(r < -eps, -C, 0.0))
                v_mid, _ = self.kkt(w, b_mid, th_mid)
                v_cur, _ = self.kkt(w, b, theta)
                if v_mid <= max(v_cur, self.tol):
                    b, theta = b_mid, th_mid
        r = self._residual(w, b)
        viol, floor = self.kkt(w, b, theta, r)
        converged = viol <= max(self.tol, floor)
        np.abs(r, out=r)
        r -= eps
        np.maximum(r, 0.0, out=r)
        obj = float(0.5 * (w @ w) + C * r.sum())
        return LinearSVRResult(
            coef=w,
            intercept=float(b),
            objective=obj,
            dual_coef=theta,
            n_support=int(np.count_nonzero(theta)),
            iterations=self.budget.iterations,
            converged=bool(converged),
            kkt_violation=float(viol),
        )

    def _least_squares(self) -> np.ndarray:
        """Ridge-stabilized least-squares fit (w[, b]) through the normal equations."""
        X, y, d, p = self.X, self.y, self.d, self.p
        G = np.empty((p, p))
        self._gram(X, X, G[:d, :d])
        rhs = np.empty(p)
        rhs[:d] = self._rmv(y)
        if self.icpt:
            cs = X.sum(axis=0)
            G[:d, d] = cs
            G[d, :d] = cs
            G[d, d] = self.n
            rhs[d] = y.sum()
        G.flat[:: p + 1] *= 1.0 + 1e-10
        return _spd_solve(G, rhs)

    def run(self) -> LinearSVRResult:
        # Start from least squares; the first band holds about half the samples.
        z = self._least_squares()
        w = z[: self.d].copy()
        b = float(z[self.d]) if self.icpt else 0.0
        r = self._residual(w, b)
        dist = np.abs(r)
        dist -= self.eps
        np.abs(dist, out=dist)
        mu = max(2.0 * _median(dist), 1e-6 * self.s_r)
        self.n_stages = max(math.log10(mu / (1e-13 * self.s_r)) / 2.0, 1.0)
        kind, (w, b, theta) = self._stage_loop(w, b, r, mu, 0, None)
        if kind == "exact":
            return self._finish(w, b, theta, converged_hint=True)
        # Budget exhausted: report the better (in the primal objective) of the smoothed
        # Newton point and coef = X.T @ theta; far from a stage's optimum (huge n) the
        # latter can be far off.
        w_dual = self._rmv(theta)
        if self._objective(w_dual, b) < self._objective(w, b):
            w = w_dual
        return self._finish(w, b, theta, converged_hint=False)

    def _objective(self, w: np.ndarray, b: float) -> float:
        r = self._residual(w, b)
        np.abs(r, out=r)
        r -= self.eps
        np.maximum(r, 0.0, out=r)
        return float(0.5 * (w @ w) + self.C * r.sum())

    def _stage_loop(
        self, w: np.ndarray, b: float, r: np.ndarray, mu: float, stage: int, B: np.ndarray | None
    ) -> tuple[str, _Solution]:
        """Smoothing stages with decreasing mu, each followed (once the band is
        small) by an attempt at the exact polish.

        Returns ("exact", (w, b, theta)) or, when the budget runs out,
        ("smoothed", (w, b, theta)).
        """
        n, p, eps = self.n, self.p, self.eps
        mu_min = 1e-13 * self.s_r
        m_prev = n
        gate = 2 * p + 2  # polish once the band is this small
        target = p + 2  # the next mu aims at about this many band samples
        stuck_tries = 0
        dist = np.empty(n)
        while True:
            self.budget.fraction = min(stage / (self.n_stages + 1), 0.95)
            w, b, r, theta_s, above, below, B = self._newton_stage(
                w, b, r, mu, 30, hint=B if B is not None and stage > 0 else None
            )
            self._residual(w, b, out=r)  # refresh (the stage updates r incrementally)
            m = B.size
            last = mu <= mu_min or self.budget.exhausted
            # Band not shrinking with mu: many samples sit exactly on the edges
            # (degenerate data); try the polish on the whole band, briefly.
            stuck = stage > 0 and m > gate and m > 0.5 * m_prev and stuck_tries < 2
            if m <= gate or stuck or last:
                cls = np.zeros(n, dtype=np.int8)
                cls[above] = _ABOVE
                cls[below] = _BELOW
                tB = theta_s[B]
                cls[B] = np.where(
                    tB > 0, _EDGE_UP, np.where(tB < 0, _EDGE_LO, np.where(r[B] >= 0, _EDGE_UP, _EDGE_LO))
                )
                if last:
                    budget = self.budget.max_iter
                elif stuck:
                    stuck_tries += 1
                    budget = 2
                else:
                    budget = self.budget.max_iter  # monotone: let it finish
                out = self._active_set(cls, theta_s, budget)
                if out is not None:
                    return "exact", out
            if last:
                return "smoothed", (w, b, theta_s)
            # Next band: aim at ~target samples, shrinking mu by 10 to 100 per stage.
            np.abs(r, out=dist)
            dist -= eps
            np.abs(dist, out=dist)
            k = min(target, n - 1)
            guess = 2.0 * float(np.partition(dist, k)[k])
            mu_next = max(min(max(guess, 0.01 * mu), 0.1 * mu), mu_min)
            if self.shrink and n >= _SHRINK_MIN_N and stage >= 1:
                keep = dist <= _SHRINK_MARGIN * mu
                if p < np.count_nonzero(keep) <= n // 4:
                    out = self._solve_shrunk(w, b, r, keep, mu_next, stage + 1, B)
                    if out is not None:
                        return "exact", out
                    self.shrink = False
            m_prev = max(m, 1)
            mu = mu_next
            stage += 1

    def _solve_shrunk(
        self, w: np.ndarray, b: float, r: np.ndarray, keep: np.ndarray, mu: float, stage: int, B: np.ndarray
    ) -> _Solution | None:
        """Continue on the samples in ``keep`` (see _SHRINK_MIN_N), then polish
        exactly on all samples from the partition found.  None if that fails."""
        C, eps = self.C, self.eps
        A = np.flatnonzero(keep)
        theta_f = np.where(np.abs(r) > eps, np.copysign(C, r), 0.0)
        theta_f[A] = 0.0
        child = _Solver(
            self.X[A],
            self.y[A],
            C,
            eps,
            self.icpt,
            self.tol,
            self.budget,
            s_r=self.s_r,
            g_off=self.g_off + self._rmv(theta_f),
            s_off=self.s_off + float(theta_f.sum()),
            child=True,
        )
        child.n_stages = self.n_stages
        kind, (w, b, theta_a) = child._stage_loop(w, b, r[A], mu, stage, np.searchsorted(A, B))
        if kind != "exact":
            return None
        theta = theta_f
        theta[A] = theta_a
        cls = np.full(self.n, _INSIDE, dtype=np.int8)
        cls[theta >= C] = _ABOVE
        cls[theta <= -C] = _BELOW
        cls[(theta > 0) & (theta < C)] = _EDGE_UP
        cls[(theta < 0) & (theta > -C)] = _EDGE_LO
        return self._active_set(cls, theta, self.budget.max_iter)


def fit_linear_svr(
    X: ArrayLike,
    y: ArrayLike,
    *,
    C: float = 1.0,
    epsilon: float = 0.1,
    fit_intercept: bool = True,
    tol: float = 1e-10,
    max_iter: int = 200,
    cancel: threading.Event | None = None,
    progress: ProgressCallback | None = None,
) -> LinearSVRResult:
    """Solve the linear epsilon-SVR primal exactly (see the module docstring).

    Parameters
    ----------
    X, y : (n, d) and (n,) arrays of finite numbers (n >= 1, d >= 1).
    C : float > 0, weight of the epsilon-insensitive loss.
    epsilon : float >= 0, half-width of the tube.
    fit_intercept : fit ``b`` (unregularized); if False ``b = 0``.
    tol : KKT tolerance, scale-free (see "Convergence test" in the module
        docstring).
    max_iter : budget of iterations (Newton steps plus active-set steps).
    cancel : optional object with ``is_set()`` (e.g. ``threading.Event``),
        checked before every iteration; raises :class:`auvtui.errors.Cancelled`
        when set.
    progress : optional ``progress(event)``, called once per iteration with a ``fit``
        :class:`~auvtui.progress.ProgressEvent`; its ``fraction`` in [0, 1) is a rough
        estimate of the work done.

    Returns
    -------
    LinearSVRResult.  When ``b`` is not unique it is the midpoint of the
    optimal interval (e.g. ``w = 0`` and ``b = (max(y) + min(y)) / 2`` when the
    whole sample fits inside the tube).

    Raises
    ------
    InputError for bad arguments, Cancelled when ``cancel`` is set.
    """
    Xa, ya, Cf, ef = _validate(X, y, C, epsilon)
    if (
        isinstance(tol, bool)
        or not isinstance(tol, numbers.Real)
        or not (math.isfinite(tol) and float(tol) > 0)
    ):
        raise InputError(f"got {tol!r}", field="tol", allowed="finite number > 0")
    if not isinstance(fit_intercept, (bool, np.bool_)):
        raise InputError(
            f"must be True or False, got {fit_intercept!r}", field="fit_intercept", allowed="True or False"
        )
    if isinstance(max_iter, bool) or not isinstance(max_iter, numbers.Integral) or max_iter < 1:
        raise InputError(f"got {max_iter!r}", field="max_iter", allowed="integer >= 1")
    if cancel is not None and not callable(getattr(cancel, "is_set", None)):
        raise InputError(
            "has no is_set() method", field="cancel", allowed="None or a threading.Event-like object"
        )
    if progress is not None and not callable(progress):
        raise InputError("is not callable", field="progress", allowed="None or a callable progress(event)")
    solver = _Solver(Xa, ya, Cf, ef, fit_intercept, float(tol), _Budget(int(max_iter), cancel, progress))
    return solver.run()
