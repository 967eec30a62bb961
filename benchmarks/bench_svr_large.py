"""svr-fast on long runs (1e5 to 1e6 samples per equation): converged or fallen back, and how good.

For a 20/20 zigzag of npsauv2 at 6 kn simulated for ``--duration`` s at ``--dt`` (1e6 samples at
1000 s and 1 ms), with optional white noise on v, each equation is fitted by ols and by
svr-fast (through ``auvtui.ident.solvers.fit_linear``, as identification does). Prints per equation:
samples, R^2 of both, iterations, whether svr-fast converged or used its ols fallback, seconds.

    python benchmarks/bench_svr_large.py --duration 1000 --dt 0.001           # 1e6, noise-free
    python benchmarks/bench_svr_large.py --duration 1000 --dt 0.01 --noise-v 0.01
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from auvtui.ident.identify import (
    IdentifyOptions,
    _term_names,
    prime_data,
    regressor_matrix,
    targets,
)
from auvtui.ident.solvers import fit_linear
from auvtui.model.maneuvers import Zigzag
from auvtui.sessions.files import load_vehicle
from auvtui.sim.simulate import simulate, speed_m_s


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=1000.0)
    ap.add_argument("--dt", type=float, default=0.001)
    ap.add_argument("--noise-v", type=float, default=0.0)
    ap.add_argument("--dofs", default="Y,Z,K,M,N")
    args = ap.parse_args()
    nps = load_vehicle("npsauv2")
    run = simulate(nps, Zigzag(amplitude_deg=20, duration_s=args.duration), speed_m_s(6.0), args.dt)
    if args.noise_v:
        X = run.states.copy()
        X[:, 0] += args.noise_v * np.random.default_rng(0).standard_normal(len(X))
        run = replace(run, states=X)
    data = prime_data([run], "central")
    T = targets(data, nps)
    print(
        f"{'eq':3s} {'n':>8s} {'R2 ols':>14s} {'R2 svr-fast':>14s} {'iter':>5s} {'outcome':>10s} "
        f"{'ols s':>6s} {'svr s':>6s}"
    )
    for dof in args.dofs.split(","):
        names = _term_names(IdentifyOptions(), dof)
        A = regressor_matrix(data, names)
        A = A[:, np.sqrt(np.mean(A * A, axis=0)) > 1e-9]
        y = T[dof]
        t0 = time.perf_counter()
        _, _, d_ols = fit_linear(A, y, solver="ols")
        t1 = time.perf_counter()
        _, _, d_svr = fit_linear(A, y, solver="svr-fast")
        t2 = time.perf_counter()
        what = f"fallback:{d_svr.fallback}" if d_svr.fallback else "converged"
        print(
            f"{dof:3s} {len(y):8d} {d_ols.r2:14.10f} {d_svr.r2:14.10f} {d_svr.iterations:5d} "
            f"{what:>10s} {t1 - t0:6.2f} {t2 - t1:6.2f}"
        )


if __name__ == "__main__":
    main()
