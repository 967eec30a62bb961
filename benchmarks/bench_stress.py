"""Intervals when the assumptions break: coverage of the 95 % intervals, or a warning naming
the failed adequacy test, in every run of the stress cases.

Run: python benchmarks/bench_stress.py [--seeds 3] [--case NAME ...] [--latency dr,ds,db]

``--latency`` estimates those channels' latencies along (``identification.latency``) in every
run, and prints each estimate.

rich-training at ``medium``, logged at 10 Hz (the noise issue's setting), seeds 0..N-1 (each
run's noise from its own ``numpy.random.SeedSequence`` child). Cases:

* ``none``: no stress (the control: the tests should pass, the intervals be Cramer-Rao);
* ``drift``: a random walk of 0.2 sigma_c / sqrt(s) on every channel the preset makes noisy;
* ``latency-20`` / ``latency-100``: the motion sensors (u, v, w, p, q, r, phi, theta, psi)
  logged 20 / 100 ms late against the fins (a delay common to every channel would be no error);
* ``n0``: the vehicle has an unmodelled constant yaw moment N_0 = 1e-4 (prime) that the prior
  and the identified model lack (the runs exported as logs, identified with npsauv2 as the prior);
* ``gm``: the prior's metacentric height 10 % above the vehicle's (logs, as ``n0``).

Printed per case and seed: coverage of the truth by the intervals of the coefficients flagged
identifiable, the adequacy tests that failed (the warning's names), where the intervals came
from, and whether the run meets "coverage >= 85 % or a warning naming the failed test".
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

from auvtui.pipeline import run_session
from auvtui.sessions.files import load_session, load_session_vehicle, load_vehicle, models_dir
from auvtui.sessions.logexport import export_files
from auvtui.sim.measurement import PRESETS, MeasurementModel

MOTION = ("u", "v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi")
CASES = ("none", "drift", "latency-20", "latency-100", "n0", "gm")
COVERAGE_OK = 85.0


def measurement(case: str) -> MeasurementModel:
    kw: dict = {"preset": "medium", "rate_hz": 10.0}
    if case == "drift":
        kw["drift"] = {c: 0.2 * s for c, s in PRESETS["medium"].items() if s > 0}
    if case.startswith("latency"):
        kw["latency_s"] = dict.fromkeys(MOTION, int(case.split("-")[1]) / 1000.0)
    return MeasurementModel(**kw)


def session_for(case: str, seed: int, tmp: Path):
    """(the session identified, the true vehicle)."""
    base = load_session("rich-training")
    s = base.replace(measurement=measurement(case), seed=seed, noise={})
    if case in ("none", "drift") or case.startswith("latency"):
        return s, load_session_vehicle(s)
    truth = s.replace(coefficient_overrides={"N_0": 1e-4}) if case == "n0" else s
    files = export_files(truth, tmp)
    for name, text in files.items():
        path = tmp / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    logs = load_session(tmp / "session.yaml").replace(coefficient_overrides={})
    if case == "gm":
        doc = yaml.safe_load((models_dir() / "npsauv2.yaml").read_text())
        doc["geometry"]["h"] = 1.1 * doc["geometry"]["h"]
        doc["name"] = "npsauv2-gm10"
        (tmp / "npsauv2-gm10.yaml").write_text(yaml.safe_dump(doc))
        logs = logs.replace(vehicle=str(tmp / "npsauv2-gm10.yaml"))
    return logs, load_session_vehicle(truth)


def run_case(case: str, seeds: int, latency: tuple[str, ...] = ()) -> list[dict]:
    rows = []
    for seed in range(seeds):
        with tempfile.TemporaryDirectory() as tmp:
            s, truth = session_for(case, seed, Path(tmp))
            if latency:
                s = s.replace(identification=s.identification.replace(latency=latency))
            t0 = time.perf_counter()
            res = run_session(s)
            seconds = time.perf_counter() - t0
        coefs = res.identification.coefficients.values()
        flagged = [c for c in coefs if c.identifiable and c.ci95 is not None]
        covered = [c.ci95[0] <= truth.coefficients[c.name] <= c.ci95[1] for c in flagged]
        ad = res.adequacy
        failed = list(ad.failed) if ad is not None else []
        named = bool(failed) and any(ad.reason in w for w in res.identification.warnings)
        cov = 100.0 * sum(covered) / len(covered) if covered else float("nan")
        errs = [
            100 * abs(c.identified - truth.coefficients[c.name]) / abs(truth.coefficients[c.name])
            for c in coefs
            if c.identified is not None and truth.coefficients.get(c.name)
        ]
        rows.append(
            {
                "seed": seed,
                "coverage": cov,
                "flagged": len(flagged),
                "failed": failed,
                "named": named,
                "intervals": ad.intervals if ad is not None else "-",
                "verdict": ad.verdict if ad is not None else "-",
                "ok": (cov >= COVERAGE_OK) or named,
                "median_error": statistics.median(errs) if errs else float("nan"),
                "seconds": seconds,
                "chosen": res.candidates.chosen if res.candidates else "-",
                "latency": _latency_text(res),
            }
        )
    return rows


def _latency_text(res) -> str:
    ref = res.identification.refinement
    lat = getattr(ref, "latency", None) if ref is not None else None
    if lat is None:
        return ""
    return "; latency " + ", ".join(
        f"{c} {1000 * v:+.1f} +- {1000 * 1.96 * lat.stderr[c]:.1f} ms" for c, v in lat.values.items()
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--case", nargs="*", default=list(CASES))
    ap.add_argument("--latency", default="", help="channels whose latency is estimated, e.g. dr,ds,db")
    args = ap.parse_args(argv)
    latency = tuple(c for c in args.latency.split(",") if c)
    load_vehicle("npsauv2")
    bad = 0
    print(
        f"rich-training, medium, 10 Hz, seeds 0..{args.seeds - 1}; ok = coverage >= {COVERAGE_OK:g} % or a warning naming the failed test"
    )
    for case in args.case:
        rows = run_case(case, args.seeds, latency)
        covs = [r["coverage"] for r in rows]
        print(
            f"\n== {case}: coverage median {statistics.median(covs):.1f} %, runs ok {sum(r['ok'] for r in rows)}/{len(rows)}"
        )
        for r in rows:
            print(
                f"  seed {r['seed']}: coverage {r['coverage']:5.1f} % of {r['flagged']:2d} flagged, "
                f"median error {r['median_error']:.3g} %, verdict {r['verdict']}, failed tests "
                f"{', '.join(r['failed']) or 'none'} ({'named in a warning' if r['named'] else 'no warning'}); "
                f"intervals {r['intervals']}; chosen {r['chosen']}; {r['seconds']:.0f} s{r['latency']}"
                + ("" if r["ok"] else "  <-- neither")
            )
            bad += not r["ok"]
    print(f"\n{bad} run(s) with coverage below {COVERAGE_OK:g} % and no warning")
    return 0


if __name__ == "__main__":
    sys.exit(main())
