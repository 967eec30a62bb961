"""ITTC 7.5-04-02-01 / IMO MSC.137(76) maneuver figures and NRMSE fit figures.

Pure numpy: no Textual, no simulator import. Every function takes logged time
series and returns figures.

Conventions
-----------
* SI units; angles in the input arrays are in radians, returned angles in
  degrees; time in seconds.
* x forward (north), y starboard (east); heading psi is measured from x toward
  y, so a positive heading change is a turn to starboard.
* The time grid must be strictly increasing but need not be uniform; every
  interpolation uses the actual sample times.
* An execute is where ``command`` first departs from zero: the first sample
  whose magnitude exceeds ``1e-9 * max|command|`` (and 1e-12). Its time is the
  time of that sample (a simulator that steps the command at ``t0`` logs the
  new value at ``t0``).
* A figure the run cannot provide (too short, switch angle never reached, ...)
  is ``None`` and a line in ``notes`` says why; short runs never raise.
  Malformed input (arrays of different length, non-finite values, time not
  strictly increasing, non-positive switch angle or length) raises
  :class:`auvtui.errors.InputError`.

Definitions (d = deviation ``angle - angle0``, s = sign of the first turn)
---------------------------------------------------------------------------
Zigzag:
* 1st execute: first departure of ``command`` from zero.
* k-th execute (k >= 2): d crosses +s*switch (k even) or -s*switch (k odd),
  moving away from zero, located by linear interpolation between the two
  samples that bracket the crossing.
* initial turning time = 2nd execute - 1st execute.
* time to check yaw = time of the first extreme of d after the 2nd execute
  (largest s*d between the 2nd and 3rd executes, yaw rate = 0) - 2nd execute.
* first overshoot = |d at that extreme| - switch.
* second overshoot = |d at the extreme of -s*d between the 3rd and 4th
  executes| - switch.
* period = 4th execute - 2nd execute (one full cycle).
* An extreme is refined with the parabola through the discrete extreme and its
  two neighbours (non-uniform spacing allowed). If the run ends before the
  next execute the extreme is accepted only when d has turned back after it.

Turning circle (frame: position and heading at the execute):
* heading change = unwrapped psi - psi at the execute; side = "starboard"
  if it is positive, "port" if negative (by its largest-magnitude value).
* advance = distance along the initial heading from the execute position to
  the position at the time the heading change reaches 90 deg.
* transfer = distance perpendicular to the initial heading, toward the turn
  side, at 90 deg heading change.
* tactical diameter = the same perpendicular distance at 180 deg.
  (The crossing times are interpolated linearly in heading change, the
  positions linearly between the same two samples.)
* steady part = samples whose heading change exceeds ``steady_after_deg``
  (default 360 deg); if never reached, the last third of the samples after
  180 deg (with a note); if 180 deg is never reached, no steady figures.
* steady diameter = 2 x radius of the Taubin algebraic circle fitted (least
  squares) to the steady track (centred data, SVD; unbiased on short arcs,
  unlike the Kasa fit).
* steady yaw rate = |mean r| over the steady part, deg/s (direction: side).
* drift angle = |mean atan2(v, u)| over the steady part, deg.

Fit figures (MATLAB ``compare`` NRMSE):
* fit % = 100 (1 - ||y - yhat|| / ||y - mean(y)||); 100 is perfect, 0 is no
  better than the mean, it can be negative.
* If y is constant (max - min <= 1e-12 max(1, max|y|)) the ratio is
  undefined; then fit % = 100.0 if max|y - yhat| <= 1e-12 max(1, max|y|),
  else 0.0.
* track fit % = the same with p the N x 2 stacked positions (x, y), mean(p)
  the mean position and ||.|| the Frobenius norm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError

__all__ = [
    "ZigzagFigures",
    "TurningFigures",
    "zigzag_figures",
    "turning_figures",
    "fit_percent",
    "track_fit_percent",
]

_CONST_TOL = 1e-12


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def _f(value: Any) -> float | None:
    """A plain float, or None."""
    return None if value is None else float(value)


def _as_1d(name: str, values: Any, n: int | None = None) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"not a numeric array ({exc})", field=name, allowed="a 1-D array of floats"
        ) from None
    if arr.ndim != 1:
        raise InputError(f"has shape {arr.shape}", field=name, allowed="a 1-D array")
    if n is not None and arr.shape[0] != n:
        raise InputError(f"has {arr.shape[0]} samples, t has {n}", field=name, allowed="the same length as t")
    if not np.all(np.isfinite(arr)):
        raise InputError("contains NaN or inf", field=name, allowed="finite values")
    return arr


def _time(t: Any) -> np.ndarray:
    arr = _as_1d("t", t)
    if arr.size > 1 and not np.all(np.diff(arr) > 0):
        raise InputError("is not strictly increasing", field="t", allowed="strictly increasing sample times")
    return arr


def _first_execute(command: np.ndarray) -> int | None:
    """Index of the first sample where the command departs from zero."""
    if command.size == 0:
        return None
    tol = max(1e-12, 1e-9 * float(np.max(np.abs(command))))
    idx = np.flatnonzero(np.abs(command) > tol)
    return int(idx[0]) if idx.size else None


def _interp_frac(a0: float, a1: float, level: float) -> float:
    """Fraction in [0, 1] where the segment a0 -> a1 reaches ``level``."""
    if a1 == a0:
        return 1.0
    return min(1.0, max(0.0, (level - a0) / (a1 - a0)))


def _first_crossing(sig: np.ndarray, level: float, start: int) -> int | None:
    """First index k >= max(start, 1) with sig[k] >= level."""
    start = max(start, 1)
    if start >= sig.size:
        return None
    idx = np.flatnonzero(sig[start:] >= level)
    return int(idx[0]) + start if idx.size else None


def _parabola_peak(t: np.ndarray, y: np.ndarray, j: int) -> tuple[float, float]:
    """Vertex (time, value) of the parabola through samples j-1, j, j+1.

    Falls back to the sample itself at the ends of the array or when the
    parabola is degenerate; the vertex is clipped to [t[j-1], t[j+1]].
    """
    if j <= 0 or j >= y.size - 1:
        return float(t[j]), float(y[j])
    h1 = t[j] - t[j - 1]
    h2 = t[j + 1] - t[j]
    d0 = y[j - 1] - y[j]
    d2 = y[j + 1] - y[j]
    # y(t) = a tau^2 + b tau + y[j], tau = t - t[j]
    a = (d0 * h2 + d2 * h1) / (h1 * h2 * (h1 + h2))
    if a == 0.0 or not np.isfinite(a):
        return float(t[j]), float(y[j])
    b = (d2 - a * h2 * h2) / h2
    tau = -b / (2.0 * a)
    tau = min(h2, max(-h1, tau))
    return float(t[j] + tau), float(y[j] + a * tau * tau + b * tau)


# ---------------------------------------------------------------------------
# zigzag
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ZigzagFigures:
    """ITTC zigzag figures; see the module docstring for the definitions."""

    switch_deg: float
    initial_turning_time: float | None
    time_to_check_yaw: float | None
    first_overshoot_deg: float | None
    second_overshoot_deg: float | None
    period: float | None
    executes: tuple[float, ...] = ()
    notes: tuple[str, ...] = field(default=())

    def as_dict(self) -> dict:
        """Plain floats / None / lists, keyed by the field names (YAML/CSV safe)."""
        return {
            "switch_deg": float(self.switch_deg),
            "initial_turning_time": _f(self.initial_turning_time),
            "time_to_check_yaw": _f(self.time_to_check_yaw),
            "first_overshoot_deg": _f(self.first_overshoot_deg),
            "second_overshoot_deg": _f(self.second_overshoot_deg),
            "period": _f(self.period),
            "executes": [float(e) for e in self.executes],
            "notes": [str(n) for n in self.notes],
        }


def zigzag_figures(
    t: ArrayLike, angle: ArrayLike, command: ArrayLike, switch_deg: float, *, angle0: float | None = None
) -> ZigzagFigures:
    """Zigzag figures from a logged run.

    ``angle`` is the heading psi (horizontal zigzag) or the pitch angle theta
    (vertical zigzag), rad; ``command`` the commanded deflection, rad, whose
    first departure from zero is the 1st execute (a straight approach before it
    is allowed). ``angle0`` (rad) is the reference angle of the deviation; it
    defaults to the angle at the 1st execute. The angle is unwrapped, and the
    deviation is taken on the branch nearest zero at the 1st execute, so a
    heading logged in [-pi, pi) that crosses +-180 deg is handled. The sign of
    the first turn is taken from the data (first crossing of +-switch), so
    port-first and starboard-first runs give the same figures when mirrored.
    """
    try:
        sw_deg = float(switch_deg)
    except (TypeError, ValueError):
        raise InputError(
            f"{switch_deg!r} is not a number",
            field="switch_deg",
            allowed="an angle in degrees, 0 < switch < 180",
        ) from None
    if not (0.0 < sw_deg < 180.0):
        raise InputError(
            f"{sw_deg:g} deg", field="switch_deg", allowed="an angle in degrees, 0 < switch < 180"
        )
    t = _time(t)
    n = t.size
    ang = _as_1d("angle", angle, n)
    cmd = _as_1d("command", command, n)
    sw = math.radians(sw_deg)
    notes: list[str] = []

    def result(
        itt: float | None = None,
        tcy: float | None = None,
        os1: float | None = None,
        os2: float | None = None,
        per: float | None = None,
        executes: Sequence[float] = (),
    ) -> ZigzagFigures:
        return ZigzagFigures(
            switch_deg=sw_deg,
            initial_turning_time=_f(itt),
            time_to_check_yaw=_f(tcy),
            first_overshoot_deg=_f(os1),
            second_overshoot_deg=_f(os2),
            period=_f(per),
            executes=tuple(float(e) for e in executes),
            notes=tuple(notes),
        )

    i0 = _first_execute(cmd)
    if i0 is None:
        notes.append(
            "no samples" if n == 0 else "command never departs from zero: no 1st execute, no figures"
        )
        return result()

    a = np.unwrap(ang)
    ref = a[i0] if angle0 is None else float(angle0)
    d = a - ref
    d -= 2.0 * math.pi * round(d[i0] / (2.0 * math.pi))
    if abs(d[i0]) >= sw:
        notes.append(
            f"deviation at the 1st execute is already {math.degrees(d[i0]):.3g} deg, "
            f"beyond the switch angle; check angle0"
        )

    executes = [float(t[i0])]
    cross_idx: list[int] = []  # sample index at/after each crossing (executes 2, 3, ...)
    signs: list[float] = []  # sign sigma of the level of each crossing

    # 2nd execute: first time |d| reaches the switch angle; gives the turn sign
    k = _first_crossing(np.abs(d), sw, i0 + 1)
    if k is not None:
        s = 1.0 if d[k] > 0 else -1.0
        sigma = s
        while k is not None:
            f = _interp_frac(sigma * d[k - 1], sigma * d[k], sw)
            executes.append(float(t[k - 1] + f * (t[k] - t[k - 1])))
            cross_idx.append(k)
            signs.append(sigma)
            sigma = -sigma
            k = _first_crossing(sigma * d, sw, k + 1)

    def extreme(m: int) -> tuple[float, float] | None:
        """(time, |d|) of the extreme of sigma*d after crossing m, or None."""
        k_start = cross_idx[m]
        sig = signs[m]
        k_end = cross_idx[m + 1] if m + 1 < len(cross_idx) else n - 1
        seg = sig * d[k_start : k_end + 1]
        j = k_start + int(np.argmax(seg))
        # no next execute: accept only if the deviation has turned back
        if m + 1 >= len(cross_idx) and (j >= n - 1 or not (sig * d[-1] < sig * d[j])):
            return None
        tp, yp = _parabola_peak(t, sig * d, j)
        return tp, yp

    itt = tcy = os1 = os2 = per = None
    sw_txt = f"{sw_deg:g} deg"
    if len(executes) >= 2:
        itt = executes[1] - executes[0]
        ext = extreme(0)
        if ext is not None:
            tcy = ext[0] - executes[1]
            os1 = math.degrees(ext[1]) - sw_deg
        else:
            notes.append(
                "time to check yaw, first overshoot: run ends before the yaw is checked after the 2nd execute"
            )
    else:
        notes.append(
            f"initial turning time, time to check yaw, first overshoot: the deviation "
            f"never reaches +-{sw_txt} after the 1st execute (run too short or switch "
            f"angle not reached)"
        )
    if len(executes) >= 3:
        ext = extreme(1)
        if ext is not None:
            os2 = math.degrees(ext[1]) - sw_deg
        else:
            notes.append("second overshoot: run ends before the yaw is checked after the 3rd execute")
    elif len(executes) == 2:
        notes.append(
            f"second overshoot: no 3rd execute (the deviation never comes back to the opposite {sw_txt})"
        )
    if len(executes) >= 4:
        per = executes[3] - executes[1]
    elif len(executes) >= 2:
        notes.append("period: no 4th execute (run shorter than one full cycle after the 2nd execute)")
    if len(executes) < 2:
        notes.append("second overshoot, period: no 2nd execute")
    return result(itt, tcy, os1, os2, per, executes)


# ---------------------------------------------------------------------------
# turning circle
# ---------------------------------------------------------------------------

_LENGTH_FIELDS = ("advance", "transfer", "tactical_diameter", "steady_diameter")


@dataclass(frozen=True)
class TurningFigures:
    """ITTC turning-circle figures; see the module docstring for the definitions."""

    L: float
    advance: float | None
    transfer: float | None
    tactical_diameter: float | None
    steady_diameter: float | None
    steady_yaw_rate_deg_s: float | None
    drift_angle_deg: float | None
    side: str
    notes: tuple[str, ...] = ()

    def in_lengths(self) -> dict:
        """The four distances divided by L: advance_L, transfer_L, tactical_diameter_L,
        steady_diameter_L (None stays None)."""
        return {
            f"{name}_L": (None if getattr(self, name) is None else float(getattr(self, name)) / float(self.L))
            for name in _LENGTH_FIELDS
        }

    def as_dict(self) -> dict:
        """Metres, degrees and the *_L values, as plain floats / None / str / list."""
        out: dict[str, Any] = {"L": float(self.L)}
        for name in _LENGTH_FIELDS:
            out[name] = _f(getattr(self, name))
        out["steady_yaw_rate_deg_s"] = _f(self.steady_yaw_rate_deg_s)
        out["drift_angle_deg"] = _f(self.drift_angle_deg)
        out["side"] = str(self.side)
        out["notes"] = [str(n) for n in self.notes]
        out.update(self.in_lengths())
        return out


def fit_circle(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float] | None:
    """Taubin algebraic circle fit; (xc, yc, R) or None if the points are collinear.

    The circle A z + B x + C y + D = 0 (z = x^2 + y^2) minimises
    sum (A z + B x + C y + D)^2 subject to Taubin's constraint
    4 A^2 mean(z) + B^2 + C^2 = 1. On centred data the optimal D is -A mean(z),
    and with A' = 2 sqrt(mean z) A the problem becomes: the unit vector
    (A', B, C) minimising ||M (A', B, C)||, M = [(z - mean z) / (2 sqrt(mean z)), x, y],
    i.e. the right singular vector of M with the smallest singular value.
    Coordinates are also scaled by their RMS radius for conditioning.
    """
    if x.size < 3:
        return None
    xm, ym = float(np.mean(x)), float(np.mean(y))
    xc, yc = x - xm, y - ym
    scale = math.sqrt(float(np.mean(xc * xc + yc * yc)))
    if scale == 0.0:
        return None
    xc, yc = xc / scale, yc / scale
    z = xc * xc + yc * yc
    zm = float(np.mean(z))  # == 1 after scaling
    m = np.column_stack(((z - zm) / (2.0 * math.sqrt(zm)), xc, yc))
    vt = np.linalg.svd(m, full_matrices=False)[2]
    a1, b, c = vt[-1]
    a = a1 / (2.0 * math.sqrt(zm))
    # collinear points: A ~ 0 relative to B, C (radius >> data extent)
    if abs(a) <= 1e-10 * math.hypot(b, c):
        return None
    dcoef = -a * zm
    cx, cy = -b / (2.0 * a), -c / (2.0 * a)
    r2 = (b * b + c * c - 4.0 * a * dcoef) / (4.0 * a * a)
    if not r2 > 0.0:
        return None
    return cx * scale + xm, cy * scale + ym, math.sqrt(r2) * scale


def turning_figures(
    t: ArrayLike,
    x: ArrayLike,
    y: ArrayLike,
    psi: ArrayLike,
    r: ArrayLike,
    v: ArrayLike,
    u: ArrayLike,
    command: ArrayLike,
    L: float,
    *,
    steady_after_deg: float = 360.0,
) -> TurningFigures:
    """Turning-circle figures from a logged run.

    ``x``, ``y`` earth-fixed position (m), ``psi`` heading (rad), ``r`` yaw rate
    (rad/s), ``v`` sway and ``u`` surge velocity (m/s; ``u`` may be a scalar),
    ``command`` the commanded rudder (rad): its first departure from zero is the
    execute. ``L`` is the vehicle length used for the *_L figures.
    """
    try:
        L = float(L)
    except (TypeError, ValueError):
        raise InputError(f"{L!r} is not a number", field="L", allowed="a length > 0 in m") from None
    if not (math.isfinite(L) and L > 0.0):
        raise InputError(f"{L:g}", field="L", allowed="a length > 0 in m")
    try:
        steady_after = float(steady_after_deg)
    except (TypeError, ValueError):
        raise InputError(
            f"{steady_after_deg!r} is not a number",
            field="steady_after_deg",
            allowed="a heading change in degrees > 0",
        ) from None
    if not (math.isfinite(steady_after) and steady_after > 0.0):
        raise InputError(
            f"{steady_after:g}", field="steady_after_deg", allowed="a heading change in degrees > 0"
        )
    t = _time(t)
    n = t.size
    x = _as_1d("x", x, n)
    y = _as_1d("y", y, n)
    psi = _as_1d("psi", psi, n)
    r = _as_1d("r", r, n)
    v = _as_1d("v", v, n)
    if np.ndim(u) == 0:
        try:
            u = np.full(n, float(u))  # type: ignore[arg-type]  # a scalar here
        except (TypeError, ValueError):
            raise InputError(
                f"{u!r} is not a number", field="u", allowed="a surge speed in m/s or an array like t"
            ) from None
    u = _as_1d("u", u, n)
    cmd = _as_1d("command", command, n)
    notes: list[str] = []

    def result(
        side: str = "none",
        adv: float | None = None,
        tr: float | None = None,
        td: float | None = None,
        sd: float | None = None,
        yr: float | None = None,
        drift: float | None = None,
    ) -> TurningFigures:
        return TurningFigures(
            L=L,
            advance=_f(adv),
            transfer=_f(tr),
            tactical_diameter=_f(td),
            steady_diameter=_f(sd),
            steady_yaw_rate_deg_s=_f(yr),
            drift_angle_deg=_f(drift),
            side=side,
            notes=tuple(notes),
        )

    i0 = _first_execute(cmd)
    if i0 is None:
        notes.append("no samples" if n == 0 else "command never departs from zero: no execute, no figures")
        return result()

    a = np.unwrap(psi)
    dpsi = a - a[i0]
    after = dpsi[i0:]
    jmax = int(np.argmax(np.abs(after)))
    if after[jmax] == 0.0:
        notes.append("the heading never changes after the execute: no figures")
        return result()
    s = 1.0 if after[jmax] > 0 else -1.0
    side = "starboard" if s > 0 else "port"
    sd_ = s * dpsi

    x0, y0, p0 = x[i0], y[i0], a[i0]
    cos0, sin0 = math.cos(p0), math.sin(p0)

    def frame_at(level_rad: float) -> tuple[float, float] | None:
        """(along, toward-the-turn-side) distances when s*dpsi first reaches level."""
        k = _first_crossing(sd_, level_rad, i0 + 1)
        if k is None:
            return None
        f = _interp_frac(sd_[k - 1], sd_[k], level_rad)
        xp = x[k - 1] + f * (x[k] - x[k - 1]) - x0
        yp = y[k - 1] + f * (y[k] - y[k - 1]) - y0
        along = xp * cos0 + yp * sin0
        lateral = -xp * sin0 + yp * cos0  # positive to starboard of the initial heading
        return along, s * lateral

    reached = math.degrees(float(np.max(sd_[i0:])))
    adv = tr = td = None
    at90 = frame_at(math.pi / 2.0)
    if at90 is not None:
        adv, tr = at90
    else:
        notes.append(f"advance, transfer: the heading change never reaches 90 deg (max {reached:.1f} deg)")
    at180 = frame_at(math.pi)
    if at180 is not None:
        td = at180[1]
    else:
        notes.append(f"tactical diameter: the heading change never reaches 180 deg (max {reached:.1f} deg)")

    # steady part
    sd = yr = drift = None
    idx = np.arange(n)
    candidates = np.flatnonzero((idx >= i0) & (sd_ > math.radians(steady_after)))
    steady: np.ndarray | None = candidates
    if candidates.size < 3:
        k180 = _first_crossing(sd_, math.pi, i0 + 1)
        if k180 is None:
            notes.append(
                f"steady diameter, yaw rate, drift angle: the heading change never "
                f"reaches 180 deg (max {reached:.1f} deg)"
            )
            steady = None
        else:
            m = n - k180
            steady = np.arange(n - int(math.ceil(m / 3.0)), n)
            notes.append(
                f"steady figures: fewer than 3 samples beyond {steady_after:g} deg "
                f"heading change (max {reached:.1f} deg); used the last third of "
                f"the run after 180 deg ({steady.size} samples)"
            )
    if steady is not None:
        yr = abs(math.degrees(float(np.mean(r[steady]))))
        drift = abs(math.degrees(float(np.mean(np.arctan2(v[steady], u[steady])))))
        circle = fit_circle(x[steady], y[steady])
        if circle is None:
            notes.append(
                f"steady diameter: no circle fits the steady track "
                f"({steady.size} samples, collinear or too few)"
            )
        else:
            sd = 2.0 * circle[2]
    return result(side, adv, tr, td, sd, yr, drift)


# ---------------------------------------------------------------------------
# fit figures
# ---------------------------------------------------------------------------


def _nrmse_fit(p: np.ndarray, phat: np.ndarray) -> float:
    if p.size == 0:
        raise InputError("is empty", field="y", allowed="at least one sample")
    scale = max(1.0, float(np.max(np.abs(p))))
    dev = p - p.mean(axis=0)
    if float(np.max(np.ptp(p, axis=0))) <= _CONST_TOL * scale:
        return 100.0 if float(np.max(np.abs(p - phat))) <= _CONST_TOL * scale else 0.0
    return 100.0 * (1.0 - float(np.linalg.norm(p - phat)) / float(np.linalg.norm(dev)))


def fit_percent(y: ArrayLike, yhat: ArrayLike) -> float:
    """MATLAB ``compare`` fit, % = 100 (1 - ||y - yhat|| / ||y - mean(y)||).

    100 is perfect, 0 is as good as predicting the mean, negative is worse.
    When y is constant (max - min <= 1e-12 max(1, max|y|)) the ratio is
    undefined: the result is 100.0 if max|y - yhat| <= 1e-12 max(1, max|y|)
    and 0.0 otherwise.
    """
    y_ = np.asarray(y, dtype=float).ravel()
    yh = np.asarray(yhat, dtype=float).ravel()
    if y_.shape != yh.shape:
        raise InputError(
            f"has {yh.size} samples, y has {y_.size}", field="yhat", allowed="the same length as y"
        )
    if not (np.all(np.isfinite(y_)) and np.all(np.isfinite(yh))):
        raise InputError("contains NaN or inf", field="y/yhat", allowed="finite values")
    return _nrmse_fit(y_, yh)


def track_fit_percent(x: ArrayLike, y: ArrayLike, xhat: ArrayLike, yhat: ArrayLike) -> float:
    """Fit % of a 2-D track: 100 (1 - ||p - phat|| / ||p - mean(p)||).

    p is the N x 2 array of positions (x, y), mean(p) the mean position and
    ||.|| the Frobenius norm; the constant-track rule is that of
    :func:`fit_percent`.
    """
    n = np.asarray(x, dtype=float).size
    arrs = [_as_1d(name, val, n) for name, val in (("x", x), ("y", y), ("xhat", xhat), ("yhat", yhat))]
    p = np.column_stack(arrs[:2])
    phat = np.column_stack(arrs[2:])
    return _nrmse_fit(p, phat)
