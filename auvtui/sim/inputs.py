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

from ..errors import InputError, SimulationError

if TYPE_CHECKING:  # pragma: no cover
    from ..data.record import Record
    from ..model.vehicle import Vehicle

RECONSTRUCTIONS = ("linear", "servo")
#: RK4 substeps of the servo ODE per half sample interval (the servo's own time constant
#: may be shorter than the interval)
SERVO_SUBSTEPS = 16
BISECTIONS = 52  # halvings of the command bracket: to the double's resolution


def input_arrays(
    record: Record, reconstruction: str = "linear", vehicle: Vehicle | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(IN, INM): the inputs (n, 5: u, dr, ds, db, n in rev/s) at the samples and their
    reconstruction at the midpoints (row k at t_k + dt/2; the last row repeats the last
    sample). Missing deflections and propeller speed count as 0."""
    U = np.asarray(record.u, dtype=float)
    if not np.all(np.isfinite(U)) or np.any(U <= 0):
        raise SimulationError(f"{record.label}: replay needs a positive, finite surge u(t)")
    D = np.nan_to_num(np.asarray(record.deflections, dtype=float), nan=0.0)
    rpm = getattr(record, "rpm", None)
    N = np.zeros(len(U)) if rpm is None else np.nan_to_num(np.asarray(rpm, dtype=float) / 60.0, nan=0.0)
    IN = np.ascontiguousarray(np.column_stack([U, D, N]))
    INM = np.empty_like(IN)
    INM[:-1] = 0.5 * (IN[:-1] + IN[1:])
    INM[-1] = IN[-1]
    if reconstruction == "servo" and vehicle is not None and len(U) > 1:
        from ..model.dynamics import SURFACES

        for j, surface in enumerate(SURFACES):
            lim = vehicle.limits[surface]
            if lim.max_deg <= 0:
                continue
            mid = servo_midpoints(
                D[:, j],
                float(record.dt),
                np.radians(lim.max_deg),
                np.radians(lim.rate_deg_s),
                lim.time_constant_s,
            )
            INM[:-1, 1 + j] = mid
    elif reconstruction not in RECONSTRUCTIONS:
        raise InputError(
            f"unknown input reconstruction {reconstruction!r}",
            field="identification.inputs",
            allowed=", ".join(RECONSTRUCTIONS),
        )
    return IN, np.ascontiguousarray(INM)


def _servo_path(
    delta0: np.ndarray, command: np.ndarray, h: float, steps: int, limit: float, rate: float, tau: float
) -> np.ndarray:
    """The servo state after time ``h`` from ``delta0`` under ``command`` (elementwise,
    RK4 on the servo ODE of :func:`auvtui.model.dynamics.servo_rate`)."""
    from ..model.dynamics import servo_rate

    d = delta0.copy()
    s = h / steps
    for _ in range(steps):
        k1 = servo_rate(d, command, limit, rate, tau)
        k2 = servo_rate(d + 0.5 * s * k1, command, limit, rate, tau)
        k3 = servo_rate(d + 0.5 * s * k2, command, limit, rate, tau)
        k4 = servo_rate(d + s * k3, command, limit, rate, tau)
        d = d + s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return np.asarray(d, dtype=float)


def servo_midpoints(delta: np.ndarray, dt: float, limit: float, rate: float, tau: float) -> np.ndarray:
    """The servo's deflection at the midpoint of every sample interval of ``delta`` (n,):
    the path under the constant command that takes it from delta[k] to delta[k+1] in
    ``dt`` (the linear midpoint where no command in [-limit, limit] does)."""
    d0, d1 = delta[:-1], delta[1:]
    lo = np.full_like(d0, -limit)
    hi = np.full_like(d0, limit)
    end_lo = _servo_path(d0, lo, dt, 2 * SERVO_SUBSTEPS, limit, rate, tau)
    end_hi = _servo_path(d0, hi, dt, 2 * SERVO_SUBSTEPS, limit, rate, tau)
    span = np.maximum(np.abs(d1 - d0), 1e-12)
    reachable = (end_lo - 1e-9 * span <= d1) & (d1 <= end_hi + 1e-9 * span)
    for _ in range(BISECTIONS):
        c = 0.5 * (lo + hi)
        end = _servo_path(d0, c, dt, 2 * SERVO_SUBSTEPS, limit, rate, tau)
        up = end < d1
        lo = np.where(up, c, lo)
        hi = np.where(up, hi, c)
    c = 0.5 * (lo + hi)
    mid = _servo_path(d0, c, 0.5 * dt, SERVO_SUBSTEPS, limit, rate, tau)
    return np.where(reachable, mid, 0.5 * (d0 + d1))
