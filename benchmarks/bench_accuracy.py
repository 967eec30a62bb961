"""Accuracy of identification on the three bundled experiments (issue: identification engine).

Run: python benchmarks/bench_accuracy.py [--skip-paper]

For each session it prints the coefficient errors (reference npsauv2 at 6 kn, noise-free), which
coefficients are flagged identifiable, and the validation fit % on psi and r:

* paper-experiment: the paper's case (20/20 zigzag training; 10/10 zigzag and 25 deg turning
  circle validation) with central differences and the exact fast SVR;
* rich-training: the richer training set;
* paper-procedure: the paper's own procedure (forward differences, libsvm SMO, dt 0.05 s);
  slow (libsvm), skipped with --skip-paper;
* and, for comparison, the paper's case with each derivative method and solver.
"""

from __future__ import annotations

import argparse
import time

from auvtui.pipeline import run_session
from auvtui.sessions.files import load_session


def worst(res, dofs="YZKMN", identifiable_only=True):
    rows = [
        c
        for c in res.identification.coefficients.values()
        if c.dof in dofs and c.error_pct is not None and (c.identifiable or not identifiable_only)
    ]
    c = max(rows, key=lambda c: c.error_pct, default=None)
    return (c.error_pct, c.name) if c else (None, "-")


def show(title, res, seconds):
    coefs = res.identification.coefficients.values()
    flagged = sum(c.identifiable for c in coefs)
    nonzero = [c for c in coefs if c.reference]
    nz_ok = sum(c.identifiable for c in nonzero)
    lat, lat_name = worst(res, "YKN")
    allw, all_name = worst(res)
    fits = "; ".join(
        f"{v.maneuver}: psi {v.fit_pct['psi']:.3f} %, r {v.fit_pct['r']:.3f} %"
        for v in res.validation
        if v.fit_pct
    )
    print(f"\n== {title}  ({seconds:.2f} s)")
    print(f"identifiable: {flagged} coefficients; non-zero reference identifiable: {nz_ok}/{len(nonzero)}")
    print(
        f"worst error, identifiable lateral (Y K N): {lat:.3g} % ({lat_name})"
        if lat is not None
        else "no lateral coefficient identifiable"
    )
    print(f"worst error, identifiable, all DOFs:       {allw:.3g} % ({all_name})")
    print(f"validation fit: {fits}")
    print(
        "Table-2 coefficients (error %): "
        + ", ".join(
            f"{n} {res.identification.coefficients[n].error_pct:.3g}"
            if res.identification.coefficients[n].error_pct is not None
            else f"{n} -"
            for n in ("Y_v", "Y_vv", "Y_vr", "Y_r", "Y_rr", "Y_dr")
        )
    )
    sign = [
        c.name for c in coefs if c.reference and c.identified is not None and c.identified * c.reference < 0
    ]
    print("wrong sign: " + (", ".join(sign) or "none"))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-paper", action="store_true", help="skip the slow libsvm procedure")
    args = ap.parse_args()
    names = ["paper-experiment", "rich-training"] + ([] if args.skip_paper else ["paper-procedure"])
    for name in names:
        t = time.perf_counter()
        res = run_session(load_session(name))
        show(name, res, time.perf_counter() - t)
    base = load_session("paper-experiment")
    print("\n== the paper's case by derivative method (svr-fast), worst identifiable lateral error %")
    for method in ("paper", "central", "savgol", "measured"):
        s = base.replace(identification=base.identification.replace(derivatives=method))
        res = run_session(s)
        w, n = worst(res, "YKN")
        print(f"{method:9s} {w:10.3g} % ({n})   fit psi {res.validation[0].fit_pct['psi']:.3f} %")


if __name__ == "__main__":
    main()
