"""What a fit says when its training maneuvers are taken apart: leave-one-out estimates,
each maneuver fitted alone, the consistency chi-square and the jackknife covariance.

All of it comes from the final Jacobian J and residual rows r of an output-error fit (the
variable-projected rows of :class:`~auvtui.ident.refine.problem.Problem`: the window start
states are eliminated), grouped by the training record each shooting window was cut from.
With A = J^T J and g = J^T r over all rows, and A_k, g_k over the rows of record k, one
Gauss-Newton step from the fit theta gives

    theta_-k  = theta - (A - A_k)^+ (g - g_k)      the fit without record k
    theta_k   = theta - A_k^+ g_k                  record k fitted alone (in the directions it
                                                    determines)

(Morelli and Klein's and SIDPAC's cheap alternative to refitting; exact for a linear
problem). The leave-one-out values serve the held-out comparison of candidate models when
a session has no validation logs, and the jackknife covariance
(K - 1)/K sum (theta_-k - mean)(theta_-k - mean)^T, an interval that includes the spread
between maneuvers. The consistency test compares theta_k with theta_-k: for a model that
holds the vehicle their difference is noise of covariance C_k + C_-k (both sandwich
covariances, :func:`auvtui.ident.uncertainty.sandwich`), so d^T (C_k + C_-k)^+ d over the
directions that record k and the others both determine is chi-square.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2 as chi2_dist

from ...evaluate.adequacy import Consistency
from ..uncertainty import block_information, covariance_of, pinv_sym
from .problem import Problem

#: directions a record determines: eigenvalues of its scaled information above this share of
#: the largest
DETERMINED = 1e-4


@dataclass
class Groups:
    """Rows of the fit per training record: ``labels[k]`` and ``rows[k]`` (row indices), and
    the (record, residual rows, Jacobian rows) blocks per window and channel."""

    labels: list[str]
    rows: list[np.ndarray]
    blocks: list[tuple[int, np.ndarray, np.ndarray]]


def group_rows(problem: Problem, J: np.ndarray, r: np.ndarray, labels: Sequence[str]) -> Groups:
    """The rows of ``problem`` grouped by the record index of each window (``labels``: the
    training records' labels, in order), and the per-(window, channel) blocks the sandwich
    covariance takes, each tagged with its record."""
    nch = len(problem.options.channels)
    by_group: dict[int, list[np.ndarray]] = {}
    blocks = []
    for w, win in enumerate(problem.windows):
        a, b = int(problem.row_off[w]), int(problem.row_off[w + 1])
        by_group.setdefault(win.source, []).append(np.arange(a, b))
        rr = r[a:b].reshape(-1, nch)
        JJ = J[a:b].reshape(rr.shape[0], nch, -1)
        cnt = problem.count[(a // nch) : (b // nch)]
        for c in range(nch):
            ok = cnt[:, c] > 0
            if ok.sum() >= 2:
                blocks.append((win.source, rr[ok, c], JJ[ok, c, :]))
    keys = sorted(by_group)
    return Groups(
        [labels[k] if k < len(labels) else f"record {k + 1}" for k in keys],
        [np.concatenate(by_group[k]) for k in keys],
        [(keys.index(g), e, G) for g, e, G in blocks],
    )


@dataclass(frozen=True)
class FoldParts:
    """A = J^T J, g = J^T r and each record's A_k, g_k: the leave-one-record-out steps of the
    fit, or of any subset of its coefficients with the others held (their rows and columns)."""

    A: np.ndarray
    g: np.ndarray
    A_k: tuple[np.ndarray, ...]
    g_k: tuple[np.ndarray, ...]

    @classmethod
    def of(cls, J: np.ndarray, r: np.ndarray, rows: Sequence[np.ndarray]) -> FoldParts:
        A_k, g_k = [], []
        for k in rows:
            Jk, rk = J[k], r[k]
            A_k.append(Jk.T @ Jk)
            g_k.append(Jk.T @ rk)
        return cls(J.T @ J, J.T @ r, tuple(A_k), tuple(g_k))

    def folds(self, theta: np.ndarray, keep: Sequence[int] | None = None) -> list[np.ndarray]:
        """theta_-k of the coefficients ``keep`` (default: all) for every record."""
        t = np.asarray(theta, float)
        if keep is None:
            keep = range(len(t))
        ix = np.ix_(keep, keep)
        A, g, t = self.A[ix], self.g[keep], t[keep]
        return [t - pinv_sym(A - Ak[ix]) @ (g - gk[keep]) for Ak, gk in zip(self.A_k, self.g_k)]


def leave_one_out(theta: np.ndarray, J: np.ndarray, r: np.ndarray, groups: Groups) -> list[np.ndarray]:
    """theta_-k for every group (one Gauss-Newton step without its rows)."""
    return FoldParts.of(J, r, groups.rows).folds(theta)


def jackknife_covariance(folds: Sequence[np.ndarray]) -> np.ndarray:
    """(K - 1)/K sum (theta_-k - mean)(theta_-k - mean)^T."""
    F = np.asarray(folds, float)
    K = len(F)
    if K < 2:
        return np.full((F.shape[1], F.shape[1]), math.nan)
    D = F - F.mean(axis=0)
    return (K - 1) / K * (D.T @ D)


def _determined(A_k: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Orthonormal basis (p, r) of the directions the information A_k determines, in the
    coordinates scaled by ``scale`` (the full information's diagonal root)."""
    S = A_k / np.outer(scale, scale)
    lam, V = np.linalg.eigh(0.5 * (S + S.T))
    keep = lam > DETERMINED * max(float(lam.max()), 1e-300)
    return V[:, keep]


def consistency(
    theta: np.ndarray,
    J: np.ndarray,
    r: np.ndarray,
    groups: Groups,
    names: Sequence[str],
    folds: Sequence[np.ndarray] | None = None,
    max_lag: int | None = None,
) -> list[Consistency]:
    """Each record fitted alone against the others (module docstring): one
    :class:`~auvtui.evaluate.adequacy.Consistency` per record. Records that determine no
    direction are left out; fewer than 2 records give none."""
    if len(groups.rows) < 2:
        return []
    folds = list(folds) if folds is not None else leave_one_out(theta, J, r, groups)
    A = J.T @ J
    scale = np.sqrt(np.maximum(np.diag(A), 1e-300))
    # the sandwich parts of every block once; a record's and the others' covariances are sums
    As, Bs, ss, ns, lag = block_information([(e, G) for _, e, G in groups.blocks], max_lag)
    owner = np.array([g for g, _, _ in groups.blocks])
    A_all, B_all, ss_all, n_all = np.sum(As, axis=0), np.sum(Bs, axis=0), sum(ss), sum(ns)
    out = []
    for k, rows in enumerate(groups.rows):
        Jk, rk = J[rows], r[rows]
        Ak = Jk.T @ Jk
        basis = _determined(Ak, scale)
        if basis.shape[1] == 0:
            continue
        # record k alone, one step in the directions it determines (scaled coordinates)
        Sk = Ak / np.outer(scale, scale)
        gk = (Jk.T @ rk) / scale
        red = basis.T @ Sk @ basis
        step_s = basis @ np.linalg.solve(red, basis.T @ gk)
        alone = np.asarray(theta, float) - step_s / scale
        mine = np.flatnonzero(owner == k)
        if len(mine) == 0 or len(mine) == len(owner):
            continue
        A_k = np.sum([As[i] for i in mine], axis=0)
        B_k = np.sum([Bs[i] for i in mine], axis=0)
        s_k = sum(ss[i] for i in mine)
        n_k = sum(ns[i] for i in mine)
        C_k = covariance_of(A_k, B_k, s_k, n_k, lag).covariance
        C_rest = covariance_of(A_all - A_k, B_all - B_k, ss_all - s_k, n_all - n_k, lag).covariance
        d = (alone - folds[k]) * scale
        V = (C_k + C_rest) * np.outer(scale, scale)
        # compared only where the others determine the coefficients too (a direction that only
        # this record excites, e.g. the bow planes of their own multistep, has nothing to
        # disagree with: the others' fit leaves it where the record put it)
        S_rest = (A - Ak) / np.outer(scale, scale)
        both = basis @ _determined(basis.T @ S_rest @ basis, np.ones(basis.shape[1]))
        if both.shape[1] == 0:
            continue
        d_b = both.T @ d
        V_b = both.T @ V @ both
        if not np.all(np.isfinite(V_b)) or not np.all(np.isfinite(d_b)):
            continue
        stat = float(d_b @ pinv_sym(V_b) @ d_b)
        dof = int(both.shape[1])
        p = float(chi2_dist.sf(stat, dof))
        # the coefficient this record determines best that differs most, in its sd
        sd = np.sqrt(np.maximum(np.diag(V), 1e-300))
        z = np.abs(d) / sd
        share = np.sum((both**2), axis=1)  # how much of each coefficient lies in the compared directions
        z = np.where(share > 0.5, z, 0.0)
        j = int(np.argmax(z))
        out.append(Consistency(groups.labels[k], stat, dof, p, names[j] if z[j] > 0 else "", float(z[j])))
    return out
