"""The information limit of what the refinement estimates, beside the errors it makes.

Run: python benchmarks/bench_crlb.py [--session rich-training] [--preset medium] [--rates 50,10]
     [--seeds 3] [--draws 4000]

For white Gaussian noise of known sigma_c the output-error fit is a maximum-likelihood
estimate, and no unbiased estimator can beat the Cramer-Rao bound ``cov >= (J^T W J)^-1``. The
bound printed here is that of the problem the refinement solves, not of a simpler one:

* **what is estimated**: the coefficients the refinement reports with their own value (freed
  and not pruned back to the prior, read from a noisy run at each rate), every other
  coefficient at its true value (as the prior holds it);
* **the start states too**: the refinement's own residuals and Jacobian
  (:class:`auvtui.ident.refine.problem.Problem` at the true coefficients on the noise-free
  records), in which each shooting window's start states are estimated along and projected
  out, over the channels the refinement fits (its defaults) with the preset's sigma_c;
* **the median error predicted by Monte Carlo** of an efficient estimator: ``--draws`` draws
  from N(truth, bound), each draw's median relative error over the coefficients with a true
  force share >= 1 % (the issue's set), the median over the draws (and its 10-90 % band);
  0.674 x the median standard error is not the median error of a set of unequal errors.

Beside it, the measured figures over ``--seeds`` independent seeds (each run's noise from its
own ``numpy.random.SeedSequence(seed)`` child, as the pipeline draws it): each seed's median
error over the same set, their median, each coefficient's median error next to its bound,
and the RMS of (error / bound sd): about 1 for an efficient fit, above 1 for a biased or
inefficient one. The bound of the old benchmark (every model coefficient, the start states
known) is printed for comparison.
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from auvtui.data.record import Record
from auvtui.ident.refine import RefineOptions
from auvtui.ident.refine.options import block_samples
from auvtui.ident.refine.problem import Problem
from auvtui.ident.refine.solver import refine_options
from auvtui.ident.refine.windows import make_windows
from auvtui.pipeline import run_session
from auvtui.sessions.files import load_session, load_session_vehicle
from auvtui.sim.measurement import PRESETS, TYPICAL, MeasurementModel, measure
from auvtui.sim.simulate import simulate_many


def bound_problem(vehicle, records, names, sigmas, options: RefineOptions):
    """(the refinement's Problem of ``names`` at the truth on ``records``, the true values, the
    channels' sigma): what each bound below differentiates."""
    sig = {c: sigmas.get(c, TYPICAL.get(c, 0.0)) for c in options.channels}
    windows = make_windows(records, sig, options, None, vehicle)
    block = block_samples(options.block_s, min(r.dt for r in records))
    P = Problem(vehicle, names, windows, options, None, None, (0.0, 1.0), "bound", block)
    theta = np.array([vehicle.coefficients[k] for k in names])
    P.scale = np.maximum(np.abs(theta), 1e-8)
    return P, theta, sig


def bound(vehicle, records, names, sigmas, options: RefineOptions) -> dict[str, float]:
    """stderr (prime) of ``names`` from the refinement's projected Jacobian at the truth."""
    P, theta, _ = bound_problem(vehicle, records, names, sigmas, options)
    P.start_sensitivity(theta, update=False)
    J = P.jacobian(theta)
    cov = np.linalg.pinv(J.T @ J)
    return dict(zip(names, np.sqrt(np.diag(cov)).tolist())), cov


def bound_with_latency(vehicle, records, names, sigmas, options: RefineOptions, parameters):
    """(stderr of ``names``, stderr (s) of the latency ``parameters``): the bound of the fit
    with ``identification.latency: parameters``, the latencies' columns those the fit uses
    (:func:`auvtui.ident.refine.latency.latency_jacobian`, at latency 0 on these records)."""
    from auvtui.ident.refine.latency import latency_jacobian

    P, theta, sig = bound_problem(vehicle, records, names, sigmas, options)
    P.start_sensitivity(theta, update=False)
    tau = np.zeros(len(parameters))
    J = latency_jacobian(P, records, vehicle, names, theta, parameters, tau, sig, None, options)
    sd = np.sqrt(np.diag(np.linalg.pinv(J.T @ J)))
    alone = [1.0 / np.linalg.norm(J[:, len(names) + j]) for j in range(len(parameters))]
    p = len(names)
    return (
        dict(zip(names, sd[:p].tolist())),
        dict(zip(parameters, sd[p:].tolist())),
        dict(zip(parameters, alone)),
    )


def bound_known_starts(vehicle, records, names, sigmas, options: RefineOptions) -> dict[str, float]:
    """The old benchmark's bound: the start states known (no projection)."""
    P, theta, _ = bound_problem(vehicle, records, names, sigmas, options)
    J = P.jacobian(theta)  # Q is None: nothing projected
    cov = np.linalg.pinv(J.T @ J)
    return dict(zip(names, np.sqrt(np.diag(cov)).tolist()))


def predicted_median(
    truth: dict[str, float], se: dict[str, float], names, draws: int, seed: int, cov=None, order=None
):
    """(median, 10 %, 90 %) over draws of the median relative error (%) of ``names``: the
    draws independent per coefficient, or, with ``cov`` (over ``order``), from the joint
    bound (the coefficients' errors correlated as an efficient estimator's are)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    if cov is not None:
        idx = [list(order).index(k) for k in names]
        C = cov[np.ix_(idx, idx)]
        w, V = np.linalg.eigh(0.5 * (C + C.T))
        err = rng.normal(size=(draws, len(names))) @ (V * np.sqrt(np.maximum(w, 0.0))).T
        rel = np.abs(err) / np.array([abs(truth[k]) for k in names])[None, :]
        med = np.median(rel, axis=1) * 100.0
    else:
        rel = np.array([se[k] / abs(truth[k]) for k in names])
        z = rng.normal(size=(draws, len(names)))
        med = np.median(np.abs(z) * rel[None, :], axis=1) * 100.0
    return float(np.median(med)), float(np.percentile(med, 10)), float(np.percentile(med, 90))


def true_shares(session) -> dict[str, float]:
    res = run_session(
        session.replace(
            measurement=MeasurementModel(),
            noise={},
            identification=session.identification.replace(refine="none"),
        )
    )
    return {k: c.share_pct for k, c in res.identification.coefficients.items()}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", default="rich-training")
    ap.add_argument("--preset", default="medium", choices=[p for p in PRESETS if p != "none"])
    ap.add_argument("--rates", default="50,10", help="logging rates in Hz, comma separated")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--draws", type=int, default=4000)
    ap.add_argument(
        "--latency",
        default="",
        help="latency parameters estimated along (identification.latency), e.g. dr,ds,db or fins",
    )
    ap.add_argument("--bound-only", action="store_true", help="one noisy run (what is reported), no figures")
    args = ap.parse_args(argv)
    latency = tuple(c for c in args.latency.split(",") if c)
    base = load_session(args.session)
    vehicle = load_session_vehicle(base)
    truth = vehicle.coefficients
    shares = true_shares(base)
    sims = simulate_many([(vehicle, m, base.speed) for m in base.training], dt=base.dt)
    sigmas = {c: s for c, s in PRESETS[args.preset].items() if s > 0}
    print(f"{args.session}, {len(sims)} training runs, preset {args.preset}, {args.seeds} seeds")
    for rate in (float(r) for r in args.rates.split(",")):
        rate_hz = None if rate >= 1 / base.dt - 1e-9 else rate
        model = MeasurementModel(preset=args.preset, rate_hz=rate_hz)
        ident = base.identification.replace(refine="output-error", latency=latency)
        runs = []
        for seed in range(1 if args.bound_only else args.seeds):
            res = run_session(base.replace(measurement=model, seed=seed, noise={}, identification=ident))
            runs.append(res)
        ref = runs[0].identification.refinement
        assert ref is not None
        reported = [k for k in ref.free if k not in ref.pruned]
        big = [k for k in reported if truth[k] != 0.0 and shares.get(k, 0.0) >= 1.0]
        clean = [Record.from_sim(measure(r, MeasurementModel(preset="none", rate_hz=rate_hz))) for r in sims]
        # the refinement's own settings for these records (its channels: depth z too)
        options = refine_options(ident, clean, sigmas, RefineOptions())
        se, cov = bound(vehicle, clean, reported, sigmas, options)
        if latency:
            se_lat, se_tau, se_tau_alone = bound_with_latency(
                vehicle, clean, reported, sigmas, options, latency
            )
            print(
                f"\n== {rate:g} Hz: bound of the latencies estimated along the {len(reported)} coefficients "
                "and the start states (sd, ms; in brackets the latency alone, everything else known): "
                + ", ".join(f"{c} {1000 * se_tau[c]:.2f} ({1000 * se_tau_alone[c]:.2f})" for c in latency)
            )
            worst = max(reported, key=lambda k: se_lat[k] / se[k])
            print(
                f"   what the latencies cost the coefficients: bound sd ratio with / without, median "
                f"{statistics.median(se_lat[k] / se[k] for k in reported):.3f}, largest {worst} "
                f"{se_lat[worst] / se[worst]:.2f}"
            )
            for seed, res in enumerate(runs):
                lat = res.identification.refinement.latency
                print(
                    f"   seed {seed} (truth 0): "
                    + ", ".join(
                        f"{c} {1000 * lat.values[c]:+.1f} +- {1000 * 1.96 * lat.stderr[c]:.1f} ms "
                        f"(sd {1000 * lat.stderr[c]:.2f} against the bound's {1000 * se_tau[c]:.2f})"
                        for c in latency
                    )
                )
            if args.bound_only:
                continue
            se = se_lat
        every = [k for k in base.identification.selected_terms]
        se_old = bound_known_starts(vehicle, clean, every, sigmas, options)
        pm, p10, p90 = predicted_median(truth, se, big, args.draws, seed=int(rate))
        jm, j10, j90 = predicted_median(truth, se, big, args.draws, int(rate), cov, reported)
        errs: dict[str, list[float]] = {k: [] for k in big}
        z2: list[float] = []
        seed_medians = []
        covered = total = 0
        for res in runs:
            coefs = res.identification.coefficients
            e = []
            for k in big:
                c = coefs[k]
                if c.identified is None:
                    continue
                err = 100.0 * abs(c.identified - truth[k]) / abs(truth[k])
                errs[k].append(err)
                e.append(err)
                z2.append(((c.identified - truth[k]) / se[k]) ** 2)
            seed_medians.append(statistics.median(e))
            for c in coefs.values():
                if c.identifiable and c.ci95 is not None:
                    total += 1
                    covered += c.ci95[0] <= truth[c.name] <= c.ci95[1]
        old_big = [k for k in every if truth[k] != 0.0 and shares.get(k, 0.0) >= 1.0]
        old_med = 0.6745 * statistics.median([100 * se_old[k] / abs(truth[k]) for k in old_big])
        label = f"{rate:g} Hz"
        print(
            f"\n== {label}: bound of the {len(reported)} coefficients reported (of {len(ref.free)} freed; "
            f"pruned {len(ref.pruned)}) with {ref.n_windows} windows' start states; "
            f"median error over the {len(big)} with share >= 1 %:"
        )
        print(
            f"   predicted (Monte Carlo of an efficient estimator, {args.draws} draws) {pm:.3f} % "
            f"(10-90 %: {p10:.3f} .. {p90:.3f}; the errors correlated as the joint bound says: "
            f"{jm:.3f} %, {j10:.3f} .. {j90:.3f}) | measured median over seeds "
            f"{statistics.median(seed_medians):.3f} % (seeds: {', '.join(f'{m:.3f}' for m in seed_medians)}) | "
            f"RMS(error / bound sd) {np.sqrt(np.mean(z2)):.2f} | coverage {covered}/{total} = "
            f"{100 * covered / max(total, 1):.1f} %"
        )
        print(
            f"   the old bound (all {len(every)} coefficients, start states known): 0.674 x median stderr = {old_med:.3f} %"
        )
        print("   | coefficient | share % | bound sd % | measured median |error| % | ratio |")
        print("   | --- | --- | --- | --- | --- |")
        for k in big:
            b = 100 * se[k] / abs(truth[k])
            m = statistics.median(errs[k]) if errs[k] else float("nan")
            print(f"   | {k} | {shares[k]:.3g} | {b:.3g} | {m:.3g} | {m / b:.2f} |")


if __name__ == "__main__":
    main()
