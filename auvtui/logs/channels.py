"""The canonical log channels, their units and the plausibility bounds that catch a wrong unit.

Every reader hands over values in the file's own units; :func:`to_si` converts them with the
units the user declared (``units: {r: deg/s}``), and :func:`check_plausible` refuses magnitudes
no AUV reaches and names the unit that was probably meant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import InputError
from ..units import DEG, KNOT

# ---- channel names ----------------------------------------------------------------
TIME = "t"
SURGE = "u"
STATE_CHANNELS = ("v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi")  # Record.states
SURFACE_CHANNELS = ("dr", "ds", "db")  # rudder, stern, bow
ACCEL_CHANNELS = ("v_dot", "w_dot", "p_dot", "q_dot", "r_dot")
PROPELLER = "rpm"  # propeller speed (Record.rpm, rev/min): thrust and roll torque of the model
CANONICAL = (TIME, SURGE) + STATE_CHANNELS + SURFACE_CHANNELS + ACCEL_CHANNELS + (PROPELLER,)
# present in every log (deflections: the surfaces the vehicle has)
REQUIRED = ("t", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi")
OPTIONAL = ("x", "y", "z") + ACCEL_CHANNELS + (PROPELLER,)
# the vehicle's surface name for each deflection channel (auvtui.model.dynamics.SURFACES)
SURFACE_OF = {"dr": "rudder", "ds": "stern_plane", "db": "bow_plane"}

# ---- units --------------------------------------------------------------------------
# kind -> {unit name: factor to SI}; the first name of each kind is the SI unit
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9, "min": 60.0},
    "speed": {
        "m/s": 1.0,
        "cm/s": 1e-2,
        "mm/s": 1e-3,
        "knots": KNOT,
        "km/h": 1.0 / 3.6,
        "ft/s": 0.3048,
    },
    "rate": {"rad/s": 1.0, "deg/s": DEG},
    "angle": {"rad": 1.0, "deg": DEG},
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "km": 1e3, "ft": 0.3048},
    "accel": {"m/s^2": 1.0, "cm/s^2": 1e-2, "g": 9.80665},
    "angular_accel": {"rad/s^2": 1.0, "deg/s^2": DEG},
    # the propeller's speed is held in rev/min (what logs and PythonVehicleSimulator give)
    "shaft_speed": {"rpm": 1.0, "rev/s": 60.0, "hz": 60.0, "rad/s": 60.0 / (2.0 * math.pi)},
}
_ALIASES = {
    "sec": "s",
    "second": "s",
    "seconds": "s",
    "msec": "ms",
    "usec": "us",
    "kn": "knots",
    "kt": "knots",
    "kts": "knots",
    "knot": "knots",
    "m/s2": "m/s^2",
    "m/s**2": "m/s^2",
    "rad/s2": "rad/s^2",
    "deg/s2": "deg/s^2",
    "cm/s2": "cm/s^2",
    "degree": "deg",
    "degrees": "deg",
    "radian": "rad",
    "radians": "rad",
    "degrees/s": "deg/s",
    "deg/sec": "deg/s",
    "rad/sec": "rad/s",
    "kph": "km/h",
    "rev/min": "rpm",
    "rps": "rev/s",
}
KIND: dict[str, str] = {
    "t": "time",
    "u": "speed",
    "v": "speed",
    "w": "speed",
    "p": "rate",
    "q": "rate",
    "r": "rate",
    "phi": "angle",
    "theta": "angle",
    "psi": "angle",
    "dr": "angle",
    "ds": "angle",
    "db": "angle",
    "x": "length",
    "y": "length",
    "z": "length",
    "v_dot": "accel",
    "w_dot": "accel",
    "p_dot": "angular_accel",
    "q_dot": "angular_accel",
    "r_dot": "angular_accel",
    "rpm": "shaft_speed",
}


def si_unit(channel: str) -> str:
    """The SI unit of a canonical channel (what the Record holds)."""
    return next(iter(UNITS[KIND[channel]]))


def unit_factor(channel: str, unit: Any, source: str | None = None) -> tuple[str, float]:
    """(normalised unit name, factor to SI) for ``unit`` declared on ``channel``."""
    kind = KIND[channel]
    allowed = ", ".join(UNITS[kind])
    if not isinstance(unit, str) or not unit.strip():
        raise InputError(
            f"unit must be a unit name, got {unit!r}",
            source=source,
            field=f"units.{channel}",
            allowed=allowed,
        )
    name = unit.strip().lower().replace(" ", "").replace("²", "^2")
    name = _ALIASES.get(name, name)
    if name not in UNITS[kind]:
        other = [k for k, table in UNITS.items() if name in table]
        why = (
            f"'{unit}' is a {other[0].replace('_', ' ')} unit, not a {kind.replace('_', ' ')} unit"
            if other
            else f"unknown unit '{unit}'"
        )
        raise InputError(why, source=source, field=f"units.{channel}", allowed=allowed)
    return name, UNITS[kind][name]


def parse_units(units: Mapping[str, Any] | None, source: str | None = None) -> dict[str, tuple[str, float]]:
    """Every channel's (unit, factor): the declared ones checked, the rest SI."""
    if units is None:
        units = {}
    if not isinstance(units, Mapping):
        raise InputError(
            "units must be a mapping of channel to unit",
            source=source,
            field="units",
            allowed="e.g. {r: deg/s, psi: deg}",
        )
    out = {ch: (si_unit(ch), 1.0) for ch in CANONICAL}
    for ch, unit in units.items():
        if ch not in KIND:
            raise InputError(
                f"unknown channel '{ch}'", source=source, field="units", allowed=", ".join(CANONICAL)
            )
        out[ch] = unit_factor(ch, unit, source)
    return out


def parse_scale(scale: Mapping[str, Any] | None, source: str | None = None) -> dict[str, float]:
    """Multipliers applied after unit conversion (``{dr: -1}``); checked finite and non-zero."""
    if scale is None:
        return {}
    if not isinstance(scale, Mapping):
        raise InputError(
            "scale must be a mapping of channel to factor",
            source=source,
            field="scale",
            allowed="e.g. {dr: -1}",
        )
    out = {}
    for ch, factor in scale.items():
        if ch not in KIND or ch == TIME:
            raise InputError(
                f"unknown channel '{ch}'", source=source, field="scale", allowed=", ".join(CANONICAL[1:])
            )
        if (
            isinstance(factor, bool)
            or not isinstance(factor, (int, float))
            or not math.isfinite(factor)
            or factor == 0
        ):
            raise InputError(
                f"scale must be a finite non-zero number, got {factor!r}",
                source=source,
                field=f"scale.{ch}",
                allowed="e.g. -1, 0.5",
            )
        out[ch] = float(factor)
    return out


def parse_noise(noise: Mapping[str, Any] | None, source: str | None = None) -> dict[str, float]:
    """A log's sensor noise (``{v: 0.01, r: 0.1}``): one standard deviation per channel in the
    unit the channel is logged in (``units:``), checked positive and finite."""
    if noise is None:
        return {}
    if not isinstance(noise, Mapping):
        raise InputError(
            "noise must be a mapping of channel to standard deviation",
            source=source,
            field="noise",
            allowed="e.g. {v: 0.01, w: 0.01, r: 0.1} in the units of the file",
        )
    out = {}
    for ch, sigma in noise.items():
        if ch not in KIND or ch == TIME:
            raise InputError(
                f"unknown channel '{ch}'", source=source, field="noise", allowed=", ".join(CANONICAL[1:])
            )
        if (
            isinstance(sigma, bool)
            or not isinstance(sigma, (int, float))
            or not math.isfinite(sigma)
            or not sigma > 0
        ):
            raise InputError(
                f"noise must be a positive number, got {sigma!r}",
                source=source,
                field=f"noise.{ch}",
                allowed="one standard deviation > 0, in the unit the channel is logged in",
            )
        out[ch] = float(sigma)
    return out


# ---- plausibility ---------------------------------------------------------------------
# largest |value| in SI an AUV log can hold, and the units suspected (largest factor first)
# when it is exceeded.
BOUNDS: dict[str, float] = {
    "u": 15.0,
    "v": 15.0,
    "w": 15.0,  # m/s (29 knots)
    "p": math.pi,
    "q": math.pi,
    "r": math.pi,  # rad/s (180 deg/s)
    "phi": math.pi + 1e-6,
    "theta": math.pi / 2 + 1e-6,
    "dr": 1.0,
    "ds": 1.0,
    "db": 1.0,  # rad (57 deg: no fin goes further)
    "z": 11000.0,
    "v_dot": 50.0,
    "w_dot": 50.0,
    "p_dot": 50.0,
    "q_dot": 50.0,
    "r_dot": 50.0,
    "rpm": 30000.0,  # rev/min: no AUV propeller turns faster
}


#: a value this many times a channel's bound is no sensor reading in any unit (a corrupt
#: record): refused even alone, where a lone spike within it is left to the despiker
CORRUPT_FACTOR = 1e4
#: the same for channels without a bound: positions (m), the unwrapped heading (rad), time
CORRUPT_LIMIT = {"x": 1e8, "y": 1e8, "psi": 1e6, "t": 1e12}


def corrupt_limit(channel: str) -> float:
    """The largest |value| (SI) a channel's sample may hold before it is taken as corrupt."""
    if channel in CORRUPT_LIMIT:
        return CORRUPT_LIMIT[channel]
    return CORRUPT_FACTOR * BOUNDS[channel]


def suspected_unit(channel: str, declared: str, peak: float) -> str | None:
    """The unit of the channel's kind that would bring ``peak`` (in declared units) in bounds."""
    kind = KIND[channel]
    table = UNITS[kind]
    bound = BOUNDS[channel]
    for name, factor in sorted(table.items(), key=lambda kv: -kv[1]):
        if name == declared:
            continue
        si_peak = peak * factor
        if table[declared] > factor and si_peak <= bound:
            return name
    return None


def check_plausible(
    channel: str,
    values_si: np.ndarray,
    declared: str,
    factor: float,
    where: str,
    source: str,
    locate: Any = None,
    extent: float | None = None,
) -> None:
    """Refuse a magnitude no AUV reaches, naming the unit probably meant.

    ``locate(i)`` names sample ``i`` in the file ("line 12", "message 3"), for the message;
    ``extent`` is max |value| when the caller has it (one pass less over the data)."""
    bound = BOUNDS.get(channel)
    if bound is None or values_si.size == 0:
        return
    if extent is None:
        extent = max(abs(float(values_si.max())), abs(float(values_si.min())))
    if extent <= bound:  # max |value|, when the caller knows it already
        return
    size = np.abs(values_si)
    peak = float(np.percentile(size, 99))  # a lone spike is noise (despiking), not a unit
    if peak <= bound:
        return
    k = int(np.argmax(size >= peak))
    unit = si_unit(channel)
    guess = suspected_unit(channel, declared, peak / factor)
    hint = f"; {guess} suspected: declare units: {{{channel}: {guess}}}" if guess else ""
    at = f" at {locate(k)}" if locate is not None else ""
    raise InputError(
        f"|{channel}| reaches {peak:.4g} {unit}{at} (99th percentile; declared {declared}), more "
        f"than an AUV can do{hint}",
        source=source,
        field=f"{channel} ({where})",
        allowed=f"|{channel}| <= {bound:.4g} {unit}",
    )
