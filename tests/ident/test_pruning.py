"""Backward elimination of the uninformative coefficients (auvtui.ident.refine.pruning)."""

from __future__ import annotations

import numpy as np
import pytest

from auvtui.ident.refine.jackknife import FoldParts
from auvtui.ident.refine.pruning import (
    JackknifeParts,
    SandwichParts,
    backward_prune,
    fit_intervals,
    subset_intervals,
)

# a is nearly collinear with b and c, which the data say are absent (values near zero)
A = 100.0 * np.array([[1.0, 0.99, 0.99], [0.99, 1.0, 0.985], [0.99, 0.985, 1.0]])
THETA = np.array([1.0, 0.01, 0.01])


def white(A: np.ndarray) -> SandwichParts:
    # white residuals of unit variance: B = A, e^T e = n - p, so the covariance is A^-1
    n = 1000
    return SandwichParts(A, A.copy(), float(n - A.shape[0]), n, 2)


def test_a_coefficient_collinear_with_absent_terms_is_kept_once_they_are_held():
    # all three free: a's standard error is 0.895 (interval 3.5 wide for a value of 1), so a
    # one-shot verdict holds a with b and c; with b and c held a's is 1 / sqrt(100) = 0.1
    se, _ = subset_intervals(THETA, [0, 1, 2], white(A))
    assert se[0] == pytest.approx(0.8947, abs=1e-3)
    se_a, q = subset_intervals(THETA, [0], white(A))
    assert se_a[0] == pytest.approx(0.1, rel=1e-9) and q[0] == pytest.approx(1.959964, rel=1e-5)
    assert backward_prune(THETA, ("a", "b", "c"), fit_intervals(THETA, white(A))) == ("b", "c")


def test_nothing_is_held_when_every_interval_is_informative():
    theta = np.array([1.0, 0.8, -0.9])
    assert backward_prune(theta, ("a", "b", "c"), fit_intervals(theta, white(np.diag([400.0] * 3)))) == ()


def test_the_least_determined_goes_first():
    # independent coefficients: each one's verdict is its own, in order of |value| / interval
    theta = np.array([0.05, 0.01, 1.0])
    assert backward_prune(theta, ("a", "b", "c"), fit_intervals(theta, white(np.diag([100.0] * 3)))) == (
        "b",
        "a",
    )


def test_the_folds_of_a_subset_are_the_refits_without_each_record():
    # a linear problem: theta_-k of the coefficients kept (the others held at their value) is
    # the least-squares fit of the kept columns to the rows of the other records
    rng = np.random.default_rng(3)
    J = rng.normal(size=(60, 4))
    y = J @ np.array([1.0, -2.0, 0.5, 0.3]) + 0.1 * rng.normal(size=60)
    rows = [np.arange(0, 20), np.arange(20, 40), np.arange(40, 60)]
    keep = [0, 2, 3]
    held = 0.7  # coefficient 1 held here
    y_held = y - held * J[:, 1]
    theta = np.zeros(4)
    theta[1] = held
    theta[keep] = np.linalg.lstsq(J[:, keep], y_held, rcond=None)[0]
    r = J @ theta - y
    folds = FoldParts.of(J, r, rows).folds(theta, keep)
    for k, fold in enumerate(folds):
        other = np.concatenate([rows[i] for i in range(3) if i != k])
        direct = np.linalg.lstsq(J[np.ix_(other, keep)], y_held[other], rcond=None)[0]
        np.testing.assert_allclose(fold, direct, rtol=1e-10, atol=1e-12)
    # the jackknife's standard errors of that subset come from those folds
    F = np.array(folds)
    jk = JackknifeParts(FoldParts.of(J, r, rows), 4.3)
    expect = np.sqrt((3 - 1) / 3 * np.sum((F - F.mean(axis=0)) ** 2, axis=0))
    np.testing.assert_allclose(jk.stderr(theta, keep), expect, rtol=1e-10)
