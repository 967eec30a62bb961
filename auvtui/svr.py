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
   minimized by a finite Newton method (Hessian ``I + (C/mu) X_B^T X_B`` over
   the samples ``B`` in the quadratic band, Armijo backtracking), while ``mu``
   decreases geometrically from the spread of ``y``.  The smoothed solution
   gives ``theta_i = C * (h'(r_i - eps) - h'(-r_i - eps))`` in ``[-C, C]`` and
   a guess of which samples lie inside the tube, outside it, or on its edge.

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
   ``|r| > eps``, above but ``r < eps``, ...) join the edge set.  If the polish
   does not finish within its budget, smoothing resumes with a smaller ``mu``.

Why the result is exact
-----------------------
The problem is convex, so the KKT conditions are necessary and sufficient.
The polish returns ``(w, b, theta)`` with ``w = X^T theta`` (``coef`` is
computed as ``X.T @ dual_coef``), ``sum theta = 0``, ``|theta_i| <= C`` and
``theta_i`` in the subdifferential ``C * d max(0, |r| - eps)`` at ``r_i`` for
every sample.  That is optimality, up to floating-point rounding, and is
checked on the returned result.

Convergence test (``tol``)
--------------------------
``kkt_violation`` is the largest of

* ``max_i dist(r_i, R(theta_i)) / s_r``, where ``R(theta_i)`` is the set of
  residuals that ``theta_i`` allows (``|r| <= eps`` for ``theta_i = 0``,
  ``r = eps`` for ``0 < theta_i < C``, ``r >= eps`` for ``theta_i = C``,
  mirrored for negative ``theta_i``) and ``s_r = max(max(y) - min(y), eps)``
  (1 if that is 0);
* ``max(0, max_i |theta_i| - C) / C`` (always 0 by construction);
* ``|sum_i theta_i| / (C n)`` (with an intercept);
* ``max_j |w_j - (X^T theta)_j| / (C * sum_i |x_ij| + |w_j|)``.

These are invariant to scaling ``X``, ``y`` and ``C`` consistently.  The fit
has ``converged`` when ``kkt_violation <= max(tol, rounding level)``, where the
rounding level is ``64 * machine_eps * (max|y| + max|X w| + |b|) / s_r`` (the
accuracy residuals can be computed with).  The same tolerance decides, inside
the polish, whether a residual or a ``theta_i`` violates its set.

Non-unique intercept
--------------------
When ``b`` is not unique (for example when every sample fits inside the tube,
then ``w = 0``), every ``b`` in an interval is optimal.  We return the midpoint
of that interval, which is also what libsvm does when it has no free support
vectors; for the all-inside case it is ``(max(y) - eps + min(y) + eps) / 2``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .errors import Cancelled, InputError

__all__ = ["LinearSVRResult", "svr_objective", "fit_linear_svr"]

_MACH = float(np.finfo(float).eps)

# Sample classes used by the polish.
_INSIDE, _EDGE_UP, _EDGE_LO, _ABOVE, _BELOW = 0, 1, -1, 2, -2


@dataclass(frozen=True)
class LinearSVRResult:
    """Solution of the linear epsilon-SVR primal (see the module docstring)."""

    coef: np.ndarray        # (d,)
    intercept: float
    objective: float        # primal objective at (coef, intercept)
    dual_coef: np.ndarray   # (n,) theta_i = alpha_i - beta_i in [-C, C]; coef == X.T @ dual_coef
    n_support: int          # count of |theta_i| > 0
    iterations: int
    converged: bool
    kkt_violation: float    # scale-free max KKT violation at the end (module docstring)


# --------------------------------------------------------------------------- input checks

def _as_matrix(X: Any) -> np.ndarray:
    try:
        A = np.asarray(X, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"not a numeric array ({exc})", field="X",
                         allowed="2-D array of finite numbers, shape (n_samples, n_features)") from None
    if A.ndim != 2:
        raise InputError(f"must be 2-D, got shape {A.shape}", field="X",
                         allowed="2-D array of shape (n_samples, n_features)")
    if A.shape[0] < 1 or A.shape[1] < 1:
        raise InputError(f"needs at least one sample and one feature, got shape {A.shape}",
                         field="X", allowed="shape (n_samples >= 1, n_features >= 1)")
    if not np.all(np.isfinite(A)):
        raise InputError("contains NaN or infinite values", field="X", allowed="finite numbers")
    return np.ascontiguousarray(A)


def _as_target(y: Any, n: int) -> np.ndarray:
    try:
        v = np.asarray(y, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"not a numeric array ({exc})", field="y",
                         allowed="1-D array of finite numbers") from None
    if v.ndim == 2 and v.shape[1] == 1:
        v = v[:, 0]
    if v.ndim != 1:
        raise InputError(f"must be 1-D, got shape {v.shape}", field="y",
                         allowed="1-D array of length n_samples")
    if v.shape[0] != n:
        raise InputError(f"has {v.shape[0]} values but X has {n} rows", field="y",
                         allowed=f"length {n} (one value per row of X)")
    if not np.all(np.isfinite(v)):
        raise InputError("contains NaN or infinite values", field="y", allowed="finite numbers")
    return np.ascontiguousarray(v)


def _as_real(value: Any, field: str, *, positive: bool, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"must be a real number, got {value!r}", field=field, allowed=allowed)
    v = float(value)
    if not math.isfinite(v) or (v <= 0 if positive else v < 0):
        raise InputError(f"got {value!r}", field=field, allowed=allowed)
    return v


def _validate(X, y, C, epsilon):
    Xa = _as_matrix(X)
    ya = _as_target(y, Xa.shape[0])
    Cf = _as_real(C, "C", positive=True, allowed="finite number > 0")
    ef = _as_real(epsilon, "epsilon", positive=False, allowed="finite number >= 0")
    return Xa, ya, Cf, ef


# --------------------------------------------------------------------------- public helpers

def svr_objective(X, y, coef, intercept, C, epsilon) -> float:
    """Primal objective ``0.5 ||w||^2 + C sum max(0, |y - X w - b| - eps)``."""
    Xa, ya, Cf, ef = _validate(X, y, C, epsilon)
    w = np.asarray(coef, dtype=float).reshape(-1)
    if w.shape[0] != Xa.shape[1]:
        raise InputError(f"has {w.shape[0]} values but X has {Xa.shape[1]} columns",
                         field="coef", allowed=f"length {Xa.shape[1]}")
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


# --------------------------------------------------------------------------- solver

class _Solver:
    def __init__(self, X, y, C, eps, fit_intercept, tol, max_iter, cancel, progress):
        self.X, self.y, self.C, self.eps = X, y, C, eps
        self.n, self.d = X.shape
        self.icpt = bool(fit_intercept)
        self.tol = tol
        self.max_iter = max_iter
        self.cancel = cancel
        self.progress = progress
        self.iterations = 0
        self.fraction = 0.0
        spread = float(np.ptp(y))
        s_r = max(spread, eps)
        if s_r <= 0.0:
            s_r = max(float(np.max(np.abs(y))), 1.0)
        self.s_r = s_r
        self.ymax = float(np.max(np.abs(y)))
        self.xmax = float(np.max(np.abs(X)))
        self.col_abs = np.abs(X).sum(axis=0)
        self.p = self.d + (1 if self.icpt else 0)
        self.tol_theta = max(tol, 64 * _MACH) * C

    # ---- bookkeeping
    def _tick(self, message: str) -> bool:
        """Count one iteration; False when the budget is exhausted."""
        if self.cancel is not None and self.cancel.is_set():
            raise Cancelled("linear SVR fit cancelled")
        if self.iterations >= self.max_iter:
            return False
        self.iterations += 1
        if self.progress is not None:
            self.progress(min(self.fraction, 0.99), message)
        return True

    def _round_r(self, w, b) -> float:
        return 64 * _MACH * (self.ymax + self.xmax * float(np.abs(w).sum()) + abs(b))

    def _tol_r(self, w, b) -> float:
        return max(self.tol * self.s_r, self._round_r(w, b))

    # ---- smoothed objective
    def _smooth_eval(self, w, b, mu):
        r = self.y - self.X @ w
        if b:
            r -= b
        h = 0.5 * mu
        u_up = r - (self.eps - h)
        u_lo = -r - (self.eps - h)
        q_up = np.clip(u_up / mu, 0.0, 1.0)
        q_lo = np.clip(u_lo / mu, 0.0, 1.0)
        loss = float(q_up @ (u_up - h * q_up) + q_lo @ (u_lo - h * q_lo))
        F = 0.5 * float(w @ w) + self.C * loss
        return F, r, q_up, q_lo

    def _newton_stage(self, w, b, mu, max_steps):
        """Minimize the mu-smoothed objective; returns (w, b, r, q_up, q_lo, done)."""
        X, C = self.X, self.C
        F, r, q_up, q_lo = self._smooth_eval(w, b, mu)
        for _ in range(max_steps):
            if not self._tick(f"smoothing Newton, mu={mu:.3g}"):
                return w, b, r, q_up, q_lo, False
            theta = C * (q_up - q_lo)
            gw = w - X.T @ theta
            gb = -float(theta.sum()) if self.icpt else 0.0
            band_up = (q_up > 0.0) & (q_up < 1.0)
            band_lo = (q_lo > 0.0) & (q_lo < 1.0)
            wt = (C / mu) * (band_up.astype(float) + band_lo)
            B = np.flatnonzero(wt)
            XB = X[B]
            wB = wt[B]
            H = np.eye(self.p)
            XBw = XB * wB[:, None]
            H[: self.d, : self.d] += XBw.T @ XB
            grad = np.empty(self.p)
            grad[: self.d] = gw
            if self.icpt:
                colsum = XBw.sum(axis=0)
                H[: self.d, self.d] = colsum
                H[self.d, : self.d] = colsum
                hbb = float(wB.sum())
                # No sample in the band: F is linear in b locally; regularize the b step.
                H[self.d, self.d] = hbb if hbb > 0 else C / mu
                grad[self.d] = gb
            try:
                step = -np.linalg.solve(H, grad)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(H, grad, rcond=None)[0]
            slope = float(grad @ step)
            if not slope < 0.0:
                return w, b, r, q_up, q_lo, True
            sw = step[: self.d]
            sb = float(step[self.d]) if self.icpt else 0.0
            t = 1.0
            slack = 1e-13 * (abs(F) + 1.0)
            while True:
                F2, r2, qu2, ql2 = self._smooth_eval(w + t * sw, b + t * sb, mu)
                if F2 <= F + 1e-4 * t * slope + slack or t < 1e-10:
                    break
                t *= 0.5
            same = (t == 1.0 and np.array_equal(((qu2 > 0) & (qu2 < 1)), band_up)
                    and np.array_equal(((ql2 > 0) & (ql2 < 1)), band_lo)
                    and np.array_equal(qu2 == 1.0, q_up == 1.0)
                    and np.array_equal(ql2 == 1.0, q_lo == 1.0))
            w, b = w + t * sw, b + t * sb
            decrease = F - F2
            F, r, q_up, q_lo = F2, r2, qu2, ql2
            if same or (t < 1e-10) or (decrease <= 1e-15 * (abs(F) + 1.0) and -slope <= 1e-14 * (abs(F) + 1.0)):
                return w, b, r, q_up, q_lo, True
        return w, b, r, q_up, q_lo, False

    # ---- exact polish
    def _bounds(self, cls_S):
        C = self.C
        if self.eps == 0.0:
            lo = np.full(cls_S.shape, -C)
            hi = np.full(cls_S.shape, C)
        else:
            up = cls_S == _EDGE_UP
            lo = np.where(up, 0.0, -C)
            hi = np.where(up, C, 0.0)
        return lo, hi

    def _after_bound(self, hit_hi: np.ndarray, lo, hi):
        """New class of an edge sample whose theta reached a bound."""
        C = self.C
        return np.where(hit_hi, np.where(hi >= C, _ABOVE, _INSIDE),
                        np.where(lo <= -C, _BELOW, _INSIDE)).astype(np.int8)

    def _solve_restricted(self, S, t, theta0, g, c0):
        """Solve the KKT system of one partition (see module docstring).

        Returns (z, theta_star, rho): the primal (w[, b]) minimizing the restricted
        objective over the least-squares solutions of [X_S 1] z = t, the edge
        multipliers closest to theta0 that satisfy the stationarity equations, and
        the least-squares residual rho (nonzero iff the edge equations are
        inconsistent).
        """
        d, p = self.d, self.p
        A = self.X[S]
        if self.icpt:
            A = np.hstack([A, np.ones((A.shape[0], 1))])
        m = A.shape[0]
        if m >= p:
            Q, R = np.linalg.qr(A)
        else:
            Q, R = None, A
        Ur, s, Vt = np.linalg.svd(R, full_matrices=True)
        k = s.shape[0]
        rank = int(np.sum(s > s[0] * max(m, p) * _MACH)) if s[0] > 0 else 0
        Ur = Ur[:, :rank]
        U = Q @ Ur if Q is not None else Ur
        sr = s[:rank]
        Vr = Vt[:rank].T
        N = Vt[rank:].T
        del k
        z = Vr @ ((U.T @ t) / sr) if rank else np.zeros(p)
        rho = t - A @ z
        rho -= U @ (U.T @ rho)          # exact LS residual is orthogonal to range(A)
        G = np.empty(p)
        G[:d] = g
        if self.icpt:
            G[d] = -c0
        Ediag = np.ones(p)
        if self.icpt:
            Ediag[d] = 0.0
        if N.shape[1]:
            M = N.T @ (Ediag[:, None] * N)
            rhs = N.T @ (G - Ediag * z)
            try:
                u = np.linalg.solve(M, rhs)
            except np.linalg.LinAlgError:
                u = np.linalg.lstsq(M, rhs, rcond=None)[0]
            z = z + N @ u
        e = Ediag * z - G - A.T @ theta0
        if rank:
            theta_star = theta0 + U @ ((Vr.T @ e) / sr)
        else:
            theta_star = theta0.copy()
        return z, theta_star, rho

    def _active_set(self, cls, theta, budget):
        """Exact polish from a partition; returns (w, b, theta) or None."""
        X, y, C, eps = self.X, self.y, self.C, self.eps
        cls = cls.copy()
        theta = theta.copy()
        w = np.zeros(self.d)
        b = 0.0
        for _ in range(budget):
            if not self._tick("active-set polish"):
                return None
            edge = np.abs(cls) == 1
            S = np.flatnonzero(edge)
            theta[cls == _INSIDE] = 0.0
            theta[cls == _ABOVE] = C
            theta[cls == _BELOW] = -C
            theta_fixed = np.where(edge, 0.0, theta)
            g = X.T @ theta_fixed
            c0 = -float(theta_fixed.sum())
            if S.size == 0:
                w = g
                if self.icpt:
                    lo_b, hi_b = _intercept_interval(y - X @ w, eps)
                    b = 0.5 * (lo_b + hi_b)
                else:
                    b = 0.0
            else:
                cS = cls[S]
                tS = y[S] - eps * cS
                th0 = theta[S]
                z, th_star, rho = self._solve_restricted(S, tS, th0, g, c0)
                w_try = z[: self.d]
                b_try = float(z[self.d]) if self.icpt else 0.0
                tol_r = self._tol_r(w_try, b_try)
                lo, hi = self._bounds(cS)
                if np.max(np.abs(rho)) > tol_r:
                    delta, cap = rho, np.inf
                else:
                    delta, cap = th_star - th0, 1.0
                # ratio test
                with np.errstate(divide="ignore", invalid="ignore"):
                    a_hi = np.where(delta > 0, (hi - th0) / delta, np.inf)
                    a_lo = np.where(delta < 0, (lo - th0) / delta, np.inf)
                # Overshoots within the tolerance do not block a full step.
                if cap == 1.0:
                    a_hi = np.where(th0 + delta <= hi + self.tol_theta, np.inf, a_hi)
                    a_lo = np.where(th0 + delta >= lo - self.tol_theta, np.inf, a_lo)
                a_i = np.maximum(np.minimum(a_hi, a_lo), 0.0)
                alpha = float(a_i.min())
                if alpha < cap:
                    if not math.isfinite(alpha):  # cannot happen: rho has both signs
                        return None
                    block = a_i <= alpha * (1 + 1e-12) + 1e-300
                    new = th0 + alpha * delta
                    hit_hi = a_hi <= a_lo
                    new[block & hit_hi] = hi[block & hit_hi]
                    new[block & ~hit_hi] = lo[block & ~hit_hi]
                    theta[S] = np.clip(new, lo, hi)
                    newcls = cS.copy()
                    newcls[block] = self._after_bound(hit_hi[block], lo[block], hi[block])
                    cls[S] = newcls
                    continue
                theta[S] = np.clip(th_star, lo, hi)
                w, b = w_try, b_try
            # The restricted system is solved exactly: check the fixed samples.
            r = y - X @ w - b
            tol_r = self._tol_r(w, b)
            viol_in = (cls == _INSIDE) & (np.abs(r) > eps + tol_r)
            viol_up = (cls == _ABOVE) & (r < eps - tol_r)
            viol_lo = (cls == _BELOW) & (r > -eps + tol_r)
            if S.size == 0 and self.icpt and abs(c0) > self.tol_theta * max(1.0, math.sqrt(self.n)):
                # Unbalanced with no edge sample: samples sitting on the edge join it.
                on_edge = np.abs(np.abs(r) - eps) <= tol_r
                viol_in |= on_edge & (cls == _INSIDE)
                viol_up |= on_edge & (cls == _ABOVE)
                viol_lo |= on_edge & (cls == _BELOW)
            if not (viol_in.any() or viol_up.any() or viol_lo.any()):
                return w, b, theta
            cls[viol_in] = np.where(r[viol_in] > 0, _EDGE_UP, _EDGE_LO)
            cls[viol_up] = _EDGE_UP
            cls[viol_lo] = _EDGE_LO
        return None

    # ---- KKT measure
    def kkt(self, w, b, theta) -> tuple[float, float]:
        """(scale-free KKT violation, rounding floor of it)."""
        X, y, C, eps = self.X, self.y, self.C, self.eps
        r = y - X @ w - b
        zero = theta == 0.0
        full_up = theta >= C
        full_lo = theta <= -C
        mid_up = (theta > 0) & ~full_up
        mid_lo = (theta < 0) & ~full_lo
        dist = np.zeros(self.n)
        dist[zero] = np.maximum(np.abs(r[zero]) - eps, 0.0)
        dist[full_up] = np.maximum(eps - r[full_up], 0.0)
        dist[full_lo] = np.maximum(r[full_lo] + eps, 0.0)
        dist[mid_up] = np.abs(r[mid_up] - eps)
        dist[mid_lo] = np.abs(r[mid_lo] + eps)
        v = float(dist.max()) / self.s_r
        v = max(v, float(max(0.0, np.max(np.abs(theta)) - C)) / C)
        if self.icpt:
            v = max(v, abs(float(theta.sum())) / (C * self.n))
        stat = np.abs(w - X.T @ theta) / (C * self.col_abs + np.abs(w) + 1e-300)
        v = max(v, float(stat.max()))
        return v, self._round_r(w, b) / self.s_r

    # ---- driver
    def _finish(self, w, b, theta, converged_hint: bool) -> LinearSVRResult:
        X, y, C, eps = self.X, self.y, self.C, self.eps
        # Snap multipliers that rounding left a hair away from a bound.
        snap = 64 * _MACH * C
        theta = theta.copy()
        theta[np.abs(theta) <= snap] = 0.0
        theta[theta >= C - snap] = C
        theta[theta <= -C + snap] = -C
        w = X.T @ theta
        if self.icpt:
            lo_b, hi_b = _intercept_interval(y - X @ w, eps)
            if hi_b - lo_b > self._tol_r(w, b) and converged_hint:
                # b is not unique: take the midpoint of the optimal interval.
                b_mid = 0.5 * (lo_b + hi_b)
                r = y - X @ w - b_mid
                th_mid = np.where(r > eps, C, np.where(r < -eps, -C, 0.0))
                w_mid = X.T @ th_mid
                v_mid, _ = self.kkt(w_mid, b_mid, th_mid)
                v_cur, _ = self.kkt(w, b, theta)
                if v_mid <= max(v_cur, self.tol):
                    w, b, theta = w_mid, b_mid, th_mid
        viol, floor = self.kkt(w, b, theta)
        converged = viol <= max(self.tol, floor)
        obj = float(0.5 * (w @ w) + C * np.maximum(np.abs(y - X @ w - b) - eps, 0.0).sum())
        if self.progress is not None:
            self.progress(1.0, "converged" if converged else "stopped (not converged)")
        return LinearSVRResult(
            coef=w, intercept=float(b), objective=obj, dual_coef=theta,
            n_support=int(np.count_nonzero(theta)), iterations=self.iterations,
            converged=bool(converged), kkt_violation=float(viol),
        )

    def run(self) -> LinearSVRResult:
        X, y, C, eps, n = self.X, self.y, self.C, self.eps, self.n
        w = np.zeros(self.d)
        b = float(np.median(y)) if self.icpt else 0.0
        mu = self.s_r
        mu_min = 1e-13 * self.s_r
        n_stages = math.log(mu / mu_min) / math.log(10.0)
        stage = 0
        best = None
        while True:
            self.fraction = stage / (n_stages + 1)
            w, b, r, q_up, q_lo, _ = self._newton_stage(w, b, mu, 30)
            theta_s = C * (q_up - q_lo)
            best = (w, b, theta_s)
            in_band = ((q_up > 0) & (q_up < 1)) | ((q_lo > 0) & (q_lo < 1))
            m = int(in_band.sum())
            last = mu <= mu_min or self.iterations >= self.max_iter
            if m <= max(2 * self.p, n // 2) or mu <= 1e-6 * self.s_r or last:
                cls = np.zeros(n, dtype=np.int8)
                cls[q_up >= 1.0] = _ABOVE
                cls[q_lo >= 1.0] = _BELOW
                up_edge = in_band & (r >= 0)
                cls[up_edge] = _EDGE_UP
                cls[in_band & ~up_edge] = _EDGE_LO
                budget = 50 if last else 3 * self.p + 10
                out = self._active_set(cls, theta_s, budget)
                if out is not None:
                    return self._finish(*out, converged_hint=True)
            if last:
                break
            mu *= 0.1
            stage += 1
        w, b, theta_s = best
        return self._finish(w, b, theta_s, converged_hint=False)


def fit_linear_svr(X, y, *, C=1.0, epsilon=0.1, fit_intercept=True, tol=1e-10,
                   max_iter=200, cancel=None,
                   progress: Callable[[float, str], Any] | None = None) -> LinearSVRResult:
    """Solve the linear epsilon-SVR primal exactly (see the module docstring).

    Parameters
    ----------
    X, y : (n, d) and (n,) arrays of finite numbers.
    C : float > 0, weight of the epsilon-insensitive loss.
    epsilon : float >= 0, half-width of the tube.
    fit_intercept : fit ``b`` (unregularized); if False ``b = 0``.
    tol : KKT tolerance (scale-free; see "Convergence test" in the module docstring).
    max_iter : budget of iterations (Newton steps plus active-set steps).
    cancel : object with ``is_set()``, checked every iteration; raises
        :class:`auvtui.errors.Cancelled` when set.
    progress : ``progress(fraction, message)`` called once per iteration
        (and once more with fraction 1.0 at the end).
    """
    Xa, ya, Cf, ef = _validate(X, y, C, epsilon)
    if isinstance(tol, bool) or not isinstance(tol, numbers.Real) or not (math.isfinite(tol) and tol > 0):
        raise InputError(f"got {tol!r}", field="tol", allowed="finite number > 0")
    if isinstance(max_iter, bool) or not isinstance(max_iter, numbers.Integral) or max_iter < 1:
        raise InputError(f"got {max_iter!r}", field="max_iter", allowed="integer >= 1")
    if cancel is not None and not callable(getattr(cancel, "is_set", None)):
        raise InputError("has no is_set() method", field="cancel",
                         allowed="None or a threading.Event-like object")
    if progress is not None and not callable(progress):
        raise InputError("is not callable", field="progress",
                         allowed="None or a callable progress(fraction, message)")
    solver = _Solver(Xa, ya, Cf, ef, fit_intercept, float(tol), int(max_iter), cancel, progress)
    return solver.run()
