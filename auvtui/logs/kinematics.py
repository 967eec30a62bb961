"""Kinematic consistency of a log: do its channels describe one motion in NED/FRD?

A log in the wrong frame, a channel with the opposite sign or in the wrong unit is often
self-consistent channel by channel but not across channels. Each check integrates what some
channels say another must do and compares it with what that channel did (stretch by stretch,
over every segment; judged only when both move enough and agree in shape, correlation >= 0.9):

* Euler rates against p, q, r: phi_dot = p + tan(theta) (q sin phi + r cos phi),
  theta_dot = q cos phi - r sin phi, psi_dot = (q sin phi + r cos phi) / cos theta. A factor
  near 1/57.3 is deg/s logged as rad/s, near 57.3 an angle in deg, near -1 an opposite sign;
* z_dot against the body velocities and the attitude: z_dot = -u sin theta + v cos theta sin phi
  + w cos theta cos phi (NED z is depth). Near -1: z up (ENU) or theta with the opposite sign;
* the x-y track against psi: (x_dot, y_dot) are the first two rows of R(phi, theta, psi) (u, v,
  w). A track that turns the other way (x and y swapped, or psi or y mirrored), that runs at
  an angle to the heading, or whose length is not the integrated speed's, is refused;
* the depth sign: NED z is depth, positive under water. A z below 0 throughout (-1 m or lower
  in the median) is height (ENU up).

The formulas are :func:`auvtui.data.compat.euler_rates` and :func:`~auvtui.data.compat.ned_velocity`,
which the data-compatibility fit (sensor biases, scale factors and delays) integrates too.

Every failure is one :class:`~auvtui.errors.InputError` line naming the channels (and where
they come from in the file) and the likely cause.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar, cast

import numpy as np

from ..data.compat import euler_rates, ned_velocity
from ..data.order import median
from ..data.record import Record
from ..errors import InputError
from ..units import DEG_PER_RAD

MIN_MOTION_RAD = 0.05  # the angle must move this much (and the rate integrate to it) to judge
MIN_DEPTH_CHANGE_M = 0.5  # z must move this much to judge z_dot
MIN_TRACK_M = 10.0  # the track must be this long to judge it against psi
MIN_CORRELATION = 0.9
TRACK_RESIDUAL = 0.3  # a track fit is good when the residual is below this share of the track
MAX_TRACK_ANGLE_DEG = 30.0  # a current or a magnetic declination turns the track less
MAX_POINTS = 20000  # the fits need no more points than that

_T = TypeVar("_T")


class Coarse:
    """A record seen stretch by stretch (``every`` grid steps; one step for records of up to
    :data:`MAX_POINTS` samples): each channel's mean over a stretch (``rec[name]``, what the
    kinematic formulas are evaluated on) and its change from the record's start at each
    stretch's end (:meth:`change`). Means and formulas are computed once for all checks."""

    def __init__(self, rec: Record) -> None:
        self.rec = rec
        self.every = max(1, rec.n // MAX_POINTS)
        self.m = (rec.n - 1) // self.every  # stretches of `every` steps
        self.n = self.m
        self.dt = rec.dt * self.every
        self._means: dict[str, np.ndarray] = {}
        self._formulas: dict[str, Any] = {}

    def has(self, name: str) -> bool:
        return self.rec.has(name)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._means:
            x = self.rec[name][: self.m * self.every]
            self._means[name] = x if self.every == 1 else x.reshape(self.m, self.every).mean(axis=1)
        return self._means[name]

    def formula(self, fn: Callable[[Coarse], _T]) -> _T:
        """``fn(self)``, computed at the first call (:func:`euler_rates`, :func:`ned_velocity`)."""
        key = fn.__qualname__
        if key not in self._formulas:
            self._formulas[key] = fn(self)
        return cast("_T", self._formulas[key])

    def change(self, name: str) -> np.ndarray:
        x = self.rec[name]
        return x[self.every : self.m * self.every + 1 : self.every] - x[0]


def _pairs(
    views: Sequence[Coarse],
    measured: Callable[[Coarse], np.ndarray],
    rate: Callable[[Coarse], np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """(changes of ``measured`` since each record's start, integrals of ``rate`` over the same
    time), stretch by stretch, every record concatenated; ``rate`` is evaluated on the
    stretches' means (a long record costs no more than MAX_POINTS points)."""
    da, ir = [], []
    for c in views:
        if c.m < 2:
            continue
        da.append(measured(c))
        ir.append(np.cumsum(rate(c)) * c.dt)
    if not da:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(da), np.concatenate(ir)


def _factor(a: np.ndarray, b: np.ndarray, least: float) -> float | None:
    """k in a = k b (least squares) when both move by ``least`` and agree in shape, else None."""
    if a.size < 3 or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return None
    if max(float(np.max(np.abs(a))), float(np.max(np.abs(b)))) < least:
        return None
    if min(float(np.max(np.abs(a))), float(np.max(np.abs(b)))) <= 0:
        return None
    if not (np.std(a) > 0 and np.std(b) > 0):
        return None
    am, bm = a - a.mean(), b - b.mean()
    corr = _dot(am, bm) / math.sqrt(_dot(am, am) * _dot(bm, bm))
    if not abs(corr) >= MIN_CORRELATION:
        return None
    return _dot(a, b) / _dot(b, b)


def _norm(z: np.ndarray) -> float:
    """The 2-norm of complex ``z``, without BLAS (see :func:`_dot`)."""
    return math.sqrt(_dot(z.real, z.real) + _dot(z.imag, z.imag))


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """sum(a b) by numpy's pairwise sum: no BLAS call, whose threads (spinning after each call
    on a busy machine) cost more CPU than these 20,000-point sums."""
    return float(np.add.reduce(a * b))


def check_kinematics(
    records: Sequence[Record],
    where: Mapping[str, str],
    units: Mapping[str, tuple[str, float]],
    frame: str,
    source: str,
) -> None:
    """Every check of the module docstring, in order: Euler rates, depth sign, z_dot, track."""
    views = [Coarse(rec) for rec in records]
    check_rates_against_angles(views, where, units, frame, source)
    if all(rec.has("z") for rec in records):
        check_depth_sign(views, where, frame, source)
        check_depth_rate(views, where, frame, source)
    if all(rec.has("x") and rec.has("y") for rec in records):
        check_track(views, where, units, frame, source)


def _hint(frame: str, before: str = " (", after: str = ")") -> str:
    """`` (for a ROS log give frame: enu-flu)`` unless the log has that frame already."""
    return "" if frame == "enu-flu" else f"{before}for a ROS log give frame: enu-flu{after}"


def check_rates_against_angles(
    views: Sequence[Coarse],
    where: Mapping[str, str],
    units: Mapping[str, tuple[str, float]],
    frame: str,
    source: str,
) -> None:
    """Each Euler angle's change against the integral of its rate from p, q, r (module
    docstring): deg / rad mix-ups and opposite sign conventions."""
    for rate, angle in (("p", "phi"), ("q", "theta"), ("r", "psi")):

        def measured(c: Coarse, angle: str = angle) -> np.ndarray:
            return c.change(angle)

        def predicted(c: Coarse, angle: str = angle) -> np.ndarray:
            return c.formula(euler_rates)[angle]

        a, b = _pairs(views, measured, predicted)
        k = _factor(a, b, MIN_MOTION_RAD)
        if k is None:
            continue
        field = f"{rate} ({where.get(rate, rate)}) and {angle} ({where.get(angle, angle)})"
        allowed = f"{rate} in rad/s integrating to {angle} in rad, same sign convention"
        if 1 / (3 * DEG_PER_RAD) <= k <= 3 / DEG_PER_RAD and units[rate][0] != "deg/s":
            raise InputError(
                f"{angle} changes only {k:.3g} times the integral of {rate}; "
                f"deg/s suspected for {rate}: declare units: {{{rate}: deg/s}}",
                source=source,
                field=field,
                allowed=allowed,
            )
        if DEG_PER_RAD / 3 <= k <= 3 * DEG_PER_RAD and units[angle][0] != "deg":
            raise InputError(
                f"{angle} changes {k:.3g} times the integral of {rate}; deg suspected "
                f"for {angle}: declare units: {{{angle}: deg}}",
                source=source,
                field=field,
                allowed=allowed,
            )
        if -1.5 <= k <= -1 / 1.5:
            frame_hint = _hint(frame) if rate != "p" else ""
            raise InputError(
                f"{angle} turns against {rate} ({angle} changes {k:.3g} times the integral of "
                f"{rate}): a sign convention differs{frame_hint}; flip one with "
                f"scale: {{{rate}: -1}} or scale: {{{angle}: -1}}",
                source=source,
                field=field,
                allowed=allowed,
            )


def check_depth_sign(views: Sequence[Coarse], where: Mapping[str, str], frame: str, source: str) -> None:
    """NED z is depth: a z below 0 throughout, -1 m or lower in the median, is height (up). (A
    simulation starting at z = 0 that rises is not refused: its first sample is 0.)"""
    z = np.concatenate([c.rec["z"] for c in views])
    med = median(z)
    if med < -1.0 and float(np.max(z)) < 0.0:
        raise InputError(
            f"z is negative (median {med:.4g} m) where NED z is depth below the surface: z is "
            f"up{_hint(frame, '; ', ',')} or flip it with scale: {{z: -1}}",
            source=source,
            field=f"z ({where.get('z', 'z')})",
            allowed="z as depth, positive down (NED)",
        )


def check_depth_rate(views: Sequence[Coarse], where: Mapping[str, str], frame: str, source: str) -> None:
    """z_dot against -u sin theta + v cos theta sin phi + w cos theta cos phi."""
    a, b = _pairs(views, lambda c: c.change("z"), lambda c: c.formula(ned_velocity)[2])
    k = _factor(a, b, MIN_DEPTH_CHANGE_M)
    if k is None or not -1.5 <= k <= -1 / 1.5:
        return
    raise InputError(
        f"z changes {k:.3g} times what u, w and theta integrate to: z against the depth rate, "
        f"so z is up, or theta or w has the opposite sign{_hint(frame)}",
        source=source,
        field=f"z ({where.get('z', 'z')}), theta ({where.get('theta', 'theta')}) and w ({where.get('w', 'w')})",
        allowed="z down (depth), theta nose-up positive, w down (NED/FRD)",
    )


def check_track(
    views: Sequence[Coarse],
    where: Mapping[str, str],
    units: Mapping[str, tuple[str, float]],
    frame: str,
    source: str,
) -> None:
    """The x-y track against what u, v and the heading psi integrate to (complex fit)."""

    def horizontal(c: Coarse) -> np.ndarray:
        xd, yd, _ = c.formula(ned_velocity)
        return xd + 1j * yd

    a, b = _pairs(views, lambda c: c.change("x") + 1j * c.change("y"), horizontal)
    if a.size < 3 or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return
    if min(float(np.max(np.abs(a))), float(np.max(np.abs(b)))) < MIN_TRACK_M:
        return
    na = _norm(a)

    def fit(c: np.ndarray) -> tuple[complex, float]:
        k = complex(np.add.reduce(np.conj(c) * a)) / (_dot(c.real, c.real) + _dot(c.imag, c.imag))
        return k, _norm(a - k * c) / na

    k_d, res_d = fit(b)
    k_m, res_m = fit(np.conj(b))
    names = f"x ({where.get('x', 'x')}), y ({where.get('y', 'y')}) and psi ({where.get('psi', 'psi')})"
    if res_m < TRACK_RESIDUAL and res_m < 0.5 * res_d:
        raise InputError(
            "the x-y track turns the other way than the heading psi says: x and y swapped (an "
            f"east-north track{_hint(frame, ': ', '')}), or psi or y with the opposite sign",
            source=source,
            field=names,
            allowed="x north, y east (NED), psi clockwise from north",
        )
    if res_d >= TRACK_RESIDUAL:
        return
    angle = math.degrees(math.atan2(k_d.imag, k_d.real))
    if abs(angle) > MAX_TRACK_ANGLE_DEG:
        raise InputError(
            f"the x-y track runs {angle:+.0f} deg from the heading psi and u, v: psi of another "
            f"reference (an ENU heading is 90 deg - the NED one{_hint(frame, ': ', '')}), or x, y of "
            "another frame",
            source=source,
            field=names,
            allowed="x north, y east (NED), psi clockwise from north",
        )
    size = abs(k_d)
    if not 1 / 3 <= size <= 3:
        raise InputError(
            f"the x-y track is {size:.3g} times as long as u, v and psi integrate to: a unit of "
            f"x, y (declared {units['x'][0]}) or of u (declared {units['u'][0]})",
            source=source,
            field=names,
            allowed="x, y in the declared unit, integrating like u, v",
        )
