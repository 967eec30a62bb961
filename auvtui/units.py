"""Units: each conversion written once (knots, degrees), for every layer to share.

Everything inside auvtui is SI (m, s, rad); sessions, forms and logs may speak knots and
degrees, and convert here on the way in and out.
"""

from __future__ import annotations

import math

from .errors import InputError

#: one knot in m/s (the international nautical mile, 1852 m, per hour)
KNOT = 1852.0 / 3600.0
#: one degree in radians
DEG = math.pi / 180.0
#: one radian in degrees
DEG_PER_RAD = 180.0 / math.pi

#: the names :func:`speed_m_s` reads as knots and as m/s
KNOT_NAMES = ("kn", "knots", "kt")
M_S_NAMES = ("m/s", "mps")


def knots(value_m_s: float) -> float:
    """A speed in m/s, in knots."""
    return float(value_m_s) / KNOT


def speed_m_s(value: float, unit: str = "kn") -> float:
    """A speed in knots or m/s, in m/s."""
    if unit in KNOT_NAMES:
        return float(value) * KNOT
    if unit in M_S_NAMES:
        return float(value)
    raise InputError(f"unknown speed unit {unit!r}", field="speed.unit", allowed="kn, m/s")
