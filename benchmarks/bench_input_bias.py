"""The bias a low logging rate leaves in a noise-free output-error fit, by input reconstruction.

Run: python benchmarks/bench_input_bias.py [--session rich-training] [--rate 10] [--preset medium]

The training runs of the session are simulated (the truth) and logged noise-free at ``--rate``
Hz; the output-error refinement then fits them with the weights of the ``--preset`` noise
levels, once per input reconstruction between samples (:mod:`auvtui.sim.inputs`: ``linear``,
the former default, and ``servo``), with the former channels (psi r v p phi theta q w) and with
the default ones (depth z added: the presets give its noise). With noise-free data an unbiased method returns the
truth; the error is printed in units of the Cramer-Rao standard deviation of the same fit
(its own Jacobian at the true coefficients, the window start states estimated along, the
preset's noise), for every coefficient whose true force share is >= 1 %. The issue's
target: every |error| / sd <= 0.3.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from auvtui.data.record import Record
from auvtui.ident.identify import identify
from auvtui.ident.refine import RefineOptions, free_coefficients, refine
from auvtui.ident.refine.problem import Problem
from auvtui.ident.refine.solver import refine_options
from auvtui.ident.refine.windows import channel_sigmas, make_windows
from auvtui.sessions.files import load_session, load_session_vehicle
from auvtui.sim.measurement import PRESETS, MeasurementModel, measure
from auvtui.sim.simulate import simulate_many


def bound_sd(vehicle, records, free, sigmas, options) -> np.ndarray:
    """Cramer-Rao standard deviations of ``free`` at the truth (the fit's own Jacobian)."""
    sig, _ = channel_sigmas(records, options.channels, sigmas)
    windows = make_windows(records, sig, options, sigmas, vehicle)
    block = max(1, round(options.block_s / min(r.dt for r in records)))
    theta = np.array([vehicle.coefficients[k] for k in free])
    p = Problem(vehicle, free, windows, options, None, None, (0.0, 1.0), "bound", block)
    p.scale = np.maximum(np.abs(theta), 1e-8)
    p.start_sensitivity(theta, update=False)
    J = p.jacobian(theta)
    return np.sqrt(np.diag(np.linalg.inv(J.T @ J)))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", default="rich-training")
    ap.add_argument("--rate", type=float, default=10.0)
    ap.add_argument("--preset", default="medium")
    args = ap.parse_args(argv)
    session = load_session(args.session)
    vehicle = load_session_vehicle(session)
    truth = simulate_many([(vehicle, m, session.speed) for m in session.training], dt=session.dt)
    model = MeasurementModel(preset="none", rate_hz=args.rate)
    records = [Record.from_sim(measure(r, model)) for r in truth]
    ident_opts = session.identification.replace(refine="none")
    ee = identify(records, vehicle, ident_opts)
    full = identify([Record.from_sim(r) for r in truth], vehicle, ident_opts)
    shares = {k: c.share_pct for k, c in full.coefficients.items()}
    free = free_coefficients(ee, records)
    start = {k: ee.coefficients[k].identified for k in free}
    sigmas = {c: s for c, s in PRESETS[args.preset].items() if s > 0}
    shown = [k for k in free if shares.get(k, 0.0) >= 1.0 and vehicle.coefficients[k] != 0.0]
    print(
        f"{args.session}, noise-free at {args.rate:g} Hz, weights of '{args.preset}'; "
        f"{len(free)} coefficients refined, {len(shown)} with share >= 1 %"
    )
    table = {}
    base = refine_options(ident_opts, records, sigmas, RefineOptions())
    for recon, channels in (
        ("linear", RefineOptions().channels),
        ("servo", RefineOptions().channels),
        ("linear", base.channels),
        ("servo", base.channels),
    ):
        options = dataclasses.replace(base, reconstruction=recon, prune=False, channels=channels)
        t = time.perf_counter()
        res = refine(records, vehicle, start, free, sigmas, options)
        sd = dict(zip(free, bound_sd(vehicle, records, free, sigmas, options)))
        z = {k: (res.values[k] - vehicle.coefficients[k]) / sd[k] for k in shown}
        label = f"{recon}, {len(channels)} ch"
        table[label] = z
        worst = max(shown, key=lambda k: abs(z[k]))
        print(
            f"  inputs {recon}: channels {', '.join(options.channels)}; worst |error| / sd "
            f"{abs(z[worst]):.2f} ({worst}), RMS {np.sqrt(np.mean([v * v for v in z.values()])):.2f}, "
            f"cost {res.cost:.3g}, {time.perf_counter() - t:.1f} s",
            flush=True,
        )
    print("\n| coefficient | share % | " + " | ".join(f"error / sd, {k}" for k in table) + " |")
    print("| --- | --- | " + " | ".join("---" for _ in table) + " |")
    first = next(iter(table))
    for k in sorted(shown, key=lambda k: -abs(table[first][k])):
        print(f"| {k} | {shares[k]:.3g} | " + " | ".join(f"{table[c][k]:+.2f}" for c in table) + " |")


if __name__ == "__main__":
    main()
