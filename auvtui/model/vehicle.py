"""The vehicle: its type, its prime/SI conversions and the check of a parsed vehicle file.

This module does no file I/O (reading and writing vehicle files is
:mod:`auvtui.sessions.files`). A vehicle file (``models/*.yaml``) holds the geometry, the unit convention,
the control limits, the added-mass terms and a flat ``coefficients:`` mapping
of the hydrodynamic terms of :mod:`auvtui.model.dynamics` (names as in the
reference-model README: ``Y_v``, ``N_vr``, ...).

Prime convention (SNAME / Gertler-Hagen): force = 0.5 rho L^(2+k) C' x
(velocity product), moment = 0.5 rho L^(3+k) C' x (velocity product), where k
is the number of angular rates in the product (u^2 and u^2 delta count 0).
Added mass: force per linear acceleration 0.5 rho L^3, force per angular
acceleration and moment per linear acceleration 0.5 rho L^4, moment per
angular acceleration 0.5 rho L^5. m' = m / (0.5 rho L^3), I' = I / (0.5 rho L^5).
A file with ``units: SI`` is converted to prime on loading with exactly these
factors (:func:`prime_scale`).

Every problem in a vehicle file raises :class:`~auvtui.errors.InputError` whose
text is one line naming the field (:func:`auvtui.sessions.files.load_vehicle` adds the file
and line).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .. import checks
from ..errors import InputError
from ..fields import REQUIRED, Check, Field, check_mapping
from .dynamics import (
    ADDED_MASS,
    ADDED_MASS_BY_NAME,
    ALL_ADDED_MASS,
    ALL_TERMS,
    CONSTANT_TERMS,
    DOFS,
    DOFS6,
    EXTRA_TERMS,
    N_TERMS,
    SURFACES,
    SURGE_ADDED_MASS_NAMES,
    TERM_BY_NAME,
    TERMS,
    KernelParams,
)

UNITS = ("prime", "SI")
# (SI name, prime name): exactly one of each pair must be given
_GEOMETRY_PAIRS = (("mass", "m_prime"), ("Ix", "Ix_prime"), ("Iy", "Iy_prime"), ("Iz", "Iz_prime"))


@dataclass(frozen=True)
class SurfaceLimits:
    """Limits of one control surface: deflection, rate, servo time constant."""

    max_deg: float
    rate_deg_s: float
    time_constant_s: float


@dataclass(frozen=True)
class Vehicle:
    """A vehicle in prime units. ``coefficients`` and ``added_mass`` hold every
    registered name (absent ones are 0.0).

    ``h`` (m) is the metacentric height z_G - z_B of the restoring moments; ``z_G`` (m,
    default 0) the depth of the centre of gravity below the body origin in the
    rigid-body terms and the mass matrix (Fossen's M_RB and C_RB with r_G = (0, 0, z_G));
    ``Ix``, ``Iy``, ``Iz`` are about the body origin."""

    name: str
    L: float
    rho: float
    g: float
    h: float
    m: float
    Ix: float
    Iy: float
    Iz: float
    coefficients: Mapping[str, float]
    added_mass: Mapping[str, float]
    limits: Mapping[str, SurfaceLimits]
    design_speed: float
    description: str = ""
    z_G: float = 0.0  # m, centre of gravity below the body origin (Fossen r_G = (0, 0, z_G))
    # the strip cross-flow integrals run over stations -e L/2 .. e L/2 (e = 1: the hull length;
    # the equation error estimates e when it fits the strip_cross_flow terms)
    cross_flow_extent: float = 1.0
    notes: str = ""
    sources: tuple = ()
    source: str = "<memory>"
    given: frozenset = field(default_factory=frozenset)

    # ---- derived quantities -------------------------------------------------
    @property
    def zg_prime(self) -> float:
        """z_G / L: the centre of gravity below the body origin, prime."""
        return self.z_G / self.L

    def scale(self, n: int) -> float:
        """0.5 rho L^n: the factor from prime to SI for a term of L-power n."""
        return 0.5 * self.rho * self.L**n

    @property
    def mass_kg(self) -> float:
        return self.m * self.scale(3)

    def with_coefficients(self, updates: Mapping[str, float], *, name: str | None = None) -> Vehicle:
        """A copy with some prime coefficients (or added-mass terms) replaced."""
        coefs = dict(self.coefficients)
        added = dict(self.added_mass)
        geometry: dict[str, float] = {}
        for key, value in updates.items():
            if key in TERM_BY_NAME:
                coefs[key] = float(value)
            elif key in ADDED_MASS_BY_NAME:
                added[key] = float(value)
            elif key == CROSS_FLOW_EXTENT:  # estimated with the strip cross-flow terms
                geometry[key] = checks.number(
                    value, key, lo=EXTENT_RANGE[0], hi=EXTENT_RANGE[1], allowed=EXTENT_ALLOWED
                )
                continue
            elif key in PHYSICAL:  # h, z_G: a refinement may free them
                geometry[key] = float(value)
                if not abs(float(value)) <= 0.5 * self.L:
                    raise InputError(
                        f"{float(value):.4g} m is beyond the hull",
                        field=key,
                        allowed=f"within +-L/2 = +-{0.5 * self.L:g} m",
                    )
                continue
            else:
                raise InputError("unknown coefficient name", field=key, allowed=", ".join(TERM_BY_NAME))
            if not math.isfinite(float(value)):
                raise InputError("must be finite", field=key, allowed="a finite number")
            _check_coefficient_size(float(value), key)
        out = replace(
            self,
            coefficients=coefs,
            added_mass=added,
            name=name or self.name,
            given=self.given | frozenset(updates),
            h=geometry.get("h", self.h),
            z_G=geometry.get("z_G", self.z_G),
            cross_flow_extent=geometry.get(CROSS_FLOW_EXTENT, self.cross_flow_extent),
        )
        if any(k in ADDED_MASS_BY_NAME or k == "z_G" for k in updates):
            _check_mass_matrix(out)
        return out

    def surface_can_move(self, surface: str) -> bool:
        return self.limits[surface].max_deg > 0.0

    # ---- saving ---------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The vehicle as a prime vehicle file (a mapping ``yaml.safe_dump`` can write)."""
        out: dict[str, Any] = {"name": self.name}
        if self.description:
            out["description"] = self.description
        if self.sources:
            out["sources"] = [dict(s) if isinstance(s, Mapping) else s for s in self.sources]
        if self.notes:
            out["notes"] = self.notes
        out["units"] = "prime"
        out["geometry"] = {
            "L": self.L,
            "rho": self.rho,
            "g": self.g,
            "m_prime": self.m,
            "Ix_prime": self.Ix,
            "Iy_prime": self.Iy,
            "Iz_prime": self.Iz,
            "h": self.h,
        }
        if self.z_G:
            out["geometry"]["z_G"] = self.z_G
        if self.cross_flow_extent != 1.0:
            out["geometry"][CROSS_FLOW_EXTENT] = self.cross_flow_extent
        out["design_speed_m_s"] = self.design_speed
        out["control_limits"] = {
            s: {"max_deg": lim.max_deg, "rate_deg_s": lim.rate_deg_s, "time_constant_s": lim.time_constant_s}
            for s, lim in self.limits.items()
        }
        # the surge equation's X_udot (like every optional term below) is written when used,
        # so files without them stay alike
        out["added_mass"] = {
            a.name: float(self.added_mass[a.name])
            for a in ALL_ADDED_MASS
            if a.name not in SURGE_ADDED_MASS_NAMES or self.added_mass.get(a.name, 0.0) != 0.0
        }
        out["coefficients"] = {t.name: float(self.coefficients[t.name]) for t in TERMS}
        for t in CONSTANT_TERMS + EXTRA_TERMS:
            if self.coefficients.get(t.name, 0.0) != 0.0:
                out["coefficients"][t.name] = float(self.coefficients[t.name])
        return out


#: the extent of the strip cross-flow integrals over L (:attr:`Vehicle.cross_flow_extent`): the
#: name a model's values give it, and its range
CROSS_FLOW_EXTENT = "cross_flow_extent"
EXTENT_RANGE = (0.25, 4.0)
EXTENT_ALLOWED = "0.25 to 4 (a fraction of L)"


#: the physical parameters an output-error fit can free besides the coefficients and the
#: added mass: the metacentric height h (m) and the centre of gravity's depth z_G (m)
PHYSICAL = ("h", "z_G")


def physical_value(vehicle: Vehicle, values: Mapping[str, float]) -> Vehicle:
    """A copy of ``vehicle`` with physical parameters (:data:`PHYSICAL`) and added-mass terms
    (prime) replaced; the mass matrix is not checked (a fit may try any value: a mass matrix
    that cannot be inverted raises numpy's LinAlgError where it is used)."""
    geometry = {k: float(v) for k, v in values.items() if k in PHYSICAL}
    added = dict(vehicle.added_mass)
    for k, v in values.items():
        if k in ADDED_MASS_BY_NAME:
            added[k] = float(v)
        elif k not in PHYSICAL:
            raise InputError(
                "unknown parameter name", field=k, allowed=", ".join(PHYSICAL + tuple(ADDED_MASS_BY_NAME))
            )
    return replace(
        vehicle, added_mass=added, h=geometry.get("h", vehicle.h), z_G=geometry.get("z_G", vehicle.z_G)
    )


# ---- conversion ----------------------------------------------------------------


def prime_scale(name: str, rho: float, L: float) -> float:
    """0.5 rho L^n for coefficient or added-mass ``name``: SI value = prime value x this."""
    if name in TERM_BY_NAME:
        n = TERM_BY_NAME[name].length_power
    elif name in ADDED_MASS_BY_NAME:
        n = ADDED_MASS_BY_NAME[name].length_power
    elif name == "mass":
        n = 3
    elif name in ("Ix", "Iy", "Iz"):
        n = 5
    else:
        raise InputError("unknown coefficient name", field=name)
    return 0.5 * rho * L**n


# ---- Eq. (1) and the SI kernel arrays ----------------------------------------------


def mass_matrix_prime(vehicle: Vehicle) -> np.ndarray:
    """Eq. (1) mass matrix in prime units (rows Y, Z, K, M, N; columns v..r dots).

    Prime units make every entry comparable: the matrix of dimensional
    accelerations scaled v_dot L/U^2, p_dot L^2/U^2 maps to prime forces."""
    M = np.diag([vehicle.m, vehicle.m, vehicle.Ix, vehicle.Iy, vehicle.Iz]).astype(float)
    # Fossen's M_RB with r_G = (0, 0, z_G): -m z_G at (Y, p_dot) and (K, v_dot)
    M[0, 2] -= vehicle.m * vehicle.zg_prime
    M[2, 0] -= vehicle.m * vehicle.zg_prime
    for a in ADDED_MASS:
        M[a.row, a.col] -= vehicle.added_mass[a.name]
    return M


def mass_matrix_si(vehicle: Vehicle) -> np.ndarray:
    """Eq. (1) mass matrix in SI."""
    M = np.diag(
        [
            vehicle.mass_kg,
            vehicle.mass_kg,
            vehicle.Ix * vehicle.scale(5),
            vehicle.Iy * vehicle.scale(5),
            vehicle.Iz * vehicle.scale(5),
        ]
    )
    M[0, 2] -= vehicle.mass_kg * vehicle.z_G
    M[2, 0] -= vehicle.mass_kg * vehicle.z_G
    for a in ADDED_MASS:
        M[a.row, a.col] -= vehicle.added_mass[a.name] * vehicle.scale(a.length_power)
    return M


def mass_matrix6(vehicle: Vehicle, prime: bool = True) -> np.ndarray:
    """The 6-DOF Eq. (1) mass matrix, rows and columns Y, Z, K, M, N, X (the 5x5 of
    :func:`mass_matrix_prime` / :func:`mass_matrix_si` first): the surge row and column add
    m - X_udot and Fossen's m z_G coupling of surge and pitch (X row at q_dot, M row at
    u_dot)."""
    M5 = mass_matrix_prime(vehicle) if prime else mass_matrix_si(vehicle)
    M = np.zeros((6, 6))
    M[:5, :5] = M5
    m = vehicle.m if prime else vehicle.mass_kg
    mzg = m * (vehicle.zg_prime if prime else vehicle.z_G)
    x_udot = vehicle.added_mass.get("X_udot", 0.0) * (1.0 if prime else vehicle.scale(3))
    M[5, 5] = m - x_udot
    M[5, 3] += mzg
    M[3, 5] += mzg
    return M


def coefficient_matrix_si(vehicle: Vehicle) -> np.ndarray:
    """(6, N_TERMS) SI coefficients, rows Y, Z, K, M, N, X (zeros outside a term's own row)."""
    C = np.zeros((len(DOFS6), N_TERMS))
    for t in ALL_TERMS:
        C[DOFS6.index(t.dof), t.index] = vehicle.coefficients[t.name] * vehicle.scale(t.length_power)
    return C


def uses_extra_terms(vehicle: Vehicle) -> bool:
    """Whether a term of :data:`~auvtui.model.dynamics.EXTRA_TERMS` in one of the five seed
    equations is non-zero (the kernels then add them)."""
    return any(vehicle.coefficients.get(t.name, 0.0) != 0.0 for t in EXTRA_TERMS if t.dof in DOFS)


def kernel_params(vehicle: Vehicle, speed: float) -> KernelParams:
    """Convert a prime vehicle at surge speed ``speed`` (m/s) to SI kernel arrays."""
    s5 = vehicle.scale(5)
    m = vehicle.mass_kg
    phys = np.array(
        [
            speed,
            m,
            vehicle.Ix * s5,
            vehicle.Iy * s5,
            vehicle.Iz * s5,
            m * vehicle.g * vehicle.h,
            vehicle.L,
            m * vehicle.z_G,
            math.sqrt(vehicle.g * vehicle.L),
            1.0 if uses_extra_terms(vehicle) else 0.0,
            vehicle.cross_flow_extent * vehicle.L,
        ]
    )
    servo = np.array(
        [
            [
                np.radians(vehicle.limits[s].max_deg),
                np.radians(vehicle.limits[s].rate_deg_s),
                vehicle.limits[s].time_constant_s,
            ]
            for s in SURFACES
        ]
    )
    return KernelParams(
        coefficient_matrix_si(vehicle),
        np.linalg.inv(mass_matrix_si(vehicle)),
        phys,
        servo,
        np.linalg.inv(mass_matrix6(vehicle, prime=False)),
    )


M_PRIME_RANGE = (1e-3, 0.5)  # m / (0.5 rho L^3) of a slender hull
GYRATION_RANGE = (0.003, 0.6)  # radius of gyration / L
# servo rate and first-order time constant: beyond these the actuator model under- or overflows
SERVO_RANGES = {"rate_deg_s": (0.1, 1000.0, "deg/s"), "time_constant_s": (1e-3, 10.0, "s")}
MAX_PRIME = 10.0  # no published prime coefficient comes near this


def plausible_prime(value: float) -> bool:
    """Whether an identified prime value can go into a model: finite and |value| <= MAX_PRIME."""
    return math.isfinite(value) and abs(value) <= MAX_PRIME


def _check_coefficient_size(value: float, field_name: str) -> None:
    if abs(value) > MAX_PRIME:
        raise InputError(
            f"{value:.4g} in prime units is implausibly large",
            field=field_name,
            allowed=f"|value| <= {MAX_PRIME:g} in prime units (is the unit convention right?)",
        )


def _check_name(value: Any, where: str, done: Mapping[str, Any]) -> str:
    if not isinstance(value, str) or not value.strip():
        raise InputError("expected a non-empty name", field=where, allowed="a string")
    return value.strip()


def _check_units(value: Any, where: str, done: Mapping[str, Any]) -> str:
    if value not in UNITS:
        raise InputError(
            f"unknown unit convention {checks.shown(value)}", field=where, allowed=" or ".join(UNITS)
        )
    return str(value)


def _within_half_length(what: str) -> Check:
    """The check of a depth (m) within +-L/2 of the vehicle's length L, checked before it."""

    def check(value: Any, where: str, done: Mapping[str, Any]) -> float:
        L = done["L"]
        return checks.number(
            value, where, lo=-0.5 * L, hi=0.5 * L, allowed=f"a {what} within +-L/2 = +-{0.5 * L:g} m"
        )

    return check


def _inertia_primes(geo: Mapping[str, Any], rho: float, L: float) -> dict[str, float]:
    """m', Ix', Iy', Iz' from exactly one of the SI and the prime form of each, plausible
    for a vehicle of length L: a slender hull displaces (and weighs) m' = 1e-3..0.5 (npsauv2
    0.071, remus100 0.025); its radii of gyration are 0.3 % to 60 % of L. A prime file
    relabelled SI (a 5.3 m vehicle of 71 g) fails here."""
    inertial = {}
    for si_key, prime_key in _GEOMETRY_PAIRS:
        have = [k for k in (si_key, prime_key) if geo[k] is not None]
        if len(have) != 1:
            raise InputError(
                "missing field" if not have else "both forms given",
                field=f"geometry.{prime_key}",
                allowed=f"exactly one of {si_key} (SI) or {prime_key} (prime)",
            )
        key = have[0]
        prime = geo[key] if key == prime_key else geo[key] / prime_scale(si_key, rho, L)
        if not 1e-7 <= prime <= 10.0:
            raise InputError(
                f"{prime:.3g} in prime units is not a plausible {si_key}",
                field=f"geometry.{key}",
                allowed="1e-7 to 10 in prime units (is the unit convention right?)",
            )
        inertial[si_key] = prime
    m_prime = inertial["mass"]
    if not M_PRIME_RANGE[0] <= m_prime <= M_PRIME_RANGE[1]:
        kg = m_prime * prime_scale("mass", rho, L)
        raise InputError(
            f"a mass of {kg:.4g} kg (m' = {m_prime:.3g}) is not plausible for a {L:g} m vehicle",
            field="geometry.mass" if geo["mass"] is not None else "geometry.m_prime",
            allowed=f"m' = mass / (0.5 rho L^3) from {M_PRIME_RANGE[0]:g} to "
            f"{M_PRIME_RANGE[1]:g} (is the unit convention right?)",
        )
    for si_key, prime_key in _GEOMETRY_PAIRS[1:]:
        k_over_L = math.sqrt(inertial[si_key] / m_prime)
        if not GYRATION_RANGE[0] <= k_over_L <= GYRATION_RANGE[1]:
            raise InputError(
                f"{si_key} gives a radius of gyration of {100 * k_over_L:.3g} % of L, not plausible",
                field=f"geometry.{si_key if geo[si_key] is not None else prime_key}",
                allowed=f"sqrt({si_key} / mass) from {100 * GYRATION_RANGE[0]:g} % to "
                f"{100 * GYRATION_RANGE[1]:g} % of L (is the unit convention right?)",
            )
    return inertial


def _check_geometry(value: Any, where: str, done: Mapping[str, Any]) -> dict[str, Any]:
    geo = check_mapping(GEOMETRY_FIELDS, checks.mapping(value, where), where)
    return {**geo, **_inertia_primes(geo, geo["rho"], geo["L"])}


def _check_surface(value: Any, where: str, done: Mapping[str, Any]) -> SurfaceLimits:
    vals = check_mapping(SURFACE_FIELDS, checks.mapping(value, where), where)
    if vals["max_deg"] > 60:
        raise InputError(
            f"{vals['max_deg']:g} deg is beyond any fin", field=f"{where}.max_deg", allowed="0 to 60 deg"
        )
    return SurfaceLimits(**vals)


def _check_limits(value: Any, where: str, done: Mapping[str, Any]) -> dict[str, SurfaceLimits]:
    return check_mapping(LIMIT_FIELDS, checks.mapping(value, where), where)


def _coefficient_block(registry: Mapping[str, Any]) -> Check:
    """The check of ``added_mass`` or ``coefficients``: name: value (prime, or SI converted
    with the geometry); returns (every name's prime value, the names given)."""

    def check(value: Any, where: str, done: Mapping[str, Any]) -> tuple[dict[str, float], set[str]]:
        block = checks.mapping({} if value is None else value, where)
        rho, L = done["geometry"]["rho"], done["geometry"]["L"]
        out = {k: 0.0 for k in registry}
        for key, v in block.items():
            if key not in registry:
                raise InputError(
                    "unknown coefficient name", field=f"{where}.{key}", allowed=", ".join(registry)
                )
            x = checks.number(v, f"{where}.{key}")
            out[key] = x if done["units"] == "prime" else x / prime_scale(key, rho, L)
            _check_coefficient_size(out[key], f"{where}.{key}")
        return out, set(block)

    return check


def _check_sources(value: Any, where: str, done: Mapping[str, Any]) -> tuple[Any, ...]:
    if not isinstance(value, list):
        raise InputError("expected a list", field=where, allowed="a list of citations")
    for k, entry in enumerate(value):
        # the identified model copies the sources: text only (a .nan here was written back)
        ok = isinstance(entry, str) or (
            isinstance(entry, Mapping)
            and all(isinstance(key, str) and isinstance(text, str) for key, text in entry.items())
        )
        if not ok:
            raise InputError(
                f"expected a citation, got {checks.describe(entry)}",
                field=f"{where}[{k}]",
                allowed="text, or a mapping of text such as {citation: ..., role: ...}",
            )
    return tuple(value)


def _check_text(value: Any, where: str, done: Mapping[str, Any]) -> str:
    if not isinstance(value, str):
        raise InputError(f"expected text, got {type(value).__name__}", field=where, allowed="a string")
    return value.strip()


# fmt: off
#: ``geometry:`` of a vehicle file (exactly one of the SI and the prime form of the mass and
#: of each moment of inertia; the keys' order is that of the error messages)
GEOMETRY_FIELDS: tuple[Field, ...] = (
    Field("L", "number", default=REQUIRED, lo=0.1, hi=500.0, allowed="a length of 0.1 to 500 m", unit="m",
          help="the length (the prime system's reference length)"),
    Field("rho", "number", default=REQUIRED, lo=500.0, hi=2000.0, allowed="a density of 500 to 2000 kg/m^3",
          unit="kg/m^3", help="the water density"),
    Field("h", default=REQUIRED, check=_within_half_length("metacentric height"), unit="m",
          help="the metacentric height z_G - z_B of the restoring moments"),
    Field("g", "number", default=9.81, lo=1.0, hi=30.0, allowed="1 to 30 m/s^2", unit="m/s^2",
          help="the gravity"),
    Field("z_G", default=0.0, check=_within_half_length("centre-of-gravity depth"), unit="m",
          help="the centre of gravity below the body origin"),
    Field("cross_flow_extent", "number", default=1.0, lo=0.25, hi=4.0, allowed="0.25 to 4 (a fraction of L)",
          help="the stations of the strip cross-flow terms, -e L/2 .. e L/2, as e (1: the hull length)"),
    Field("mass", "number", lo=0.0, lo_open=True, unit="kg", help="the mass (SI files)"),
    Field("m_prime", "number", lo=0.0, lo_open=True, help="the mass m / (0.5 rho L^3) (prime files)"),
    Field("Ix", "number", lo=0.0, lo_open=True, unit="kg m^2", help="the roll moment of inertia (SI files)"),
    Field("Ix_prime", "number", lo=0.0, lo_open=True, help="Ix / (0.5 rho L^5) (prime files)"),
    Field("Iy", "number", lo=0.0, lo_open=True, unit="kg m^2", help="the pitch moment of inertia (SI files)"),
    Field("Iy_prime", "number", lo=0.0, lo_open=True, help="Iy / (0.5 rho L^5) (prime files)"),
    Field("Iz", "number", lo=0.0, lo_open=True, unit="kg m^2", help="the yaw moment of inertia (SI files)"),
    Field("Iz_prime", "number", lo=0.0, lo_open=True, help="Iz / (0.5 rho L^5) (prime files)"),
    # read by auvtui.model.plausibility: the vehicle's density against the water
    Field("D", "number", lo=0.0, lo_open=True, unit="m", help="the hull's largest diameter (optional)"),
    Field("volume", "number", lo=0.0, lo_open=True, unit="m^3", help="the displaced volume (optional)"),
)
#: one surface of ``control_limits:`` (servo rate and first-order time constant: beyond
#: SERVO_RANGES the actuator model under- or overflows)
SURFACE_FIELDS: tuple[Field, ...] = (
    Field("max_deg", "number", default=REQUIRED, lo=0.0, unit="deg",
          help="the largest deflection, 0 to 60 (0: the vehicle has no such surface)"),
    Field("rate_deg_s", "number", default=REQUIRED, lo=SERVO_RANGES["rate_deg_s"][0],
          hi=SERVO_RANGES["rate_deg_s"][1],
          allowed="{:g} to {:g} {}".format(*SERVO_RANGES["rate_deg_s"]), unit="deg/s", help="the servo rate"),
    Field("time_constant_s", "number", default=REQUIRED, lo=SERVO_RANGES["time_constant_s"][0],
          hi=SERVO_RANGES["time_constant_s"][1],
          allowed="{:g} to {:g} {}".format(*SERVO_RANGES["time_constant_s"]), unit="s",
          help="the servo's first-order time constant"),
)
#: ``control_limits:``: every surface
LIMIT_FIELDS: tuple[Field, ...] = tuple(
    Field(s, default=REQUIRED, check=_check_surface,
          missing="max_deg, rate_deg_s, time_constant_s (max_deg 0 = no such surface)",
          help=f"the limits of the {s.replace('_', ' ')}")
    for s in SURFACES
)
#: A vehicle file's top-level keys. A new key is one line here (and its use in
#: :func:`vehicle_from_dict`): its check, its error and the file's key list follow.
VEHICLE_FIELDS: tuple[Field, ...] = (
    Field("name", default=REQUIRED, check=_check_name, help="the vehicle's name"),
    Field("units", default=REQUIRED, check=_check_units, choices=UNITS,
          help="prime (SNAME) or SI: SI files are converted on loading"),
    Field("geometry", default=REQUIRED, check=_check_geometry, help="length, density, mass, inertia, h"),
    Field("design_speed_m_s", "number", default=REQUIRED, lo=0.0, lo_open=True, unit="m/s",
          help="the speed the coefficients were measured at"),
    Field("control_limits", default=REQUIRED, check=_check_limits, help="every surface's limits"),
    Field("added_mass", default=REQUIRED, check=_coefficient_block(ADDED_MASS_BY_NAME),
          help="the added-mass terms of Eq. (1); omitted: 0"),
    Field("coefficients", default=REQUIRED, check=_coefficient_block(TERM_BY_NAME),
          help="the hydrodynamic terms of the model; omitted: 0"),
    Field("description", default="", nullable=True, check=_check_text, help="what the vehicle is"),
    Field("sources", default=(), nullable=True, check=_check_sources, help="citations: text or mappings of text"),
    Field("notes", default="", nullable=True, check=_check_text, help="what the file derives itself"),
)
# fmt: on


def vehicle_from_dict(data: Any, source: str = "<memory>") -> Vehicle:
    """Validate a parsed vehicle file (:data:`VEHICLE_FIELDS`) and build a prime :class:`Vehicle`."""
    v = check_mapping(VEHICLE_FIELDS, checks.mapping(data, "(top level)"))
    geo = v["geometry"]
    coefficients, given_c = v["coefficients"]
    added_mass, given_a = v["added_mass"]
    vehicle = Vehicle(
        name=v["name"],
        L=geo["L"],
        rho=geo["rho"],
        g=geo["g"],
        h=geo["h"],
        z_G=geo["z_G"],
        cross_flow_extent=geo["cross_flow_extent"],
        m=geo["mass"],
        Ix=geo["Ix"],
        Iy=geo["Iy"],
        Iz=geo["Iz"],
        coefficients=coefficients,
        added_mass=added_mass,
        limits=v["control_limits"],
        design_speed=v["design_speed_m_s"],
        description=v["description"] or "",
        notes=v["notes"] or "",
        sources=v["sources"] or (),
        source=source,
        given=frozenset(given_c | given_a),
    )
    _check_mass_matrix(vehicle)
    return vehicle


def _check_mass_matrix(vehicle: Vehicle) -> None:
    """The rigid-body plus added mass matrix of Eq. (1) must be positive definite: each
    DOF's inertia positive, and the coupling terms no larger than the inertias allow."""
    M = mass_matrix_prime(vehicle)
    names: tuple[str, ...] = ("m - Y_vdot", "m - Z_wdot", "Ix - K_pdot", "Iy - M_qdot", "Iz - N_rdot")
    if vehicle.added_mass.get("X_udot", 0.0) != 0.0:  # the surge equation's, when given
        M = mass_matrix6(vehicle)
        names = names + ("m - X_udot",)
    diag = np.diag(M)
    for value, label in zip(diag, names):
        if not value > 0:
            raise InputError(
                f"mass-matrix entry {label} = {value:.4g} is not positive",
                field="added_mass",
                allowed="added mass that leaves every DOF a positive inertia",
            )
    if np.linalg.cond(M) > 1e12:
        raise InputError("the mass matrix of Eq. (1) is singular", field="added_mass")
    lowest = float(np.linalg.eigvalsh(0.5 * (M + M.T)).min())
    if not lowest > 0:
        raise InputError(
            f"the mass matrix of Eq. (1) is not positive definite (smallest eigenvalue "
            f"{lowest:.3g}): the coupling added-mass terms are too large",
            field="added_mass",
            allowed="cross terms (Y_pdot, Y_rdot, Z_qdot, ...) small enough against the diagonal inertias",
        )
