"""Tests of auvtui.ident.svr: the exact linear epsilon-SVR solver.

The reference is libsvm through scikit-learn's ``SVR(kernel="linear")`` with a
tight tolerance, on problems where libsvm converges quickly; the KKT
conditions are also checked directly (for a convex problem they prove
optimality without any reference solver).
"""

from __future__ import annotations

import threading
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvtui.errors import Cancelled, InputError
from auvtui.ident.svr import LinearSVRResult, fit_linear_svr, svr_objective

SVR = pytest.importorskip("sklearn.svm").SVR


# --------------------------------------------------------------------------- helpers


def make_problem(n, d, *, noise=0.3, seed=0, intercept=0.7):
    """Standardized X, linear truth plus Gaussian noise."""
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, d))
    X = (X - X.mean(axis=0)) / X.std(axis=0)
    w_true = rng.standard_normal(d)
    y = X @ w_true + intercept + noise * rng.standard_normal(n)
    return X, y, w_true


def libsvm(X, y, C, eps, tol=1e-10, max_iter=-1):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = SVR(kernel="linear", C=C, epsilon=eps, tol=tol, max_iter=max_iter).fit(X, y)
    coef = model.coef_.ravel().copy()
    b = float(model.intercept_[0])
    return coef, b, svr_objective(X, y, coef, b, C, eps)


def assert_kkt(X, y, res: LinearSVRResult, C, eps, *, fit_intercept=True, rtol=1e-8):
    """The KKT conditions of the primal, checked independently of the solver."""
    th, w, b = res.dual_coef, res.coef, res.intercept
    assert th.shape == (X.shape[0],) and w.shape == (X.shape[1],)
    # box
    assert np.all(np.abs(th) <= C * (1 + 1e-12))
    # stationarity in w (coef == X.T @ dual_coef up to rounding) and in b
    scale_w = C * np.abs(X).sum(axis=0).max() + np.abs(w).max()
    np.testing.assert_allclose(w, X.T @ th, rtol=0, atol=1e-10 * scale_w + 1e-300)
    if fit_intercept:
        assert abs(th.sum()) <= 1e-10 * C * len(y)
    else:
        assert b == 0.0
    # complementarity: theta_i in C * subdifferential of max(0, |r| - eps) at r_i
    r = y - X @ w - b
    tol = rtol * max(np.abs(y).max(), eps, 1.0)
    zero = th == 0
    assert np.all(np.abs(r[zero]) <= eps + tol)
    assert np.all(r[th >= C] >= eps - tol)
    assert np.all(r[th <= -C] <= -eps + tol)
    free_up = (th > 0) & (th < C)
    free_lo = (th < 0) & (th > -C)
    assert np.all(np.abs(r[free_up] - eps) <= tol)
    assert np.all(np.abs(r[free_lo] + eps) <= tol)
    assert res.n_support == np.count_nonzero(th)
    # (C times rounding of the residuals: a few ulps of the objective when C is large)
    np.testing.assert_allclose(res.objective, svr_objective(X, y, w, b, C, eps), rtol=1e-9)


# --------------------------------------------------------------------------- against libsvm

LIBSVM_CASES = [
    # n, d, C, eps, noise, seed
    (50, 1, 1.0, 0.1, 0.3, 1),
    (120, 3, 0.1, 0.1, 0.5, 2),
    (200, 8, 1.0, 0.05, 0.3, 3),  # most samples outside the tube
    (300, 5, 0.5, 0.5, 0.3, 4),  # most samples inside the tube
    (400, 2, 2.0, 0.0, 0.2, 5),  # eps = 0
    (600, 7, 1.0, 0.1, 0.5, 6),
    (600, 4, 0.01, 0.2, 1.0, 7),  # small C: strong shrinkage
    (250, 6, 5.0, 1.0, 1.0, 8),
]


@pytest.mark.parametrize("n,d,C,eps,noise,seed", LIBSVM_CASES)
def test_matches_libsvm(n, d, C, eps, noise, seed):
    X, y, _ = make_problem(n, d, noise=noise, seed=seed)
    res = fit_linear_svr(X, y, C=C, epsilon=eps)
    assert res.converged and res.kkt_violation <= 1e-10
    coef, b, obj = libsvm(X, y, C, eps)
    # never worse than libsvm, and the same optimum
    assert res.objective <= obj * (1 + 1e-6)
    assert abs(res.objective - obj) <= 1e-6 * obj
    scale = max(np.linalg.norm(coef), 1e-12)
    assert np.linalg.norm(res.coef - coef) <= 1e-4 * scale
    free = np.count_nonzero((np.abs(res.dual_coef) > 0) & (np.abs(res.dual_coef) < C))
    if free:  # a free support vector pins b down: the optimum is unique
        assert abs(res.intercept - b) <= 1e-4 * max(scale, 1.0)
    assert_kkt(X, y, res, C, eps)


@pytest.mark.parametrize("case", ["duplicates", "rank_deficient", "n_less_than_d", "ties"])
def test_degenerate_data_matches_libsvm(case):
    rng = np.random.default_rng(42)
    if case == "duplicates":
        X0 = rng.standard_normal((40, 3))
        y0 = X0 @ [1.0, -2.0, 0.5] + 0.3 * rng.standard_normal(40)
        X = np.vstack([X0, X0, X0[:10]])  # every sample repeated
        y = np.concatenate([y0, y0, y0[:10]])
        C, eps = 1.0, 0.1
    elif case == "rank_deficient":
        X0 = rng.standard_normal((150, 3))
        X = np.hstack([X0, X0[:, :1], np.zeros((150, 1)), X0[:, 1:2] - X0[:, 2:3]])
        y = X0 @ [1.0, -1.0, 0.5] + 0.3 * rng.standard_normal(150)
        C, eps = 1.0, 0.1
    elif case == "n_less_than_d":
        X = rng.standard_normal((5, 8))
        y = rng.standard_normal(5)
        C, eps = 1.0, 0.1
    else:
        X = rng.integers(-2, 3, (200, 3)).astype(float)
        y = rng.integers(-3, 4, 200).astype(float)
        C, eps = 1.0, 0.5
    res = fit_linear_svr(X, y, C=C, epsilon=eps)
    assert res.converged
    assert_kkt(X, y, res, C, eps)
    _, _, obj = libsvm(X, y, C, eps, tol=1e-12)
    assert res.objective <= obj * (1 + 1e-6) + 1e-12
    if case == "rank_deficient":
        # w lies in the row space: the duplicated column shares its weight and
        # the zero column gets none
        assert res.coef[0] == pytest.approx(res.coef[3], rel=1e-9)
        assert abs(res.coef[4]) <= 1e-12


# --------------------------------------------------------------------------- exactness


def test_dual_identity_and_kkt():
    X, y, _ = make_problem(500, 6, noise=0.5, seed=11)
    for C, eps in [(1.0, 0.1), (10.0, 0.0), (0.05, 0.3), (100.0, 1.0)]:
        res = fit_linear_svr(X, y, C=C, epsilon=eps)
        assert res.converged
        np.testing.assert_allclose(
            res.coef, X.T @ res.dual_coef, rtol=1e-10, atol=1e-12 * C * np.abs(X).sum()
        )
        assert_kkt(X, y, res, C, eps)
        assert 0 < res.n_support <= X.shape[0]


@pytest.mark.parametrize("eps", [0.0, 1e-12])
@pytest.mark.parametrize("fit_intercept", [True, False])
def test_noise_free_recovery(eps, fit_intercept):
    X, y, w_true = make_problem(400, 7, noise=0.0, seed=3, intercept=0.7 if fit_intercept else 0.0)
    res = fit_linear_svr(X, y, C=1e4, epsilon=eps, fit_intercept=fit_intercept)
    assert res.converged
    assert np.linalg.norm(res.coef - w_true) <= 1e-8 * np.linalg.norm(w_true)
    if fit_intercept:
        assert res.intercept == pytest.approx(0.7, abs=1e-8)


def test_no_intercept():
    X, y, _ = make_problem(300, 4, noise=0.4, seed=9, intercept=1.5)
    res = fit_linear_svr(X, y, C=1.0, epsilon=0.1, fit_intercept=False)
    assert res.converged and res.intercept == 0.0
    assert_kkt(X, y, res, 1.0, 0.1, fit_intercept=False)
    assert abs(res.dual_coef.sum()) > 1.0  # no balance constraint without b
    # KKT is sufficient, but check optimality directly too: no nearby point is better
    rng = np.random.default_rng(0)
    for _ in range(50):
        dw = rng.standard_normal(4) * 10.0 ** rng.uniform(-8, -1)
        assert svr_objective(X, y, res.coef + dw, 0.0, 1.0, 0.1) >= res.objective * (1 - 1e-14)
    # with an intercept the fit is better
    assert fit_linear_svr(X, y, C=1.0, epsilon=0.1).objective < res.objective


def test_all_inside_tube():
    rng = np.random.default_rng(5)
    X = rng.standard_normal((80, 3))
    y = 2.0 + 0.05 * rng.standard_normal(80)
    res = fit_linear_svr(X, y, C=1.0, epsilon=1.0)
    assert res.converged
    assert np.all(res.coef == 0.0) and res.n_support == 0 and res.objective == 0.0
    # b is anywhere in [max(y) - eps, min(y) + eps]: the midpoint is returned
    assert res.intercept == pytest.approx((y.max() + y.min()) / 2, abs=1e-12)
    _, b, _ = libsvm(X, y, 1.0, 1.0)
    assert res.intercept == pytest.approx(b, abs=1e-9)


def test_small_and_constant_inputs():
    X = np.array([[1.0, 2.0]])
    res = fit_linear_svr(X, [3.0], C=1.0, epsilon=0.0)
    assert res.converged and res.objective == pytest.approx(0.0, abs=1e-12)
    assert res.intercept == pytest.approx(3.0)
    rng = np.random.default_rng(1)
    X = rng.standard_normal((50, 2))
    res = fit_linear_svr(X, np.full(50, -4.0), C=1.0, epsilon=0.1)
    assert res.converged and res.intercept == pytest.approx(-4.0) and np.allclose(res.coef, 0)
    res = fit_linear_svr(np.zeros((30, 2)), rng.standard_normal(30), C=1.0, epsilon=0.1)
    assert res.converged and np.all(res.coef == 0.0)


def test_scale_invariance():
    """(y, eps, C) -> (s y, s eps, s C) maps the solution (w, b) to (s w, s b)."""
    X, y, _ = make_problem(300, 4, noise=0.5, seed=21)
    ref = fit_linear_svr(X, y, C=1.0, epsilon=0.1)
    s = 1e4
    big = fit_linear_svr(X, s * y, C=s, epsilon=0.1 * s)  # objective scales by s^2
    assert big.converged
    np.testing.assert_allclose(big.coef, s * ref.coef, rtol=1e-9)
    assert big.intercept == pytest.approx(s * ref.intercept, rel=1e-9)
    assert big.objective == pytest.approx(s * s * ref.objective, rel=1e-9)


@pytest.mark.parametrize("margin", [10.0, 0.5])
def test_shrinking_gives_the_same_exact_solution(monkeypatch, margin):
    """Shrinking (normally from n = 20,000) forced on a small problem; with a
    tiny margin many samples are fixed wrongly and the final polish on all
    samples must repair that."""
    import auvtui.ident.svr as svr

    X, y, _ = make_problem(3000, 6, noise=0.5, seed=13)
    full = fit_linear_svr(X, y, C=1.0, epsilon=0.1)
    monkeypatch.setattr(svr, "_SHRINK_MIN_N", 0)
    monkeypatch.setattr(svr, "_SHRINK_MARGIN", margin)
    shrunk = fit_linear_svr(X, y, C=1.0, epsilon=0.1)
    assert full.converged and shrunk.converged
    np.testing.assert_allclose(shrunk.coef, full.coef, rtol=1e-10, atol=1e-12)
    assert shrunk.intercept == pytest.approx(full.intercept, abs=1e-10)
    assert shrunk.objective == pytest.approx(full.objective, rel=1e-12)
    assert_kkt(X, y, shrunk, 1.0, 0.1)


@pytest.mark.parametrize("C,eps_rel,fit_intercept", [(10.0, 1e-6, False), (1e4, 1e-9, True)])
def test_large_C_tiny_epsilon(C, eps_rel, fit_intercept):
    """The identification regime: nearly noise-free data, a tube much narrower
    than the data, most samples inside it and |theta| << C."""
    rng = np.random.default_rng(17)
    X = rng.standard_normal((2000, 6)) * [1.0, 10.0, 0.01, 1.0, 3.0, 0.3]
    y = X @ rng.standard_normal(6) + 1e-6 * np.sin(0.37 * np.arange(2000))
    eps = eps_rel * np.sqrt(np.mean(y * y))
    res = fit_linear_svr(X, y, C=C, epsilon=eps, fit_intercept=fit_intercept)
    assert res.converged
    assert_kkt(X, y, res, C, eps, fit_intercept=fit_intercept, rtol=1e-10)


# --------------------------------------------------------------------------- API behaviour


@pytest.mark.parametrize(
    "kwargs,field",
    [
        (dict(X=np.ones(5), y=np.ones(5)), "X"),
        (dict(X=np.ones((2, 2, 2)), y=np.ones(2)), "X"),
        (dict(X=np.ones((0, 3)), y=np.ones(0)), "X"),
        (dict(X=[["a", "b"]], y=[1.0]), "X"),
        (dict(X=np.array([[1.0, np.nan]]), y=[1.0]), "X"),
        (dict(X=np.ones((3, 2)), y=np.ones(4)), "y"),
        (dict(X=np.ones((3, 2)), y=np.ones((3, 2))), "y"),
        (dict(X=np.ones((3, 2)), y=[1.0, np.inf, 2.0]), "y"),
        (dict(X=np.ones((3, 2)), y=np.ones(3), C=0.0), "C"),
        (dict(X=np.ones((3, 2)), y=np.ones(3), C=-1.0), "C"),
        (dict(X=np.ones((3, 2)), y=np.ones(3), C="1"), "C"),
        (dict(X=np.ones((3, 2)), y=np.ones(3), C=np.inf), "C"),
        (dict(X=np.ones((3, 2)), y=np.ones(3), epsilon=-0.1), "epsilon"),
        (dict(X=np.ones((3, 2)), y=np.ones(3), epsilon=np.nan), "epsilon"),
        (dict(X=np.ones((3, 2)), y=np.ones(3), tol=0.0), "tol"),
        (dict(X=np.ones((3, 2)), y=np.ones(3), max_iter=0), "max_iter"),
        (dict(X=np.ones((3, 2)), y=np.ones(3), fit_intercept="yes"), "fit_intercept"),
        (dict(X=np.ones((3, 2)), y=np.ones(3), cancel=object()), "cancel"),
    ],
)
def test_bad_input_raises_input_error(kwargs, field):
    X = kwargs.pop("X")
    y = kwargs.pop("y")
    with pytest.raises(InputError) as info:
        fit_linear_svr(X, y, **kwargs)
    assert info.value.field == field
    assert "\n" not in str(info.value) and str(info.value).startswith(field)


def test_svr_objective():
    X, y, _ = make_problem(40, 3, seed=2)
    w, b, C, eps = np.array([0.5, -1.0, 2.0]), 0.3, 2.0, 0.25
    r = y - X @ w - b
    expected = 0.5 * w @ w + C * np.sum(np.maximum(np.abs(r) - eps, 0.0))
    assert svr_objective(X, y, w, b, C, eps) == pytest.approx(expected, rel=1e-14)
    with pytest.raises(InputError):
        svr_objective(X, y, w[:2], b, C, eps)


def test_cancel_raises():
    X, y, _ = make_problem(2000, 5, seed=4)
    ev = threading.Event()
    ev.set()
    with pytest.raises(Cancelled):
        fit_linear_svr(X, y, cancel=ev)
    # cancelled in the middle of the fit, from the progress callback
    ev = threading.Event()
    calls = []

    def progress(event):
        calls.append(event.fraction)
        if len(calls) == 3:
            ev.set()

    with pytest.raises(Cancelled):
        fit_linear_svr(X, y, cancel=ev, progress=progress)
    assert len(calls) == 3


def test_progress_once_per_iteration():
    X, y, _ = make_problem(2000, 5, seed=4)
    seen = []
    res = fit_linear_svr(X, y, progress=seen.append)
    assert len(seen) == res.iterations > 0
    assert all(
        0.0 <= e.fraction < 1.0 and e.stage == "fit" and isinstance(e.message, str) and e.message
        for e in seen
    )


def test_max_iter_budget_reports_not_converged():
    X, y, _ = make_problem(2000, 5, seed=4)
    res = fit_linear_svr(X, y, max_iter=2)
    assert res.iterations <= 2 and not res.converged
    assert res.kkt_violation > 1e-10
    np.testing.assert_allclose(res.coef, X.T @ res.dual_coef, rtol=1e-12, atol=1e-12)
    assert np.all(np.abs(res.dual_coef) <= 1.0)


def test_larger_problem_is_exact_and_quick():
    X, y, _ = make_problem(50_000, 7, noise=0.5, seed=8)
    res = fit_linear_svr(X, y, C=1.0, epsilon=0.1)
    assert res.converged and res.iterations < 60
    assert_kkt(X, y, res, 1.0, 0.1)


# --------------------------------------------------------------------------- property test


@st.composite
def small_problems(draw):
    n = draw(st.integers(1, 40))
    d = draw(st.integers(1, 5))
    kind = draw(st.sampled_from(["gauss", "integer", "duplicates"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if kind == "gauss":
        X = rng.standard_normal((n, d))
        y = X @ rng.standard_normal(d) + draw(st.sampled_from([0.0, 0.1, 1.0])) * rng.standard_normal(n)
    elif kind == "integer":
        X = rng.integers(-2, 3, (n, d)).astype(float)
        y = rng.integers(-3, 4, n).astype(float)
    else:
        X0 = rng.standard_normal((max(1, n // 3), d))
        X = X0[rng.integers(0, X0.shape[0], n)]
        y = X @ rng.standard_normal(d) + 0.5 * rng.integers(-1, 2, n)
    C = draw(st.sampled_from([0.01, 0.1, 1.0, 10.0]))
    eps = draw(st.sampled_from([0.0, 0.01, 0.1, 0.5, 2.0]))
    return X, y, C, eps


@settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(small_problems())
def test_never_worse_than_libsvm(problem):
    X, y, C, eps = problem
    res = fit_linear_svr(X, y, C=C, epsilon=eps)
    assert res.converged
    # On tiny degenerate problems (ties, noise-free data with eps = 0) libsvm's
    # SMO can take minutes; its iteration cap keeps the test fast.  A capped
    # libsvm point is still a feasible primal point, so ours must not be worse.
    _, _, obj = libsvm(X, y, C, eps, tol=1e-8, max_iter=200_000)
    assert res.objective <= obj * (1 + 1e-6) + 1e-12
    assert_kkt(X, y, res, C, eps)
