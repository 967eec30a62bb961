"""The information limit: Cramer-Rao lower bound of the coefficients for a training set.

Run: python benchmarks/bench_crlb.py [--session rich-training] [--preset medium] [--rates 50,10]

For white Gaussian noise of known sigma_c on the logged channels the output-error fit
is a maximum-likelihood estimate, and no unbiased estimator can beat the bound

    cov(theta) >= (J^T W J)^-1,   J = d(simulated channels) / d(theta),  W = diag(1/sigma_c^2)

evaluated at the true coefficients, for every coefficient of the model (the zero-reference
terms are estimated too). J is taken here by forward differences of the replay
(:func:`auvtui.sim.replay.replay`) of the true model on each noise-free training record, for the
channels the refinement fits (psi, r, v, p, phi, theta, q, w) and, as a check of what an
accelerometer adds, v_dot and w_dot. The bound is optimistic for the real fit: it takes the
start states as known (the fit estimates them per 30 s window) and the noise as white.

Printed per logging rate: every non-zero coefficient's relative standard error (%) from the
bound, the median over them, and the median |error| an efficient estimator would show
(0.674 x the standard error, the median of a normal's absolute value), so a measured median
error can be compared with what the data can give.
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from auvtui.data.record import Record
from auvtui.ident.refine import CHANNELS
from auvtui.sessions.files import load_session, load_session_vehicle
from auvtui.sim.measurement import PRESETS, MeasurementModel, measure
from auvtui.sim.replay import replay
from auvtui.sim.simulate import simulate_many

HALF_NORMAL_MEDIAN = 0.6745


def jacobian_columns(vehicle, records, names, sigmas, accelerations):
    """J (rows: every sample of every weighted channel of every record; columns: names)."""
    blocks = []
    for rec in records:
        base = replay(vehicle, rec)
        cols = []
        for k in names:
            h = 1e-4 * max(abs(vehicle.coefficients[k]), 1e-4)
            moved = replay(vehicle.with_coefficients({k: vehicle.coefficients[k] + h}), rec)
            parts = [(moved[c] - base[c]) / h / sigmas[c] for c in CHANNELS]
            if accelerations:
                for i, c in ((0, "v_dot"), (1, "w_dot")):
                    parts.append((moved.accelerations[:, i] - base.accelerations[:, i]) / h / sigmas[c])
            cols.append(np.concatenate(parts))
        blocks.append(np.array(cols).T)
    return np.vstack(blocks)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", default="rich-training")
    ap.add_argument("--preset", default="medium", choices=[p for p in PRESETS if p != "none"])
    ap.add_argument("--rates", default="50,10", help="logging rates in Hz, comma separated")
    args = ap.parse_args(argv)
    session = load_session(args.session)
    vehicle = load_session_vehicle(session)
    truth = simulate_many([(vehicle, m, session.speed) for m in session.training], dt=session.dt)
    # every coefficient of the model is estimated (the zero-reference terms too: the data do
    # not say they are zero), so the bound is that of all of them; relative figures are
    # printed for the non-zero ones
    every = list(session.identification.selected_terms)
    names = [k for k in every if vehicle.coefficients[k] != 0.0]
    sigmas = PRESETS[args.preset]
    print(
        f"{args.session}, {len(truth)} training runs, preset {args.preset}: Cramer-Rao bound of "
        f"{len(every)} coefficients estimated together; relative stderr % of the {len(names)} "
        "non-zero ones"
    )
    table: dict[str, dict[str, float]] = {}
    for rate in (float(r) for r in args.rates.split(",")):
        model = MeasurementModel(preset="none", rate_hz=None if rate >= 1 / session.dt - 1e-9 else rate)
        records = [Record.from_sim(measure(r, model)) for r in truth]
        for accel in (False, True):
            J = jacobian_columns(vehicle, records, every, sigmas, accel)
            cov = np.linalg.inv(J.T @ J)
            se = dict(zip(every, np.sqrt(np.diag(cov))))
            rel = np.array([100.0 * se[k] / abs(vehicle.coefficients[k]) for k in names])
            label = f"{rate:g} Hz" + (" + v_dot, w_dot" if accel else "")
            table[label] = dict(zip(names, rel))
            med = statistics.median(rel)
            print(
                f"  {label}: median stderr {med:.3f} %, median |error| of an efficient estimator "
                f"{HALF_NORMAL_MEDIAN * med:.3f} %, largest {names[int(np.argmax(rel))]} {rel.max():.3g} %",
                flush=True,
            )
    print("\n| coefficient | " + " | ".join(table) + " |")
    print("| --- | " + " | ".join("---" for _ in table) + " |")
    for k in names:
        print(f"| {k} | " + " | ".join(f"{table[c][k]:.3g}" for c in table) + " |")


if __name__ == "__main__":
    main()
