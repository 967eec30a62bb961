"""Output-error refinement and its intervals against the noise issue's "done when" figures.

Run: python benchmarks/bench_refine.py [--seeds 5] [--case NAME ...] [--monte-carlo N]

Cases (the bundled sessions with a measurement preset; identification defaults otherwise):

* ``rich-50``: rich-training at ``medium``, logged at the simulation rate (50 Hz), refine: output-error;
* ``rich-10``: the same logged at 10 Hz;
* ``paper-low``: the paper's case (one 20/20 zigzag) at ``low`` with the shipped defaults (refine: auto);
* ``paper-low-ee``: the paper's case at ``low`` without refinement (equation error only);
* ``rich-50-eiv``: rich-50 with noise on u and the deflections too (5 x the typical levels of
  :data:`auvtui.sim.measurement.TYPICAL`, errors in variables).

Per case, over the seeds: the median over seeds of the median / max error over the
coefficients whose *true* force share is >= 1 % (shares from the noise-free identification),
the RMS of their error in units of their own standard error (over every such coefficient and seed),
sign flips among coefficients flagged identifiable, the worst validation fit of psi and r,
the coverage of the 95 % intervals over every (coefficient, seed) pair flagged identifiable,
flagged coefficients with error > 50 %, flagged zero-reference terms, the refinement's wall
time and CPU time (both cores counted; with the Monte Carlo seeds when asked), the process CPU
time of the whole run, the 1-minute load average when the run started (the machine is shared:
wall times above CPU / 2 mean other work had the cores), and with --monte-carlo the ratio of
the Monte Carlo spread to the analytic standard error.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import auvtui.ident.refine
from auvtui.pipeline import run_session
from auvtui.sessions.files import load_session
from auvtui.sim.measurement import TYPICAL, MeasurementModel

CASES = {
    "rich-50": ("rich-training", "medium", None, "output-error"),
    "rich-10": ("rich-training", "medium", 10.0, "output-error"),
    "paper-low": ("paper-experiment", "low", None, "auto"),  # the shipped defaults
    "paper-low-ee": ("paper-experiment", "low", None, "none"),
    # rich-50 with noisy inputs too (u and the fin potentiometers at 5 x their typical
    # level): errors in variables, which the refinement meets by smoothing the inputs and
    # widening the intervals
    "rich-50-eiv": ("rich-training", "medium", None, "output-error"),
}
#: explicit noise per case, on top of its preset
EXTRA_NOISE = {"rich-50-eiv": {c: 5.0 * TYPICAL[c] for c in ("u", "dr", "ds", "db")}}


def session_for(case: str, seed: int):
    name, preset, rate, refine = CASES[case]
    base = load_session(name)
    # identification defaults otherwise (derivatives: auto picks the method and window for
    # the logging rate)
    ident = base.identification.replace(refine=refine)
    model = MeasurementModel(preset=preset, rate_hz=rate, noise=EXTRA_NOISE.get(case, {}))
    return base.replace(measurement=model, seed=seed, identification=ident, noise={})


def true_shares(case: str) -> dict[str, float]:
    name, *_ = CASES[case]
    base = load_session(name)
    res = run_session(
        base.replace(
            measurement=MeasurementModel(),
            noise={},
            identification=base.identification.replace(refine="none"),
        )
    )
    return {k: c.share_pct for k, c in res.identification.coefficients.items()}


_REFINE_CPU: list[float] = []


def _timed_refine(original):
    """refine_identification that records its own process CPU time (both cores counted)."""

    def wrapper(*args, **kwargs):
        c0 = time.process_time()
        try:
            return original(*args, **kwargs)
        finally:
            _REFINE_CPU.append(time.process_time() - c0)

    return wrapper


auvtui.ident.refine.refine_identification = _timed_refine(auvtui.ident.refine.refine_identification)


def fmt(x, spec=".3g"):
    return "-" if x is None else format(x, spec)


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else None


def run_case(case: str, seeds: int, monte_carlo: int) -> None:
    shares = true_shares(case)
    rows = []
    covered = total = 0
    for seed in range(seeds):
        s = session_for(case, seed)
        load = os.getloadavg()[0]
        _REFINE_CPU.clear()
        t = time.perf_counter()
        c0 = time.process_time()
        kw = {"monte_carlo": monte_carlo} if monte_carlo else {}
        res = run_session(s, **kw)
        wall = time.perf_counter() - t
        cpu = time.process_time() - c0
        coefs = res.identification.coefficients.values()
        big = [c for c in coefs if c.reference and shares.get(c.name, 0) >= 1.0 and c.identified is not None]
        errs = [c.error_pct for c in big]
        zs = [(c.identified - c.reference) / c.stderr for c in big if c.stderr]
        flagged = [c for c in coefs if c.identifiable]
        flips = [c.name for c in flagged if c.reference and c.identified * c.reference < 0]
        bad = [c.name for c in flagged if c.error_pct is not None and c.error_pct > 50]
        zero = [c.name for c in flagged if c.reference == 0.0]
        for c in flagged:
            if c.ci95 is not None and c.reference is not None:
                total += 1
                covered += c.ci95[0] <= c.reference <= c.ci95[1]
        fits = [
            min(v.fit_pct.get("psi", 0.0), v.fit_pct.get("r", 0.0)) if v.fit_pct else None
            for v in res.validation
        ]
        diverged = [v.maneuver for v in res.validation if v.error]
        worst = max(big, key=lambda c: c.error_pct, default=None)
        fl_err = [c.error_pct for c in flagged if c.error_pct is not None]
        ref = res.identification.refinement
        mc = ref.monte_carlo if ref is not None and ref.monte_carlo else None
        rows.append(
            {
                "median": statistics.median(errs) if errs else None,
                "z": zs,
                "max": max(errs) if errs else None,
                "worst": worst.name if worst else "-",
                "flips": flips,
                "bad": bad,
                "zero": zero,
                "fit": min([f for f in fits if f is not None], default=None),
                "diverged": diverged,
                "refine_s": res.timings.get("refine"),
                "refine_cpu": sum(_REFINE_CPU) if _REFINE_CPU else None,
                "load": load,
                "wall": wall,
                "cpu": cpu,
                "mc": mc["median_ratio"] if mc else None,
                "flagged": len(flagged),
                "ncost": ref.normalized_cost if ref is not None else None,
                "flagged_max": max(fl_err) if fl_err else None,
            }
        )
        r = rows[-1]
        print(
            f"  {case} seed {seed}: median {fmt(r['median'])} % max {fmt(r['max'])} % ({r['worst']}), "
            f"flagged {r['flagged']} (worst {fmt(r['flagged_max'])} %), "
            f"sign flips {r['flips'] or 'none'}, "
            f">50 % flagged {r['bad'] or 'none'}, zero-ref flagged {r['zero'] or 'none'}, "
            f"RMS(err/sd) {fmt(rms(zs))}, min fit psi/r {fmt(r['fit'], '.3f')} %"
            f"{' diverged: ' + ', '.join(diverged) if diverged else ''}, "
            f"refine {fmt(r['refine_s'], '.2f')} s wall / {fmt(r['refine_cpu'], '.2f')} s CPU, "
            f"run {wall:.2f} s wall / {cpu:.2f} s CPU (load {load:.1f}), cost/(N/2) {fmt(r['ncost'], '.3f')}"
            + (f", MC/analytic {fmt(r['mc'])}" if r["mc"] is not None else ""),
            flush=True,
        )

    def med(k):
        values = [r[k] for r in rows if r[k] is not None]
        return statistics.median(values) if values else None

    print(
        f"== {case} ({seeds} seeds): median of medians {fmt(med('median'))} %, median of max "
        f"{fmt(med('max'))} %, RMS(err/sd) {fmt(rms([z for r in rows for z in r['z']]))} (share >= 1 %), worst flagged {fmt(max([r['flagged_max'] or 0 for r in rows]))} %, "
        f"sign flips in {sum(bool(r['flips']) for r in rows)} seeds, "
        f"coverage {covered}/{total} = {fmt(100 * covered / total if total else None, '.1f')} %, "
        f">50 % flagged in {sum(bool(r['bad']) for r in rows)} seeds, zero-ref flagged in "
        f"{sum(bool(r['zero']) for r in rows)} seeds, worst fit "
        f"{fmt(min([r['fit'] for r in rows if r['fit']], default=None), '.3f')} %, "
        f"diverged in {sum(bool(r['diverged']) for r in rows)} seeds, median refine "
        f"{fmt(med('refine_s'), '.2f')} s wall / {fmt(med('refine_cpu'), '.2f')} s CPU, median run {fmt(med('wall'), '.2f')} s wall / "
        f"{fmt(med('cpu'), '.2f')} s CPU",
        flush=True,
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--case", action="append", choices=sorted(CASES))
    ap.add_argument("--monte-carlo", type=int, default=0)
    args = ap.parse_args()
    for case in args.case or list(CASES):
        run_case(case, args.seeds, args.monte_carlo)


if __name__ == "__main__":
    main()
