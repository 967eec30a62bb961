"""Identification on noisy data: presets x derivative methods x solvers (x refinement).

Run: python benchmarks/bench_noise.py [--quick] [--seeds N] [--tables main,derivatives,spikes]

Every figure is a median over noise seeds (session seed s, training run k logged with seed
s + k) of the median / max error (%) over the coefficients whose *true* force share is >= 1 %
(shares from the noise-free identification of the case: the noise issue's measure, which does
not depend on what a setting flags). Also printed: the worst error among the coefficients a
setting flags identifiable ("flagged <= x"), how many seeds flip the sign of a flagged
coefficient, and how many seeds' identified models diverge in validation where the reference
does not.

Tables:

* ``main``: the noise issue's table: the cases ``rich-training`` and ``paper``
  (paper-experiment: one 20/20 zigzag) at presets none / low / medium / high, for each
  setting of :data:`SETTINGS` (derivative method x solver [x refinement]);
* ``derivatives``: central / savgol (several windows) / auto on the ``low`` preset, logged
  at 50 Hz and at 10 Hz (rich-training, svr-fast and ols);
* ``spikes``: svr-fast, ols and huber with 1 % rate spikes (10 x the signal std in p, q, r)
  and the Hampel filter off / on, at ``low``; the ratio spiked / spike-free of the median.

``--quick``: 2 seeds, rich-training only, presets low and medium, no huber.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time

import numpy as np

from auvtui.errors import InputError, SimulationError
from auvtui.pipeline import run_session
from auvtui.sessions.files import load_session

CASES = {"rich-training": "rich-training", "paper": "paper-experiment"}
PRESETS = ("none", "low", "medium", "high")

#: (label, identification settings). One line adds a setting, e.g. output-error refinement.
SETTINGS = [
    ("central + svr-fast", {"derivatives": "central", "solver": "svr-fast", "refine": "none"}),
    (
        "savgol 0.5 s/4 + svr-fast (old best)",
        {
            "derivatives": "savgol",
            "solver": "svr-fast",
            "savgol_window_s": 0.5,
            "savgol_order": 4,
            "refine": "none",
        },
    ),
    ("auto + svr-fast", {"derivatives": "auto", "solver": "svr-fast", "refine": "none"}),
    ("auto + ols, equation error only", {"derivatives": "auto", "solver": "ols", "refine": "none"}),
    ("the defaults (auto + ols + refine auto)", {}),
]
#: true force shares per case, from the noise-free identification
_SHARES: dict[str, dict[str, float]] = {}


def true_shares(case: str) -> dict[str, float]:
    if case not in _SHARES:
        s = load_session(CASES[case])
        res = run_session(
            s.replace(
                measurement=dataclasses.replace(s.measurement, preset="none"),
                identification=s.identification.replace(refine="none"),
                validation=(),
            )
        )
        _SHARES[case] = {k: c.share_pct for k, c in res.identification.coefficients.items()}
    return _SHARES[case]


def run(
    case: str, preset: str, seed: int, ident: dict, measurement: dict | None = None, validate: bool = True
):
    """(median %, max %, sign flips, diverged, despiked, worst flagged %) of one session run."""
    s = load_session(CASES[case])
    meas = {"preset": preset}
    meas.update(measurement or {})
    s = s.replace(
        seed=seed,
        measurement=dataclasses.replace(s.measurement, **meas),
        identification=s.identification.replace(**ident),
        validation=s.validation if validate else (),
    )
    try:
        res = run_session(s)
    except SimulationError:
        return None
    except InputError:  # e.g. an identified value the vehicle checks refuse as implausible
        return "failed"
    shares = true_shares(case)
    coefs = res.identification.coefficients.values()
    big = [c for c in coefs if c.reference and shares.get(c.name, 0.0) >= 1.0 and c.error_pct is not None]
    flagged = [c for c in coefs if c.identifiable and c.error_pct is not None]
    errs = [c.error_pct for c in big] or [float("nan")]
    worst = max([c.error_pct for c in flagged], default=float("nan"))
    flips = sum(c.identified * c.reference < 0 for c in flagged)
    diverged = sum(v.identified is None or v.error is not None for v in res.validation)
    despiked = sum(res.identification.despiked.values()) if res.identification.despiked else 0
    return float(np.median(errs)), float(np.max(errs)), flips, diverged, despiked, worst


def summary(rows) -> str:
    failed = sum(r == "failed" for r in rows)
    rows = [r for r in rows if r is not None and r != "failed"]
    if not rows:
        return f"failed {failed}" if failed else "reference diverged"
    med = statistics.median(r[0] for r in rows)
    mx = statistics.median(r[1] for r in rows)
    flips = sum(r[2] > 0 for r in rows)
    div = sum(r[3] > 0 for r in rows)
    text = f"{med:.3g} / {mx:.3g}"
    worst = [r[5] for r in rows if r[5] == r[5]]
    text += f", flagged <= {max(worst):.3g}" if worst else ", none flagged"
    if flips:
        text += f", flips {flips}/{len(rows)}"
    if div:
        text += f", diverges {div}/{len(rows)}"
    if failed:
        text += f", refused {failed}/{len(rows) + failed} (implausible value)"
    return text


def table(title: str, header: list[str], body: list[list[str]]) -> None:
    print(f"\n{title}\n")
    print("| " + " | ".join(header) + " |")
    print("| " + " | ".join("---" for _ in header) + " |")
    for row in body:
        print("| " + " | ".join(row) + " |")
    sys.stdout.flush()


def main_table(seeds, cases, presets) -> None:
    for case in cases:
        body = []
        for label, ident in SETTINGS:
            row = [label]
            for preset in presets:
                row.append(summary([run(case, preset, s, ident) for s in seeds]))
            print(f"  {case}: {' | '.join(row)}", file=sys.stderr, flush=True)
            body.append(row)
        table(
            f"{case}: median / max error % over coefficients with true share >= 1 % ({len(seeds)} seeds)",
            ["setting"] + list(presets),
            body,
        )


def derivative_table(seeds) -> None:
    methods = [("central", {"derivatives": "central"})]  # equation error only (refine: none)
    for w in (0.3, 0.5, 0.8, 1.2):
        methods.append(
            (f"savgol {w:g} s, cubic", {"derivatives": "savgol", "savgol_window_s": w, "savgol_order": 3})
        )
    methods.append(
        ("savgol 0.5 s, quartic", {"derivatives": "savgol", "savgol_window_s": 0.5, "savgol_order": 4})
    )
    methods.append(("auto (savgol, window from the rate)", {"derivatives": "auto"}))
    body = []
    for label, ident in methods:
        row = [label]
        for rate in (None, 10):
            for solver in ("svr-fast", "ols"):
                meas = {"rate_hz": rate}
                try:
                    rows = [
                        run(
                            "rich-training",
                            "low",
                            s,
                            dict(ident, solver=solver, refine="none"),
                            meas,
                            validate=False,
                        )
                        for s in seeds
                    ]
                    row.append(summary(rows))
                except InputError as exc:  # a window too short for 10 Hz
                    row.append("n/a" if "too short" in str(exc) else repr(exc))
        body.append(row)
    table(
        f"derivative methods, rich-training at low ({len(seeds)} seeds; despike on)",
        ["method", "50 Hz svr-fast", "50 Hz ols", "10 Hz svr-fast", "10 Hz ols"],
        body,
    )


def spike_table(seeds, solvers) -> None:
    spikes = {"outliers": {"fraction": 0.01, "size": 10.0}}
    body = []
    for solver in solvers:
        for despike in ("off", "on"):
            ident = {"derivatives": "auto", "solver": solver, "despike": despike, "refine": "none"}
            clean = [run("rich-training", "low", s, ident, validate=False) for s in seeds]
            spiked = [run("rich-training", "low", s, ident, spikes, validate=False) for s in seeds]
            ratio = statistics.median(r[0] for r in spiked) / statistics.median(r[0] for r in clean)
            replaced = statistics.median(r[4] for r in spiked)
            body.append([solver, despike, summary(clean), summary(spiked), f"{ratio:.2f}", f"{replaced:.0f}"])
    table(
        f"1 % rate spikes (10 x signal std in p, q, r), rich-training at low, auto derivatives "
        f"({len(seeds)} seeds)",
        ["solver", "Hampel", "no spikes", "1 % spikes", "ratio of medians", "samples replaced (spiked)"],
        body,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="2 seeds, rich-training, low and medium")
    ap.add_argument("--seeds", type=int, default=None, help="number of noise seeds (default 5)")
    ap.add_argument("--tables", default="main,derivatives,spikes")
    ap.add_argument("--cases", default=None, help="comma-separated: rich-training,paper")
    ap.add_argument("--presets", default=None, help="comma-separated: none,low,medium,high")
    args = ap.parse_args()
    n = args.seeds or (2 if args.quick else 5)
    seeds = [100 * k for k in range(n)]
    cases = args.cases.split(",") if args.cases else (["rich-training"] if args.quick else list(CASES))
    presets = ("low", "medium") if args.quick else PRESETS
    if args.presets:
        presets = tuple(args.presets.split(","))
    solvers = ("svr-fast", "ols") if args.quick else ("svr-fast", "ols", "huber")
    started = time.perf_counter()
    tables = args.tables.split(",")
    if "main" in tables:
        main_table(seeds, cases, presets)
    if "derivatives" in tables:
        derivative_table(seeds)
    if "spikes" in tables:
        spike_table(seeds, solvers)
    print(f"\n({time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
