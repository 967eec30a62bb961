"""Benchmark of the exact linear epsilon-SVR solver (auvtui.ident.svr) against libsvm.

Run: python benchmarks/bench_svr.py [--quick]

Prints, in one run:

1. libsvm (scikit-learn ``SVR(kernel="linear", tol=1e-8, max_iter=-1)``) and
   ``fit_linear_svr`` on the same standardized random data (d = 7, linear
   truth plus noise, C = 1, epsilon = 0.1) at n = 1,000, 3,000 and 10,000:
   times, speed-up, the largest relative coefficient difference (scaled by
   ||coef||), the intercept difference and the relative objective difference
   (negative: ours is lower).  ``--quick`` skips the slow n = 10,000 libsvm fit.
2. ``fit_linear_svr`` alone at n = 1,000 / 10,000 / 100,000 / 1,000,000 with
   the growth exponent log(t2/t1) / log(n2/n1) between successive sizes.
3. ``numpy.linalg.lstsq`` at n = 100,000 for reference.

and checks the team's targets: n = 100,000, d = 7 in at most 1 s; at least
100x faster than libsvm at n = 3,000 with coefficients equal within 1e-4.

Times are the best of several runs (libsvm: one run at n >= 3,000), wall
clock, on whatever the machine is doing at the time.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from auvtui.ident.svr import fit_linear_svr, svr_objective

D, C, EPS = 7, 1.0, 0.1


def make_data(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, D))
    X = (X - X.mean(axis=0)) / X.std(axis=0)
    y = X @ rng.standard_normal(D) + 0.3 + 0.5 * rng.standard_normal(n)
    return X, y


def best_time(fn, repeat: int):
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def fmt_t(seconds: float) -> str:
    if seconds < 1e-3:
        return f"{seconds * 1e6:8.1f} us"
    if seconds < 1.0:
        return f"{seconds * 1e3:8.2f} ms"
    return f"{seconds:8.3f} s "


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the slowest libsvm case (n = 10,000)")
    args = ap.parse_args()

    import scipy
    from sklearn import __version__ as skl_version
    from sklearn.svm import SVR

    print(
        f"numpy {np.__version__}, scipy {scipy.__version__}, scikit-learn {skl_version}, "
        f"{os.cpu_count()} CPU(s); d = {D}, C = {C}, epsilon = {EPS}"
    )
    ok = True

    # ---- 1. against libsvm
    print("\n1. libsvm SVR(kernel='linear', tol=1e-8) vs fit_linear_svr (same data)")
    hdr = (
        f"{'n':>9} | {'libsvm':>11} | {'ours':>11} | {'speed-up':>9} | {'max |dcoef|/|coef|':>18} | "
        f"{'|db|':>8} | {'(obj - obj_libsvm)/obj':>22} | {'iters':>5} | {'KKT viol':>8}"
    )
    print(hdr)
    print("-" * len(hdr))
    sizes = [1_000, 3_000] if args.quick else [1_000, 3_000, 10_000]
    for n in sizes:
        X, y = make_data(n)

        def run_libsvm():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return SVR(kernel="linear", C=C, epsilon=EPS, tol=1e-8, max_iter=-1).fit(X, y)

        t_lib, model = best_time(run_libsvm, 2 if n <= 1_000 else 1)
        t_ours, res = best_time(lambda: fit_linear_svr(X, y, C=C, epsilon=EPS), 20 if n <= 10_000 else 5)
        coef_lib = model.coef_.ravel()
        b_lib = float(model.intercept_[0])
        obj_lib = svr_objective(X, y, coef_lib, b_lib, C, EPS)
        dcoef = float(np.max(np.abs(res.coef - coef_lib)) / np.linalg.norm(coef_lib))
        dobj = (res.objective - obj_lib) / obj_lib
        ratio = t_lib / t_ours
        print(
            f"{n:>9,} | {fmt_t(t_lib)} | {fmt_t(t_ours)} | {ratio:8.0f}x | {dcoef:18.2e} | "
            f"{abs(res.intercept - b_lib):8.1e} | {dobj:+22.2e} | {res.iterations:5d} | "
            f"{res.kkt_violation:8.1e}"
        )
        if n == 3_000:
            target = ratio >= 100 and dcoef <= 1e-4 and res.converged and dobj <= 1e-6
            ok &= target
            print(
                f"{'':>9}   target at n = 3,000: >= 100x and coefficients within 1e-4 -> "
                f"{'PASS' if target else 'FAIL'}"
            )

    # ---- 2. scaling of ours
    print("\n2. fit_linear_svr alone (d = 7)")
    hdr = (
        f"{'n':>11} | {'time':>11} | {'growth exponent':>15} | {'iters':>5} | {'n_support':>9} | "
        f"{'converged':>9} | {'KKT viol':>8}"
    )
    print(hdr)
    print("-" * len(hdr))
    prev = None
    t_100k = None
    for n in (1_000, 10_000, 100_000, 1_000_000):
        X, y = make_data(n, seed=1)
        repeat = 10 if n <= 10_000 else (3 if n <= 100_000 else 2)
        t, res = best_time(lambda: fit_linear_svr(X, y, C=C, epsilon=EPS), repeat)
        growth = "" if prev is None else f"{math.log(t / prev[1]) / math.log(n / prev[0]):15.2f}"
        print(
            f"{n:>11,} | {fmt_t(t)} | {growth:>15} | {res.iterations:5d} | {res.n_support:9d} | "
            f"{str(res.converged):>9} | {res.kkt_violation:8.1e}"
        )
        ok &= res.converged
        prev = (n, t)
        if n == 100_000:
            t_100k = t
            X100, y100 = X, y
    target = t_100k <= 1.0
    ok &= target
    print(f"{'':>11}   target: n = 100,000 in at most 1 s -> {'PASS' if target else 'FAIL'} ({t_100k:.3f} s)")

    # ---- 3. reference: least squares
    print("\n3. reference: numpy.linalg.lstsq on [X, 1] at n = 100,000")
    A = np.column_stack([X100, np.ones(X100.shape[0])])
    t_ls, _ = best_time(lambda: np.linalg.lstsq(A, y100, rcond=None), 5)
    print(f"   lstsq {fmt_t(t_ls).strip()}; fit_linear_svr is {t_100k / t_ls:.1f}x that")

    print("\nall targets met" if ok else "\nSOME TARGETS MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
