"""A record's inputs as the replay reads them, and their reconstruction between samples.

The replay's RK4 step reads the inputs (surge u, deflections dr, ds, db, propeller speed n)
at each sample t_k and at the midpoint t_k + dt/2. Only the samples are logged; the
midpoint value is reconstructed (:data:`RECONSTRUCTIONS`):

* ``linear``: the mean of the neighbouring samples (linear interpolation);
* ``servo``: the deflections as the vehicle's servo moves them (the actuator model of
  :func:`auvtui.model.dynamics.servo_rate`, the vehicle file's limits): per sample interval
  the constant command that takes the servo from the logged deflection at t_k to the one at
  t_(k+1) is found (bisection on the monotone map command -> end deflection), and the servo
  path under that command gives the midpoint. Where the path is curved (a servo settling
  on its command, the corners of a rate-limited ramp) linear interpolation lags the servo,
  and the lag of the inputs biases the control derivatives of a fit at low logging rates;
  where no constant command reaches the logged end (an interval with a command change,
  noise beyond the servo's rate) the midpoint stays the linear one. u and n are always
  linear.

``auto`` is ``servo`` when the deflections are noise-free samples of a servo path (the
logged deflections of simulated runs) and ``linear`` otherwise.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..data.record import DEFLECTION_DELAYS, DEFLECTIONS, LOGGED_DEFLECTIONS
from ..errors import InputError, SimulationError
from ..model import dynamics
from ..model.dynamics import servo_rate
from .jitcache import kernel_jit

if TYPE_CHECKING:  # pragma: no cover
    from ..data.record import Record
    from ..model.vehicle import Vehicle

# the kernels below inline dynamics.py (servo_rate): their disk cache follows both files
njit = kernel_jit(__file__, dynamics)

RECONSTRUCTIONS = ("linear", "servo")
#: RK4 steps of the servo ODE per time constant of the servo (at least 2 per sample interval)
SUBSTEPS_PER_TAU = 16
ITERATIONS = 60  # of the root finder at most
TOLERANCE = 1e-10  # rad, on the end deflection (per rad moved): 6e-9 deg


def input_arrays(
    record: Record, reconstruction: str = "linear", vehicle: Vehicle | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(IN, INM): the inputs (n, 5: u, dr, ds, db, n in rev/s) at the samples and their
    reconstruction at the midpoints (row k at t_k + dt/2; the last row repeats the last
    sample), or an empty INM (0, 5) for ``linear`` (the replay then takes the means of the
    neighbouring samples itself). Missing deflections and propeller speed count as 0."""
    U = np.asarray(record.u, dtype=float)
    if not np.all(np.isfinite(U)) or np.any(U <= 0):
        raise SimulationError(f"{record.label}: replay needs a positive, finite surge u(t)")
    D = np.nan_to_num(np.asarray(record.deflections, dtype=float), nan=0.0)
    rpm = getattr(record, "rpm", None)
    N = np.zeros(len(U)) if rpm is None else np.nan_to_num(np.asarray(rpm, dtype=float) / 60.0, nan=0.0)
    IN = np.ascontiguousarray(np.column_stack([U, D, N]))
    if reconstruction == "linear" or (reconstruction == "servo" and vehicle is None):
        return IN, np.zeros((0, IN.shape[1]))
    INM = np.empty_like(IN)
    INM[:-1] = 0.5 * (IN[:-1] + IN[1:])
    INM[-1] = IN[-1]
    if reconstruction == "servo" and vehicle is not None and len(U) > 1:
        from ..model.dynamics import SURFACES

        logged = record.meta.get(LOGGED_DEFLECTIONS)
        delays = record.meta.get(DEFLECTION_DELAYS, {})
        for j, surface in enumerate(SURFACES):
            lim = vehicle.limits[surface]
            if lim.max_deg <= 0:
                continue
            servo = (np.radians(lim.max_deg), np.radians(lim.rate_deg_s), lim.time_constant_s)
            shift = float(delays.get(DEFLECTIONS[j], 0.0))
            if shift and logged is not None and np.shape(logged) == D.shape:
                # a deflection moved in time: the servo path between the logged samples
                # read at the shifted instants (a linear interpolation cuts its corners)
                column = np.nan_to_num(np.asarray(logged[:, j], dtype=float), nan=0.0)
                IN[:, 1 + j], INM[:-1, 1 + j] = servo_shifted(column, float(record.dt), *servo, shift)
                continue
            INM[:-1, 1 + j] = servo_midpoints(D[:, j], float(record.dt), *servo)
    elif reconstruction not in RECONSTRUCTIONS:
        raise InputError(
            f"unknown input reconstruction {reconstruction!r}",
            field="identification.inputs",
            allowed=", ".join(RECONSTRUCTIONS),
        )
    return IN, np.ascontiguousarray(INM)


@njit
def _servo_run(
    d0: float, c0: float, c1: float, s: float, h: float, limit: float, rate: float, tau: float, steps: int
) -> tuple[float, float]:
    """(deflection after ``h``, its integral over ``h``) of the servo from ``d0``: command
    ``c0`` for time ``s``, then ``c1`` (RK4 on the servo ODE of
    :func:`auvtui.model.dynamics.servo_rate` with the integral as a second state, about
    ``steps`` steps over ``h``)."""
    d = d0
    area = 0.0
    for phase in range(2):
        span = s if phase == 0 else h - s
        c = c0 if phase == 0 else c1
        if span <= 0.0:
            continue
        m = max(1, int(np.ceil(steps * span / h)))
        st = span / m
        for _ in range(m):
            k1 = servo_rate(d, c, limit, rate, tau)
            d2 = d + 0.5 * st * k1
            k2 = servo_rate(d2, c, limit, rate, tau)
            d3 = d + 0.5 * st * k2
            k3 = servo_rate(d3, c, limit, rate, tau)
            d4 = d + st * k3
            k4 = servo_rate(d4, c, limit, rate, tau)
            area += float(st / 6.0 * (d + 2.0 * d2 + 2.0 * d3 + d4))
            d = float(d + st / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4))
    return d, area


@njit
def _end(
    which: int,
    x: float,
    d0: float,
    d1: float,
    c0: float,
    c1: float,
    h: float,
    limit: float,
    rate: float,
    tau: float,
    steps: int,
) -> tuple[float, float]:
    """(end deflection minus ``d1``, the path's integral) for the unknown ``x`` of :func:`_solve`: with ``which`` 0 x is
    g = tanh((c - d0) / (rate tau)), the servo's initial rate over its rate limit (the
    command c itself is flat to the path once the servo saturates; g is not); with 1 x is
    the instant of the change from ``c0`` to ``c1``."""
    if which == 0:
        g = min(max(x, -1.0 + 1e-16), 1.0 - 1e-16)
        c = d0 + rate * tau * np.arctanh(g)
        end, area = _servo_run(d0, c, c, h, h, limit, rate, tau, steps)
    else:
        end, area = _servo_run(d0, c0, c1, x, h, limit, rate, tau, steps)
    return end - d1, area


@njit
def _solve(
    which: int,
    d0: float,
    d1: float,
    c0: float,
    c1: float,
    h: float,
    limit: float,
    rate: float,
    tau: float,
    steps: int,
) -> tuple[float, float]:
    """(root, the path's integral there) of the monotone end-deflection map: with ``which`` 0 the constant command in
    [-limit, limit] that takes the servo from ``d0`` to ``d1`` in ``h`` (solved for the
    initial rate g of :func:`_end`: the servo moves towards its command and never passes it,
    so the command lies beyond d1); with 1 the instant s in [0, h] of the change from ``c0``
    to ``c1`` that does. Illinois regula falsi; the nearer end of the bracket when no value
    in it does."""
    if which == 0:
        if d1 == d0:
            return d1, d1 * h  # at rest on its command
        scale = rate * tau
        ends = (np.tanh((d1 - d0) / scale), np.tanh((limit - d0) / scale))
        if d1 < d0:
            ends = (np.tanh((-limit - d0) / scale), np.tanh((d1 - d0) / scale))
        a, b = ends
        if a >= b:
            return d1, _servo_run(d0, d1, d1, h, h, limit, rate, tau, steps)[1]
    else:
        a, b = 0.0, h
    fa, area_a = _end(which, a, d0, d1, c0, c1, h, limit, rate, tau, steps)
    fb, area_b = _end(which, b, d0, d1, c0, c1, h, limit, rate, tau, steps)
    x, area = (a, area_a) if abs(fa) < abs(fb) else (b, area_b)
    tol = TOLERANCE * (1.0 + abs(d1 - d0))
    if fa * fb < 0.0 and min(abs(fa), abs(fb)) > tol:
        side = 0
        for _ in range(ITERATIONS):
            x = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
            fx, area = _end(which, x, d0, d1, c0, c1, h, limit, rate, tau, steps)
            if abs(fx) <= tol:
                break
            if (fx > 0.0) == (fb > 0.0):
                b, fb = x, fx
                if side == 1:
                    fa *= 0.5
                side = 1
            else:
                a, fa = x, fx
                if side == -1:
                    fb *= 0.5
                side = -1
    if which == 0:
        g = min(max(x, -1.0 + 1e-16), 1.0 - 1e-16)
        return min(max(d0 + rate * tau * np.arctanh(g), -limit), limit), area
    return x, area


@njit
def _servo_midpoints_kernel(
    delta: np.ndarray,
    h: float,
    limit: float,
    rate: float,
    tau: float,
    out: np.ndarray,
    c0: np.ndarray,
    c1: np.ndarray,
    switch: np.ndarray,
    area: np.ndarray,
) -> int:
    """Fill ``out`` (n - 1) with each interval's impulse-preserving midpoint (:func:`_effective`)
    and the path found for each interval k: command ``c0[k]`` for ``switch[k]`` s, then
    ``c1[k]``, its integral ``area[k]``; returns the number of intervals reconstructed with a
    command change inside."""
    n = delta.shape[0]
    m = n - 1
    steps = max(2, int(np.ceil(SUBSTEPS_PER_TAU * h / tau)))
    cmd = np.empty(m)
    for k in range(m):
        if delta[k + 1] == delta[k] and (k == 0 or delta[k] == delta[k - 1]):
            cmd[k] = delta[k]  # at rest on its command
            area[k] = delta[k] * h
        else:
            cmd[k], area[k] = _solve(0, delta[k], delta[k + 1], 0.0, 0.0, h, limit, rate, tau, steps)
        c0[k] = cmd[k]
        c1[k] = cmd[k]
        switch[k] = h
    switches = 0
    for k in range(m):
        d0, d1 = delta[k], delta[k + 1]
        out[k] = _effective(d0, d1, area[k], h)
        if k == 0 or k == m - 1 or d0 == d1:
            continue
        tol = 1e-9 + 1e-6 * abs(d1 - d0)
        if cmd[k - 1] == cmd[k]:
            continue
        before = _servo_run(d0, cmd[k - 1], cmd[k - 1], h, h, limit, rate, tau, steps)[0] - d1
        if abs(before) <= tol:
            continue  # the previous command holds all through: no change inside
        after = _servo_run(d0, cmd[k + 1], cmd[k + 1], h, h, limit, rate, tau, steps)[0] - d1
        if abs(after) <= tol:
            continue  # the next command held from the interval's start
        # a command change inside the interval: from the previous command to the next one, at
        # the instant s that ends the interval on the logged deflection (monotone in s)
        if before * after > 0.0:
            continue  # no change of these commands explains it: the constant command stays
        instant, changed = _solve(1, d0, d1, cmd[k - 1], cmd[k + 1], h, limit, rate, tau, steps)
        out[k] = _effective(d0, d1, changed, h)
        c0[k], c1[k], switch[k], area[k] = cmd[k - 1], cmd[k + 1], instant, changed
        switches += 1
    return switches


@njit
def _partial(
    delta: np.ndarray,
    c0: np.ndarray,
    c1: np.ndarray,
    switch: np.ndarray,
    area: np.ndarray,
    k: int,
    x: float,
    h: float,
    limit: float,
    rate: float,
    tau: float,
    steps: int,
) -> tuple[float, float]:
    """(the path's value at ``x`` into interval ``k``, its integral over [0, x]); before the
    first sample and after the last the end value is held."""
    n = delta.shape[0]
    if k < 0:
        return delta[0], delta[0] * x
    if k >= n - 1:
        return delta[n - 1], delta[n - 1] * x
    if x <= 0.0:
        return delta[k], 0.0
    if x >= h:
        return delta[k + 1], area[k]
    m = max(2, int(np.ceil(steps * x / h)))
    return _servo_run(delta[k], c0[k], c1[k], min(switch[k], x), x, limit, rate, tau, m)


@njit
def _servo_shifted_kernel(
    delta: np.ndarray,
    h: float,
    limit: float,
    rate: float,
    tau: float,
    shift: float,
    values: np.ndarray,
    mids: np.ndarray,
) -> None:
    """Fill ``values`` (n) with the servo path between the samples ``delta`` read at
    t_k + ``shift`` and ``mids`` (n - 1) with each shifted interval's impulse-preserving
    midpoint (:func:`_effective` of the path's integral over [t_k, t_k+1] + shift)."""
    n = delta.shape[0]
    m = n - 1
    c0 = np.empty(m)
    c1 = np.empty(m)
    switch = np.empty(m)
    area = np.empty(m)
    mid0 = np.empty(m)
    _servo_midpoints_kernel(delta, h, limit, rate, tau, mid0, c0, c1, switch, area)
    steps = max(2, int(np.ceil(SUBSTEPS_PER_TAU * h / tau)))
    q = int(np.floor(shift / h))
    x = shift - q * h
    if x >= h:  # rounding
        q += 1
        x = 0.0
    head = np.empty(n)  # integral over [t_k, t_k + shift - q h] of interval k's path
    for j in range(n):
        values[j], head[j] = _partial(delta, c0, c1, switch, area, j + q, x, h, limit, rate, tau, steps)
    for j in range(m):
        k = j + q
        if k < 0:
            full = delta[0] * h
        elif k >= m:
            full = delta[n - 1] * h
        else:
            full = area[k]
        impulse = full - head[j] + head[j + 1]
        mids[j] = _effective(values[j], values[j + 1], impulse, h)


@njit
def _effective(d0: float, d1: float, area: float, h: float) -> float:
    """The midpoint value RK4 should read so that its weights (1/6, 4/6, 1/6) integrate the
    input over the interval exactly: (6 mean - d0 - d1) / 4. On a smooth path it is the
    path's midpoint value to 4th order (Simpson's rule); across a kink (a command change
    inside the interval) it keeps the interval's impulse, which the midpoint value alone
    would not."""
    return (6.0 * area / h - d0 - d1) / 4.0


def servo_midpoints(delta: np.ndarray, dt: float, limit: float, rate: float, tau: float) -> np.ndarray:
    """The servo's deflection at the midpoint of every sample interval of ``delta`` (n,): the
    path under the constant command that takes it from delta[k] to delta[k+1] in ``dt``, or,
    in an interval where neither neighbour's command holds, the path that switches from the
    previous interval's command to the next one's at the instant that ends on delta[k+1]
    (the servo of the simulator: commands change at events, between samples)."""
    m = max(len(delta) - 1, 0)
    out = np.empty(m)
    if len(delta) > 1:
        work = [np.empty(m) for _ in range(4)]
        _servo_midpoints_kernel(
            np.ascontiguousarray(delta, dtype=float), float(dt), limit, rate, tau, out, *work
        )
    return out


def servo_shifted(
    delta: np.ndarray, dt: float, limit: float, rate: float, tau: float, shift: float
) -> tuple[np.ndarray, np.ndarray]:
    """(values, midpoints): the servo path of :func:`servo_midpoints` between the samples
    ``delta`` (n,) read ``shift`` s later, at t_k + shift (a channel logged ``shift`` late),
    and the impulse-preserving midpoint of every shifted interval (n - 1); before the first
    sample and after the last the end values are held. Unlike a linear interpolation of the
    samples, the shifted samples lie on the servo path."""
    d = np.ascontiguousarray(delta, dtype=float)
    values = d.copy()
    mids = np.empty(max(len(d) - 1, 0))
    if len(d) > 1:
        _servo_shifted_kernel(d, float(dt), limit, rate, tau, float(shift), values, mids)
    return values, mids
