"""Latency of logged channels as output-error parameters (``identification.latency``).

A channel c logged ``tau_c`` late (``c_logged(t) = c(t - tau_c)``) is read at ``t + tau_c``
before the fit (:func:`auvtui.data.compat.shift_channels`): a deflection's latency moves the
inputs the model is flown on, an output channel's the measurement it is compared with. The
latencies are relative to the motion sensors' time: motion sensors logged 20 ms late against
the fins show as a fin latency of -20 ms.

The fit (a separable loop around :func:`auvtui.ident.refine.solver.refine`):

1. the coefficients refined at the current latencies;
2. Gauss-Newton steps on (coefficients, latencies) together: the coefficients' columns are the
   refinement's own Jacobian (:class:`~auvtui.ident.refine.problem.Problem`, window starts
   projected out as in the fit), each latency's column a difference of the residuals with the
   channel shifted by a tenth of a sample; a step that does not lower the cost is halved;
3. once the latencies move by less than :data:`TOL_S`, the coefficients refined once more at
   the latencies found.

Intervals: the joint sandwich covariance (:func:`auvtui.ident.uncertainty.sandwich`, per
window and channel, the refinement's lag) of the coefficients and latencies; each
coefficient's interval is widened by the ratio of its joint to its conditional standard error
(what not knowing the latencies costs it).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...data.compat import shift_channels
from ...data.record import Record
from ...model.vehicle import Vehicle
from ...progress import emit
from ..uncertainty import Z95, at_least_white, ci95, interval_verdict, sandwich
from .blas import single_threaded_blas
from .options import Progress, RefineOptions, block_samples, latency_channels
from .problem import Problem
from .windows import make_windows

MAX_LATENCY_S = 0.5
TOL_S = 5e-4  # the latencies have converged when a step moves them by less
MAX_STEPS = 6


@dataclass(frozen=True)
class LatencyEstimate:
    """The latencies estimated (s, relative to the motion sensors), with their intervals."""

    values: dict[str, float]
    stderr: dict[str, float]
    steps: int
    inflation: dict[str, float]  # per coefficient: joint / conditional stderr

    def ci95(self, channel: str) -> tuple[float, float]:
        return ci95(self.values[channel], self.stderr[channel])

    def line(self) -> str:
        return "latency (output-error parameters, 95 % intervals): " + ", ".join(
            f"{c} {1000 * v:+.1f} +- {1000 * Z95 * self.stderr[c]:.1f} ms" for c, v in self.values.items()
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            c: {"value_s": v, "stderr_s": self.stderr[c], "ci95_s": list(self.ci95(c))}
            for c, v in self.values.items()
        } | {"steps": self.steps}


def shifted(records: Sequence[Record], parameters: Sequence[str], tau: np.ndarray) -> list[Record]:
    """``records`` with the channels of each latency parameter (:func:`latency_channels`: a
    channel, ``fins``, ``dr+ds``) read ``tau`` later."""
    delays = {c: float(t) for p, t in zip(parameters, tau) for c in latency_channels(p)}
    return [shift_channels(r, delays) for r in records]


def _problem(
    records: Sequence[Record],
    prior: Vehicle,
    names: Sequence[str],
    sig: Mapping[str, float],
    sigmas: Mapping[str, float] | None,
    options: RefineOptions,
    cancel: threading.Event | None,
) -> Problem:
    windows = make_windows(records, sig, options, sigmas, prior)
    dt = min(r.dt for r in records)
    block = block_samples(options.block_s, dt)
    return Problem(prior, names, windows, options, None, cancel, (0.0, 1.0), "latency", block)


def latency_jacobian(
    P: Problem,
    records: Sequence[Record],
    prior: Vehicle,
    names: Sequence[str],
    theta: np.ndarray,
    parameters: Sequence[str],
    tau: np.ndarray,
    sig: Mapping[str, float],
    sigmas: Mapping[str, float] | None,
    options: RefineOptions,
    r0: np.ndarray | None = None,
    cancel: threading.Event | None = None,
) -> np.ndarray:
    """The projected Jacobian of the residual rows of ``P`` (built on ``records`` shifted by
    ``tau``, its start states at ``theta``) in the coefficients ``names`` and the latency
    ``parameters``: the coefficients' columns the refinement's own, each latency's a forward
    difference of the residuals with its channels shifted a tenth of a sample further (the
    start states as in ``P``)."""
    dt = min(r.dt for r in records)
    h = 0.1 * dt
    if r0 is None:
        r0 = P.residuals(theta)
    cols = []
    for j in range(len(parameters)):
        t2 = np.asarray(tau, float).copy()
        t2[j] += h
        Ph = _problem(shifted(records, parameters, t2), prior, names, sig, sigmas, options, cancel)
        Ph.x0, Ph.Q = P.x0.copy(), P.Q
        Ph.scale = P.scale
        cols.append((Ph.residuals(theta) - r0) / h)
    return np.column_stack([P.jacobian(theta), *cols])


def estimate_latency(
    records: Sequence[Record],
    prior: Vehicle,
    values: Mapping[str, float],
    names: Sequence[str],
    channels: Sequence[str],
    sig: Mapping[str, float],
    sigmas: Mapping[str, float] | None,
    options: RefineOptions,
    tau0: np.ndarray | None = None,
    progress: Progress | None = None,
    cancel: threading.Event | None = None,
) -> tuple[np.ndarray, np.ndarray, LatencyEstimate]:
    """Gauss-Newton steps 2 of the module docstring from the coefficients ``values`` (of
    ``names``, refined at ``tau0``): (latencies, coefficients, the estimate with intervals)."""
    dt = min(r.dt for r in records)
    names = tuple(names)
    theta = np.array([float(values[k]) for k in names])
    tau = np.zeros(len(channels)) if tau0 is None else np.asarray(tau0, float).copy()

    def state(tau: np.ndarray, theta: np.ndarray) -> tuple[Problem, np.ndarray]:
        P = _problem(shifted(records, channels, tau), prior, names, sig, sigmas, options, cancel)
        P.scale = np.maximum(np.abs(theta), 1e-8)
        P.start_sensitivity(theta, update=True)
        return P, P.residuals(theta)

    def columns(P: Problem, tau: np.ndarray, theta: np.ndarray, r0: np.ndarray) -> np.ndarray:
        return latency_jacobian(
            P, records, prior, names, theta, channels, tau, sig, sigmas, options, r0, cancel
        )

    P, r = state(tau, theta)
    cost = float(r @ r)
    steps = 0
    for steps in range(1, MAX_STEPS + 1):
        emit(progress, "refine", 0.5, f"latency: Gauss-Newton step {steps}")
        J = columns(P, tau, theta, r)
        d = np.sqrt(np.maximum(np.sum(J**2, axis=0), 1e-300))
        step = np.linalg.lstsq(J / d, -r, rcond=None)[0] / d
        limit = max(2 * dt, 0.05)
        step[len(names) :] = np.clip(step[len(names) :], -limit, limit)
        for _ in range(4):  # halve a step that does not lower the cost
            tau_new = np.clip(tau + step[len(names) :], -MAX_LATENCY_S, MAX_LATENCY_S)
            theta_new = theta + step[: len(names)]
            P_new, r_new = state(tau_new, theta_new)
            if float(r_new @ r_new) < cost:
                break
            step *= 0.5
        else:
            break
        moved = float(np.max(np.abs(tau_new - tau))) if len(tau) else 0.0
        P, r, tau, theta, cost = P_new, r_new, tau_new, theta_new, float(r_new @ r_new)
        if moved < TOL_S:
            break
    J = columns(P, tau, theta, r)
    lag = max(2, round(options.correlation_s / (P.block * dt)))
    joint = sandwich(P.blocks(theta, J), max_lag=lag)
    cond = sandwich(P.blocks(theta, J[:, : len(names)]), max_lag=lag)
    p = len(names)
    se_joint, se_cond = at_least_white(joint), at_least_white(cond)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(se_cond > 0, se_joint[:p] / se_cond, 1.0)
    est = LatencyEstimate(
        values={c: float(v) for c, v in zip(channels, tau)},
        stderr={c: float(s) for c, s in zip(channels, se_joint[p:])},
        steps=steps,
        inflation={k: float(max(x, 1.0)) if math.isfinite(x) else 1.0 for k, x in zip(names, ratio)},
    )
    return tau, theta, est


def refine_with_latency(
    refine: Callable[..., Any],
    records: Sequence[Record],
    prior: Vehicle,
    start: Mapping[str, float],
    free: Sequence[str],
    channels: Sequence[str],
    sigmas: Mapping[str, float] | None = None,
    options: RefineOptions = RefineOptions(),
    progress: Progress | None = None,
    cancel: threading.Event | None = None,
    chooser: Any = None,
) -> tuple[Any, list[Record]]:
    """The refinement with the latencies of ``channels`` estimated along (module docstring):
    (the :class:`~auvtui.ident.refine.solver.RefineResult` at the latencies found, with
    ``latency`` set and the coefficients' intervals widened; the records as shifted).
    ``refine`` is :func:`auvtui.ident.refine.solver.refine` (passed in: the solver calls this
    module)."""
    started = time.perf_counter()
    first = refine(records, prior, start, free, sigmas, options, progress, cancel, chooser)
    kept = tuple(k for k in first.free if k not in first.pruned)
    with single_threaded_blas():
        tau, theta, est = estimate_latency(
            records,
            prior,
            first.values,
            kept,
            channels,
            first.sigmas,
            sigmas,
            options,
            None,
            progress,
            cancel,
        )
    fixed = shifted(records, channels, tau)
    again = {**first.values, **dict(zip(kept, map(float, theta)))}
    res = refine(fixed, prior, again, free, sigmas, options, progress, cancel, chooser)
    stderr = dict(res.stderr)
    verdict = dict(res.verdict)
    q = {k: res.quantile.get(k, Z95) for k in res.free}
    for k, f in est.inflation.items():
        if k in stderr and k not in res.pruned:
            stderr[k] = stderr[k] * f
            verdict[k] = interval_verdict(res.values[k], stderr[k], q[k])
    res = dataclasses.replace(
        res,
        stderr=stderr,
        ci95={k: ci95(res.values[k], stderr[k], q[k]) for k in res.free},
        verdict=verdict,
        latency=est,
        nfev=first.nfev + res.nfev,
        njev=first.njev + res.njev,
        seconds=time.perf_counter() - started,
    )
    return res, fixed
