"""Physical consistency of a parsed vehicle: its mass, volume, added mass and damping agree in
units with its length.

Called after a vehicle file is parsed (:func:`auvtui.sessions.files.load_vehicle`), on the
prime :class:`~auvtui.model.vehicle.Vehicle` and the file's own ``geometry`` mapping. Each
refusal is one :class:`~auvtui.errors.InputError` naming the field, the figure it gives and
what is plausible, and says when the unit convention is the likely cause: a file labelled
``units: SI`` whose numbers are prime (every coefficient and added-mass term then converts to
about 1e-5 of its true prime value) is refused here, where it used to load and identify with
VIFs of 1e12.

The rules (every bundled vehicle and the reference models npsauv2, remus100, the MSS DSRV
and the Mariner ship pass them with margin):

* density against the water: with ``geometry.volume`` (m^3) the displaced volume, or with
  ``geometry.D`` (m) the enclosing cylinder pi/4 D^2 L, mass / (rho V) from 0.4 to 1.6
  (a hull fills 50 % to 100 % of its cylinder and floats near neutral);
* the sway and heave added mass (Y_vdot, Z_wdot) from 5 % to 10x the mass, the yaw and pitch
  added inertia (N_rdot, M_qdot) from 2 % to 10x the inertia: a body accelerates the water it
  displaces (a slender body about its own mass);
* the linear damping Y_v, Z_w (force per velocity, 1/L) from 1e-3 to 1e3 times m' and N_r,
  M_q from 1e-3 to 1e3 times I': a unit mix-up is five orders of magnitude off, a real hull
  never so.

The mass and the radii of gyration against the length are checked where they are parsed
(:func:`auvtui.model.vehicle.vehicle_from_dict`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ..errors import InputError
from .vehicle import Vehicle

DENSITY_RANGE = (0.4, 1.6)  # mass / (rho V)
ADDED_MASS_RANGE = (0.05, 10.0)  # |Y_vdot|, |Z_wdot| over m'
ADDED_INERTIA_RANGE = (0.02, 10.0)  # |N_rdot| over Iz', |M_qdot| over Iy'
DAMPING_RANGE = (1e-3, 1e3)  # |Y_v|, |Z_w| over m'; |N_r|, |M_q| over I'

#: (term, block of the file, the inertia it is compared with, its name, range)
_RATIOS: tuple[tuple[str, str, str, str, tuple[float, float]], ...] = (
    ("Y_vdot", "added_mass", "m", "mass", ADDED_MASS_RANGE),
    ("Z_wdot", "added_mass", "m", "mass", ADDED_MASS_RANGE),
    ("N_rdot", "added_mass", "Iz", "Iz", ADDED_INERTIA_RANGE),
    ("M_qdot", "added_mass", "Iy", "Iy", ADDED_INERTIA_RANGE),
    ("Y_v", "coefficients", "m", "mass", DAMPING_RANGE),
    ("Z_w", "coefficients", "m", "mass", DAMPING_RANGE),
    ("N_r", "coefficients", "Iz", "Iz", DAMPING_RANGE),
    ("M_q", "coefficients", "Iy", "Iy", DAMPING_RANGE),
)


def _unit_hint(units: str | None, ratio: float) -> str:
    if units == "SI" and ratio < 1.0:
        return "; the numbers look prime: is the file's units: SI right?"
    if units == "prime" and ratio > 1.0:
        return "; the numbers look SI: is the file's units: prime right?"
    return ""


def displaced_volume(vehicle: Vehicle, geometry: Mapping[str, Any]) -> tuple[float, str] | None:
    """(V in m^3, the field it comes from): ``volume`` as given, or the cylinder of ``D``
    over the length; None when the file gives neither."""
    if "volume" in geometry:
        return _positive(geometry["volume"], "geometry.volume", "m^3"), "geometry.volume"
    if "D" in geometry:
        D = _positive(geometry["D"], "geometry.D", "m")
        if D > vehicle.L:
            raise InputError(
                f"a diameter of {D:g} m is more than the length {vehicle.L:g} m",
                field="geometry.D",
                allowed="the hull's largest diameter, less than L (is it in mm?)",
            )
        return math.pi / 4.0 * D * D * vehicle.L, "geometry.D"
    return None


def _positive(value: Any, where: str, unit: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value <= 0
    ):
        raise InputError(f"expected a positive number, got {value!r}", field=where, allowed=f"{unit} > 0")
    return float(value)


def check_vehicle_physics(
    vehicle: Vehicle, geometry: Mapping[str, Any] | None = None, units: str | None = None
) -> Vehicle:
    """Refuse a vehicle whose mass, volume, added mass or damping disagree with its length
    (the rules of this module); returns the vehicle. ``geometry`` is the file's mapping
    (for ``D`` and ``volume``), ``units`` its label (for the hint)."""
    geometry = geometry or {}
    volume = displaced_volume(vehicle, geometry)
    if volume is not None:
        V, where = volume
        ratio = vehicle.mass_kg / (vehicle.rho * V)
        if not DENSITY_RANGE[0] <= ratio <= DENSITY_RANGE[1]:
            what = "its volume" if where.endswith("volume") else f"the cylinder of D and L ({V:.4g} m^3)"
            raise InputError(
                f"a mass of {vehicle.mass_kg:.4g} kg in {what} is {ratio:.3g} times the water it "
                "displaces; an underwater vehicle floats near neutral",
                field=where,
                allowed=f"mass / (rho V) from {DENSITY_RANGE[0]:g} to {DENSITY_RANGE[1]:g}"
                + (" (is the unit convention right?)" if ratio < 1e-2 or ratio > 1e2 else ""),
            )
    inertia = {"m": vehicle.m, "Iy": vehicle.Iy, "Iz": vehicle.Iz}
    for term, block, base, base_name, (lo, hi) in _RATIOS:
        table = vehicle.added_mass if block == "added_mass" else vehicle.coefficients
        value = float(table.get(term, 0.0))
        if value == 0.0:  # not given: nothing to compare
            continue
        ratio = abs(value) / inertia[base]
        if lo <= ratio <= hi:
            continue
        kind = "added mass" if block == "added_mass" and base == "m" else "added inertia"
        kind = kind if block == "added_mass" else "damping"
        raise InputError(
            f"{term}' = {value:.3g} is {ratio:.3g} times the vehicle's {base_name}' "
            f"({inertia[base]:.3g}); a hull's {kind} is {lo:g} to {hi:g} times it" + _unit_hint(units, ratio),
            field=f"{block}.{term}",
            allowed=f"|{term}'| / {base_name}' from {lo:g} to {hi:g} in prime units",
        )
    return vehicle
