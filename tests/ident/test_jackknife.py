"""Leave-one-record-out, records alone, consistency and the jackknife, checked on a linear
least-squares problem where one Gauss-Newton step is exact (numpy's lstsq is the reference)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from auvtui.ident.refine.jackknife import Groups, consistency, jackknife_covariance, leave_one_out

P = 4


def linear_problem(rng, shift_last: float = 0.0, groups: int = 5, rows: int = 400):
    """y = X theta + e in ``groups`` records (each exciting its own mix of the parameters);
    the last record's data come from theta + shift_last (an inconsistent maneuver)."""
    theta = np.array([1.0, -2.0, 0.5, 3.0])
    Xs, ys = [], []
    for g in range(groups):
        X = rng.standard_normal((rows, P)) * (0.3 + (np.arange(P) == g % P))
        t = theta + (shift_last if g == groups - 1 else 0.0)
        Xs.append(X)
        ys.append(X @ t + rng.standard_normal(rows))
    X, y = np.vstack(Xs), np.concatenate(ys)
    est = np.linalg.lstsq(X, y, rcond=None)[0]
    # the least_squares convention: residual r(theta) = y - X theta, Jacobian dr/dtheta = -X
    r, J = y - X @ est, -X
    bounds = np.cumsum([0] + [rows] * groups)
    rowsets = [np.arange(bounds[k], bounds[k + 1]) for k in range(groups)]
    blocks = [(k, r[rs], J[rs]) for k, rs in enumerate(rowsets)]
    return est, J, r, Groups([f"g{k}" for k in range(groups)], rowsets, blocks), X, y


def test_leave_one_out_is_the_refit_without_the_record():
    rng = np.random.default_rng(0)
    est, J, r, groups, X, y = linear_problem(rng)
    folds = leave_one_out(est, J, r, groups)
    for k, rows in enumerate(groups.rows):
        keep = np.setdiff1d(np.arange(len(y)), rows)
        exact = np.linalg.lstsq(X[keep], y[keep], rcond=None)[0]
        np.testing.assert_allclose(folds[k], exact, rtol=1e-9, atol=1e-12)


def test_the_jackknife_covariance():
    folds = [np.array([1.0, 2.0]), np.array([3.0, 2.0]), np.array([2.0, 5.0])]
    # (K - 1)/K sum of outer products of the deviations from the mean (2, 3): typed out
    expect = (2 / 3) * np.array([[1 + 1 + 0, -1 + 1 + 0], [-1 + 1 + 0, 1 + 1 + 4]], float)
    np.testing.assert_allclose(jackknife_covariance(folds), expect)


def test_consistent_records_give_chi_square_statistics():
    # 60 independent draws of a correct linear model: the statistics are chi-square with their
    # degrees of freedom (mean = dof within its spread, a 1 % test rejects about 1 %)
    rng = np.random.default_rng(1)
    stats, dofs, ps = [], [], []
    for _ in range(60):
        est, J, r, groups, *_ = linear_problem(rng)
        for c in consistency(est, J, r, groups, ["a", "b", "c", "d"], max_lag=0):
            stats.append(c.chi2)
            dofs.append(c.dof)
            ps.append(c.p)
    mean_dof = float(np.mean(dofs))
    assert float(np.mean(stats)) == pytest.approx(mean_dof, rel=0.1)
    assert np.mean(np.array(ps) < 0.01) < 0.04


def test_an_inconsistent_record_is_found():
    rng = np.random.default_rng(2)
    est, J, r, groups, *_ = linear_problem(rng, shift_last=0.5)
    res = consistency(est, J, r, groups, ["a", "b", "c", "d"], max_lag=0)
    worst = min(res, key=lambda c: c.p)
    # the shifted record is far off (in chi-square terms), farther than any consistent one
    # (each of those is pulled a quarter of the way by the shifted record in its "others")
    assert worst.label == "g4" and worst.p < 1e-9
    assert worst.chi2 > chi2.isf(1e-9, worst.dof) and worst.worst_sd > 3
    assert worst.chi2 > 1.5 * max(c.chi2 for c in res if c.label != "g4")
