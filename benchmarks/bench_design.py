"""Maneuver design: predicted against realized 95 % interval widths, and the designed
maneuvers against standard ones of the same duration.

Start: two 15/15 zigzags (starboard, port, 100 s each) on rich-training's vehicle
(npsauv2, 6 kn) at `medium` noise logged at 10 Hz, refined by output error. The
designer (D-optimal, candidates of 100 s, default limits) is run on the first seed's
data; then, for each of the independent seeds (numpy SeedSequence), the session is run
as it is, with a third 15/15 zigzag, with the top suggestion, with the greedy sequence
of 200 s and with two standard maneuvers of 200 s (a zigzag and a vertical zigzag). The
figure of merit is the median over the coefficients with force share >= 1 % (in the
start's identification) of their 95 % interval width, the refit's Cramer-Rao interval (the
bound the design predicts); realized = the median over seeds of each coefficient's width.
The widths as reported (a jackknife over the training records where the adequacy tests
fail) and the spread of the estimates over the seeds are printed beside it.

Prints: the shrink of that median by each addition and their ratio (top suggestion
against third zigzag: the target is >= 2), predicted against realized widths (median
|predicted / realized - 1| over the coefficients: target <= 25 %), the suggestions
flown with the true vehicle against the limits, and the scoring time.

    .venv/bin/python benchmarks/bench_design.py            # 5 seeds
    .venv/bin/python benchmarks/bench_design.py --seeds 2  # quicker
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from auvtui.evaluate.design import DesignLimits, fly_candidates, information_matrix
from auvtui.ident.uncertainty import Z95
from auvtui.model.maneuvers import VerticalZigzag, Zigzag
from auvtui.pipeline import run_session
from auvtui.sessions.session import session_from_dict
from auvtui.suggest import design_for, session_with

BASE = {
    "version": 1,
    "name": "two-zigzags",
    "vehicle": "npsauv2",
    "speed_kn": 6.0,
    "dt": 0.02,
    "measurement": {"preset": "medium", "rate_hz": 10},
    "training": [
        {
            "type": "zigzag",
            "amplitude_deg": 15.0,
            "switch_deg": 15.0,
            "first": "starboard",
            "duration_s": 100.0,
        },
        {"type": "zigzag", "amplitude_deg": 15.0, "switch_deg": 15.0, "first": "port", "duration_s": 100.0},
    ],
    "validation": [],
    "identification": {"refine": "output-error"},
}
THIRD = Zigzag(amplitude_deg=15.0, switch_deg=15.0, first="starboard", duration_s=100.0)
STANDARD = [THIRD, VerticalZigzag(amplitude_deg=15.0, switch_deg=15.0, first="dive", duration_s=100.0)]


def widths(res, names, kind="cramer-rao"):
    """95 % widths of ``names`` in the refit: its Cramer-Rao interval (the white-residual bound
    the design predicts), or as reported (Cramer-Rao, or a jackknife over the training records
    when the adequacy tests fail)."""
    ref = res.identification.refinement
    out = {}
    for k in names:
        if kind == "cramer-rao":
            se = ref.stderr_white.get(k, math.nan) if ref is not None else math.nan
            out[k] = 2 * Z95 * se
        else:
            c = res.identification.coefficients[k]
            lo_hi = c.ci95 if c.uncertainty == "output-error" else None
            out[k] = (lo_hi[1] - lo_hi[0]) if lo_hi else math.nan
    return out


def estimates(res, names):
    ref = res.identification.refinement
    return {k: (ref.values.get(k, math.nan) if ref is not None else math.nan) for k in names}


def predicted_widths(basis, vehicle, maneuvers, limits):
    flights = fly_candidates(vehicle, maneuvers, basis.speed, basis.sim_dt, basis.rate_hz, limits)
    M = basis.information.copy()
    for mat in information_matrix(
        [f.record for f in flights], vehicle, basis.names, basis.sigmas, basis.options
    ):
        M = M + mat
    se = basis.predicted(M)
    return {k: 2 * Z95 * se[k] for k in basis.names}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args()
    seeds = [int(s.generate_state(1)[0] % 2**31) for s in np.random.SeedSequence(20261219).spawn(args.seeds)]
    base = session_from_dict(BASE)
    limits = DesignLimits(duration_s=100.0)

    t0 = time.perf_counter()
    res0 = run_session(base.replace(seed=seeds[0]))
    t_run = time.perf_counter() - t0
    load = os.getloadavg()[0]
    c0 = time.process_time()
    design = design_for(res0, limits)
    cpu = time.process_time() - c0
    seq = design_for(res0, limits, budget_s=200.0).sequence
    top = design.ranked[0]
    basis = design.basis
    judged = basis.judged
    print(
        f"start run {t_run:.1f} s; design: {design.candidates} candidates, {len(design.ranked)} within limits, "
        f"scored in {design.seconds:.1f} s wall, {cpu:.1f} s CPU (load average {load:.1f} on "
        f"{os.cpu_count()} cores)"
    )
    print(f"top suggestion: {top.maneuver.label()}")
    print("greedy 200 s:   " + " + ".join(s.maneuver.label() for s in seq))
    print(f"judged coefficients (share >= 1 %): {len(judged)}")

    cases = {
        "start": [],
        "third zigzag": [THIRD],
        "top suggestion": [top.maneuver],
        "greedy 200 s": [s.maneuver for s in seq],
        "standard 200 s": STANDARD,
    }
    realized: dict[str, list[dict[str, float]]] = {k: [] for k in cases}
    reported: dict[str, list[dict[str, float]]] = {k: [] for k in cases}
    values: dict[str, list[dict[str, float]]] = {k: [] for k in cases}
    for seed in seeds:
        for name, extra in cases.items():
            res = run_session(session_with(base.replace(seed=seed), extra))
            realized[name].append(widths(res, judged))
            reported[name].append(widths(res, judged, "reported"))
            values[name].append(estimates(res, judged))
    med = {
        name: {k: float(np.nanmedian([w[k] for w in ws])) for k in judged} for name, ws in realized.items()
    }
    per_seed_median = {
        name: [float(np.nanmedian(list(w.values()))) for w in ws] for name, ws in realized.items()
    }
    m_start = float(np.median(per_seed_median["start"]))
    print()
    print(f"{'case':<16} {'median width (x1e5)':>20} {'shrink':>8}   per seed")
    shrink = {}
    for name in cases:
        m = float(np.median(per_seed_median[name]))
        shrink[name] = 1 - m / m_start
        seeds_txt = " ".join(f"{x * 1e5:.4g}" for x in per_seed_median[name])
        print(f"{name:<16} {m * 1e5:20.4g} {100 * shrink[name]:7.1f} %   {seeds_txt}")
    print("(the refit's Cramer-Rao 95 % widths; as reported, with jackknife intervals where the")
    print(" adequacy tests failed, and the spread of the estimates over the seeds:)")
    for name in cases:
        rep = [
            float(np.median(f)) for w in reported[name] if (f := [x for x in w.values() if np.isfinite(x)])
        ]
        spread = {k: 2 * Z95 * float(np.nanstd([v[k] for v in values[name]], ddof=1)) for k in judged}
        print(
            f"  {name:<16} reported {float(np.nanmedian(rep)) * 1e5:10.4g}   "
            f"seed spread {float(np.nanmedian(list(spread.values()))) * 1e5:10.4g}"
        )
    if shrink["third zigzag"] > 0:
        ratio = shrink["top suggestion"] / shrink["third zigzag"]
        print(f"shrink ratio top suggestion / third zigzag: {ratio:.2f} (target >= 2)")
    else:
        # more data, wider median: the refit keeps coefficients the start put back at the prior,
        # and the ones correlated with them widen
        print(
            f"shrink ratio top suggestion / third zigzag: not defined, the third zigzag does not shrink "
            f"the median width ({100 * shrink['third zigzag']:.1f} %) while the top suggestion shrinks it "
            f"{100 * shrink['top suggestion']:.1f} % (target: >= 2 x the third zigzag's)"
        )
    seq_ratio = (
        shrink["greedy 200 s"] / shrink["standard 200 s"] if shrink["standard 200 s"] > 0 else math.inf
    )
    print(f"shrink ratio greedy 200 s / standard 200 s: {seq_ratio:.2f}")

    print()
    print(
        "predicted (at the identified model) against realized widths, median |pred / real - 1| over coefficients:"
    )
    for name, extra in cases.items():
        pred = (
            predicted_widths(basis, res0.identified_vehicle, extra, limits)
            if extra
            else {k: 2 * Z95 * basis.stderr_model_now[k] for k in basis.names}
        )
        errs = [
            abs(pred[k] / med[name][k] - 1)
            for k in judged
            if med[name][k] > 0 and math.isfinite(med[name][k])
        ]
        pm = float(np.median([pred[k] for k in judged]))
        rm = float(np.median([med[name][k] for k in judged]))
        print(
            f"  {name:<16} median error {100 * float(np.median(errs)):6.1f} %   median width pred {pm * 1e5:.4g} real {rm * 1e5:.4g}"
        )

    truth = res0.vehicle
    flown = fly_candidates(
        truth,
        [s.maneuver for s in design.ranked[:10]] + [s.maneuver for s in seq],
        basis.speed,
        basis.sim_dt,
        basis.rate_hz,
        limits,
    )
    bad = [(f.maneuver.label(), f.violations) for f in flown if not f.ok]
    print()
    print(f"suggestions flown with the true vehicle: {len(flown)}, outside the limits: {len(bad)} {bad}")


if __name__ == "__main__":
    main()
