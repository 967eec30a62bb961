"""Latency as an output-error parameter: the fins' latency estimated when the motion sensors
are logged late, and what it does to the intervals.

Run: python benchmarks/bench_latency.py [--seeds 3] [--late 20,100] [--channels dr,ds,db]

rich-training at ``medium``, logged at 10 Hz, the motion sensors (u, v, w, p, q, r, phi,
theta, psi) logged ``--late`` ms late against the fins (the stress case of the issue), seeds
0..N-1. Each seed is identified twice: as before (no latency parameter) and with
``identification.latency: [--channels]``. Printed per seed: each latency estimate with its 95 %
interval and its error against the truth (-late), the coverage of the truth by the intervals
of the coefficients flagged identifiable, and the median error over the coefficients with a
true force share >= 1 %; then the medians over seeds.
"""

from __future__ import annotations

import argparse
import statistics
import time

from auvtui.pipeline import run_session
from auvtui.sessions.files import load_session, load_session_vehicle
from auvtui.sim.measurement import MeasurementModel

MOTION = ("u", "v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi")


def shares(base) -> dict[str, float]:
    res = run_session(
        base.replace(
            measurement=MeasurementModel(),
            noise={},
            identification=base.identification.replace(refine="none"),
        )
    )
    return {k: c.share_pct for k, c in res.identification.coefficients.items()}


def figures(res, truth, big) -> tuple[float, float, int]:
    coefs = res.identification.coefficients
    flagged = [c for c in coefs.values() if c.identifiable and c.ci95 is not None]
    cov = 100.0 * sum(c.ci95[0] <= truth[c.name] <= c.ci95[1] for c in flagged) / max(len(flagged), 1)
    errs = [
        100 * abs(coefs[k].identified - truth[k]) / abs(truth[k])
        for k in big
        if coefs[k].identified is not None
    ]
    return cov, statistics.median(errs), len(flagged)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--late", default="20,100", help="ms, comma separated")
    ap.add_argument("--channels", default="dr,ds,db")
    args = ap.parse_args(argv)
    base = load_session("rich-training")
    truth = load_session_vehicle(base).coefficients
    sh = shares(base)
    big = [k for k, s in sh.items() if s >= 1.0 and truth.get(k)]
    chans = args.channels.split(",")
    print(f"rich-training, medium, 10 Hz, seeds 0..{args.seeds - 1}; latency parameters {chans}")
    for late_ms in (float(x) for x in args.late.split(",")):
        model = MeasurementModel(
            preset="medium", rate_hz=10.0, latency_s=dict.fromkeys(MOTION, late_ms / 1000)
        )
        rows = []
        for seed in range(args.seeds):
            s = base.replace(measurement=model, seed=seed, noise={})
            t0 = time.perf_counter()
            plain = run_session(s)
            t1 = time.perf_counter()
            with_lat = run_session(s.replace(identification=s.identification.replace(latency=tuple(chans))))
            t2 = time.perf_counter()
            ref = with_lat.identification.refinement
            lat = ref.latency
            c0, e0, n0 = figures(plain, truth, big)
            c1, e1, n1 = figures(with_lat, truth, big)
            errs = {c: 1000 * (lat.values[c] + late_ms / 1000) for c in chans}
            inside = {c: lat.ci95(c)[0] <= -late_ms / 1000 <= lat.ci95(c)[1] for c in chans}
            rows.append((c0, e0, c1, e1, max(abs(v) for v in errs.values())))
            print(
                f"  late {late_ms:g} ms seed {seed}: "
                + ", ".join(
                    f"{c} {1000 * lat.values[c]:+.1f} ms (error {errs[c]:+.1f}, "
                    f"{'inside' if inside[c] else 'outside'} +-{1000 * 1.96 * lat.stderr[c]:.1f})"
                    for c in chans
                )
                + f"; without latency: coverage {c0:.1f} % of {n0}, median error {e0:.3f} % ({t1 - t0:.0f} s)"
                + f"; with: coverage {c1:.1f} % of {n1}, median error {e1:.3f} % ({t2 - t1:.0f} s)",
                flush=True,
            )
        med = [statistics.median(r[i] for r in rows) for i in range(5)]
        print(
            f"== late {late_ms:g} ms: largest latency error median {med[4]:.2f} ms (max "
            f"{max(r[4] for r in rows):.2f}); coverage without {med[0]:.1f} % -> with {med[2]:.1f} %; "
            f"median error without {med[1]:.3f} % -> with {med[3]:.3f} %",
            flush=True,
        )


if __name__ == "__main__":
    main()
