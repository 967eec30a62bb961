"""Standard maneuvers as small validated dataclasses.

Each maneuver knows how to check itself against a vehicle (deflection limits,
surfaces the vehicle has) and how to become a :class:`Program`: the plain
arrays the compiled simulator follows. Two kinds of command exist:

* a *schedule* per surface: piecewise-constant deflections switched at given
  times (straight run, turning circle, timed schedule, multi-step / PRBS, the
  3211 and 211 step sequences, and the multisine held in steps of
  :data:`MIN_HOLD_S`, see :mod:`auvtui.model.multisine`);
* a *zigzag* on one surface: the command flips between +A and -A each time the
  heading (horizontal zigzag) or the pitch angle (vertical zigzag) deviates by
  the switch angle from its value at the first execute; the switch instants are
  located exactly inside the integrator (event location), not at step ends.

Sign conventions: ``side: starboard`` means a turn with positive yaw rate
(heading increasing); ``first: rise`` means nose up (theta increasing). The
deflection sign that produces it is taken from the vehicle's own control
derivative (N_dr, M_ds), so every vehicle's sign convention works. Schedules
and multi-step inputs give raw deflections in the vehicle's convention.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from .. import checks
from ..errors import InputError
from .dynamics import STATE_INDEX, SURFACES
from .multisine import MultisineDesign, design_multisine
from .vehicle import Vehicle

SIDES = ("starboard", "port")
MIN_HOLD_S = 0.1  # shortest multi-step hold: faster switching only chatters the servo
MAX_LEVELS = 21
PITCH_FIRST = ("dive", "rise")
STEP_FIRST = ("positive", "negative")


@dataclass
class Program:
    """Command program of one run, as arrays (one row per surface)."""

    duration: float
    sched_t: np.ndarray  # (3, K) switch times, s
    sched_v: np.ndarray  # (3, K) commanded deflection from that time on, rad
    sched_n: np.ndarray  # (3,) entries used per row
    zz_on: np.ndarray  # (3,) 1 if the surface is driven by a zigzag
    zz_idx: np.ndarray  # (3,) state index of the feedback angle (psi or theta)
    zz_maxexec: np.ndarray  # (3,) executes before the surface returns to 0 (0 = never)
    zz_t0: np.ndarray  # (3,) time of the first execute, s
    zz_amp: np.ndarray  # (3,) signed deflection of the first execute, rad
    zz_thr: np.ndarray  # (3,) switch angle, rad
    zz_dir: np.ndarray  # (3,) +1 / -1: sign of the deviation of the first turn

    @classmethod
    def empty(
        cls, duration: float, schedules: Mapping[str, list[tuple[float, float]]] | None = None
    ) -> Program:
        schedules = schedules or {}
        K = max([1] + [len(v) for v in schedules.values()])
        st = np.zeros((3, K))
        sv = np.zeros((3, K))
        sn = np.zeros(3, dtype=np.int64)
        for s, entries in schedules.items():
            i = SURFACES.index(s)
            entries = sorted(entries)
            sn[i] = len(entries)
            for k, (t, val) in enumerate(entries):
                st[i, k] = t
                sv[i, k] = val
        z = np.zeros(3)
        return cls(
            float(duration),
            st,
            sv,
            sn,
            np.zeros(3, dtype=np.int64),
            np.zeros(3, dtype=np.int64),
            np.zeros(3, dtype=np.int64),
            z.copy(),
            z.copy(),
            z.copy(),
            z.copy(),
        )


# ---- field helpers ---------------------------------------------------------------


def _control_sign(vehicle: Vehicle, surface: str) -> float:
    """Sign of the deflection that gives a positive yaw (rudder) or pitch (planes) moment."""
    name = {"rudder": "N_dr", "stern_plane": "M_ds", "bow_plane": "M_db"}[surface]
    c = vehicle.coefficients[name]
    if c == 0.0:
        raise InputError(
            f"vehicle {vehicle.name!r} has {name} = 0: its {surface.replace('_', ' ')} "
            "gives no moment, so this maneuver cannot be steered",
            field="type",
            allowed="a maneuver using a surface the vehicle has",
        )
    return math.copysign(1.0, c)


def _check_surface(vehicle: Vehicle, surface: str, deg: float, field_name: str) -> None:
    lim = vehicle.limits[surface]
    label = surface.replace("_", " ")
    if lim.max_deg <= 0:
        raise InputError(
            f"vehicle {vehicle.name!r} has no {label}",
            field=field_name,
            allowed="surfaces with max_deg > 0 in the vehicle file",
        )
    if abs(deg) > lim.max_deg + 1e-12:
        raise InputError(
            f"{abs(deg):g} deg exceeds the {label} limit of {vehicle.name} ({lim.max_deg:g} deg)",
            field=field_name,
            allowed=f"0 to {lim.max_deg:g} deg",
        )


# ---- maneuvers -------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Maneuver:
    """Base class: ``duration_s`` of the run; ``name`` an optional label."""

    type: ClassVar[str] = ""
    duration_s: float = 60.0
    name: str | None = None

    def label(self) -> str:
        return self.name or self.default_label()

    def default_label(self) -> str:  # pragma: no cover - overridden
        return self.type

    def check_limits(self, vehicle: Vehicle) -> None:
        """Raise InputError when ``vehicle`` cannot do this maneuver."""

    def program(self, vehicle: Vehicle) -> Program:  # pragma: no cover - overridden
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": self.type}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "name" and value is None:
                continue
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    def _check_common(self) -> None:
        checks.number(self.duration_s, "duration_s", lo=0.0, lo_open=True, hi=1e5)


@dataclass(frozen=True, kw_only=True)
class StraightRun(Maneuver):
    """All surfaces at zero: the vehicle should keep its course and depth."""

    type: ClassVar[str] = "straight"
    duration_s: float = 30.0

    def default_label(self) -> str:
        return f"straight {self.duration_s:g} s"

    def program(self, vehicle: Vehicle) -> Program:
        self._check_common()
        return Program.empty(self.duration_s)


@dataclass(frozen=True, kw_only=True)
class Zigzag(Maneuver):
    """Horizontal zigzag (Z-test) delta/psi, ITTC 7.5-04-02-01.

    The rudder goes to ``amplitude_deg`` toward ``first`` at ``start_s``; each time
    the heading has changed by ``switch_deg`` (default: the amplitude) the rudder
    is reversed. ``executes`` counts rudder applications including the first;
    after that many, the rudder returns to zero at the next switch (0: keep
    zigzagging to the end of the run)."""

    type: ClassVar[str] = "zigzag"
    amplitude_deg: float = 20.0
    switch_deg: float | None = None
    first: str = "starboard"
    executes: int = 0
    start_s: float = 2.0
    duration_s: float = 100.0

    surface: ClassVar[str] = "rudder"
    angle_state: ClassVar[str] = "psi"

    @property
    def switch(self) -> float:
        return self.amplitude_deg if self.switch_deg is None else self.switch_deg

    def default_label(self) -> str:
        side = {"starboard": "stbd", "port": "port", "dive": "dive", "rise": "rise"}[self.first]
        kind = (
            "zigzag"
            if self.type == "zigzag"
            else ("vertical zigzag" if self.surface == "stern_plane" else "bow-plane zigzag")
        )
        return f"{kind} {self.amplitude_deg:g}/{self.switch:g} {side}"

    def _first_options(self) -> tuple[str, ...]:
        return SIDES

    def check_limits(self, vehicle: Vehicle) -> None:
        self._check_common()
        checks.number(self.amplitude_deg, "amplitude_deg", lo=0.0, lo_open=True, hi=90)
        checks.number(self.switch, "switch_deg", lo=0.0, lo_open=True, hi=80)
        checks.choice(self.first, "first", self._first_options())
        checks.integer(self.executes, "executes")
        checks.number(self.start_s, "start_s", lo=0.0)
        if self.start_s >= self.duration_s:
            raise InputError(
                f"start {self.start_s:g} s is not before the end of the run ({self.duration_s:g} s)",
                field="start_s",
                allowed="0 <= start_s < duration_s",
            )
        _check_surface(vehicle, self.surface, self.amplitude_deg, "amplitude_deg")
        _control_sign(vehicle, self.surface)

    def _direction(self) -> float:
        return 1.0 if self.first in ("starboard", "rise") else -1.0

    def program(self, vehicle: Vehicle) -> Program:
        self.check_limits(vehicle)
        prog = Program.empty(self.duration_s)
        i = SURFACES.index(self.surface)
        direction = self._direction()
        prog.zz_on[i] = 1
        prog.zz_idx[i] = STATE_INDEX[self.angle_state]
        prog.zz_maxexec[i] = self.executes
        prog.zz_t0[i] = self.start_s
        prog.zz_amp[i] = direction * _control_sign(vehicle, self.surface) * math.radians(self.amplitude_deg)
        prog.zz_thr[i] = math.radians(self.switch)
        prog.zz_dir[i] = direction
        return prog


@dataclass(frozen=True, kw_only=True)
class VerticalZigzag(Zigzag):
    """Vertical zigzag delta_s/theta with the stern planes (or the bow planes):
    the planes reverse each time the pitch angle reaches +-``switch_deg``."""

    type: ClassVar[str] = "vertical_zigzag"
    amplitude_deg: float = 15.0
    first: str = "dive"
    plane: str = "stern_plane"
    duration_s: float = 80.0

    angle_state: ClassVar[str] = "theta"

    @property
    def surface(self) -> str:  # type: ignore[override]
        return self.plane

    def _first_options(self) -> tuple[str, ...]:
        return PITCH_FIRST

    def check_limits(self, vehicle: Vehicle) -> None:
        checks.choice(self.plane, "plane", ("stern_plane", "bow_plane"))
        super().check_limits(vehicle)


@dataclass(frozen=True, kw_only=True)
class TurningCircle(Maneuver):
    """Turning circle: rudder to ``rudder_deg`` toward ``side`` at ``start_s`` and held."""

    type: ClassVar[str] = "turning_circle"
    rudder_deg: float = 25.0
    side: str = "starboard"
    start_s: float = 2.0
    duration_s: float = 100.0

    def default_label(self) -> str:
        return f"turn {self.rudder_deg:g} deg {'stbd' if self.side == 'starboard' else 'port'}"

    def check_limits(self, vehicle: Vehicle) -> None:
        self._check_common()
        checks.number(self.rudder_deg, "rudder_deg", lo=0.0, lo_open=True, hi=90)
        checks.choice(self.side, "side", SIDES)
        checks.number(self.start_s, "start_s", lo=0.0)
        if self.start_s >= self.duration_s:
            raise InputError(
                f"start {self.start_s:g} s is not before the end of the run ({self.duration_s:g} s)",
                field="start_s",
                allowed="0 <= start_s < duration_s",
            )
        _check_surface(vehicle, "rudder", self.rudder_deg, "rudder_deg")

    def program(self, vehicle: Vehicle) -> Program:
        self.check_limits(vehicle)
        side = 1.0 if self.side == "starboard" else -1.0
        value = side * _control_sign(vehicle, "rudder") * math.radians(self.rudder_deg)
        return Program.empty(self.duration_s, {"rudder": [(self.start_s, value)]})


@dataclass(frozen=True, kw_only=True)
class Schedule(Maneuver):
    """Timed schedule: from ``times_s[k]`` on, each surface holds the k-th value of
    its list (deg, vehicle sign convention). Lists left empty keep that surface at 0."""

    type: ClassVar[str] = "schedule"
    times_s: tuple[float, ...] = (0.0,)
    rudder_deg: tuple[float, ...] = ()
    stern_plane_deg: tuple[float, ...] = ()
    bow_plane_deg: tuple[float, ...] = ()
    duration_s: float = 60.0

    def default_label(self) -> str:
        return f"schedule {len(self.times_s)} steps"

    def _values(self) -> dict[str, tuple[float, ...]]:
        return {
            "rudder": self.rudder_deg,
            "stern_plane": self.stern_plane_deg,
            "bow_plane": self.bow_plane_deg,
        }

    def check_limits(self, vehicle: Vehicle) -> None:
        self._check_common()
        times = [checks.number(t, f"times_s[{k}]", lo=0.0) for k, t in enumerate(self.times_s)]
        if not times:
            raise InputError("empty schedule", field="times_s", allowed="a list of times (s)")
        if any(b <= a for a, b in zip(times, times[1:])):
            raise InputError("times must increase", field="times_s", allowed="strictly increasing times in s")
        if times[-1] >= self.duration_s:
            raise InputError(
                f"time {times[-1]:g} s is not before the end of the run ({self.duration_s:g} s)",
                field=f"times_s[{len(times) - 1}]",
                allowed="times below duration_s",
            )
        for surface, values in self._values().items():
            key = f"{surface}_deg"
            if not values:
                continue
            if len(values) != len(times):
                raise InputError(
                    f"has {len(values)} values for {len(times)} times",
                    field=key,
                    allowed="one value per entry of times_s, or an empty list",
                )
            for k, value in enumerate(values):
                deg = checks.number(value, f"{key}[{k}]")
                if deg != 0.0:
                    _check_surface(vehicle, surface, deg, f"{key}[{k}]")

    def program(self, vehicle: Vehicle) -> Program:
        self.check_limits(vehicle)
        sched = {
            s: [(float(t), math.radians(float(v))) for t, v in zip(self.times_s, vals)]
            for s, vals in self._values().items()
            if vals
        }
        return Program.empty(self.duration_s, sched)


@dataclass(frozen=True, kw_only=True)
class MultiStep(Maneuver):
    """Multi-step / pseudo-random binary input: each listed surface holds a random
    level for a random time in [hold_min_s, hold_max_s], seeded. ``levels`` = 2 is
    a PRBS of +-amplitude; more levels are spread evenly over [-amplitude, amplitude]
    (so an odd count includes 0: 3 levels are -A, 0, +A). Consecutive holds differ.
    Surfaces draw independent sequences from ``seed``."""

    type: ClassVar[str] = "multistep"
    surfaces: tuple[str, ...] = ("rudder",)
    amplitude_deg: float = 15.0
    levels: int = 2
    hold_min_s: float = 2.0
    hold_max_s: float = 6.0
    start_s: float = 2.0
    seed: int = 1
    duration_s: float = 120.0

    def default_label(self) -> str:
        return (
            f"multistep {'+'.join(s.split('_')[0] for s in self.surfaces)} "
            f"{self.amplitude_deg:g} deg seed {self.seed}"
        )

    def check_limits(self, vehicle: Vehicle) -> None:
        self._check_common()
        if not self.surfaces:
            raise InputError("no surface given", field="surfaces", allowed=", ".join(SURFACES))
        checks.number(self.amplitude_deg, "amplitude_deg", lo=0.0, lo_open=True, hi=90)
        for k, s in enumerate(self.surfaces):
            checks.choice(s, f"surfaces[{k}]", SURFACES)
            if s in self.surfaces[:k]:
                raise InputError(
                    f"{s} is listed twice", field=f"surfaces[{k}]", allowed="each surface at most once"
                )
            _check_surface(vehicle, s, self.amplitude_deg, "amplitude_deg")
        checks.number(self.amplitude_deg, "amplitude_deg", lo=0.0, lo_open=True, hi=90)
        checks.integer(self.levels, "levels", lo=2)
        if self.levels > MAX_LEVELS:
            raise InputError(
                f"{self.levels} levels is too many", field="levels", allowed=f"2 to {MAX_LEVELS}"
            )
        lo = checks.number(
            self.hold_min_s, "hold_min_s", lo=MIN_HOLD_S, allowed=f"a hold time >= {MIN_HOLD_S:g} s"
        )
        hi = checks.number(
            self.hold_max_s, "hold_max_s", lo=MIN_HOLD_S, allowed=f"a hold time >= {MIN_HOLD_S:g} s"
        )
        if hi < lo:
            raise InputError(
                "hold_max_s is below hold_min_s", field="hold_max_s", allowed=f">= hold_min_s ({lo:g})"
            )
        checks.number(self.start_s, "start_s", lo=0.0)
        checks.integer(self.seed, "seed")

    def sequence(self, surface_number: int) -> list[tuple[float, float]]:
        """(time, deflection rad) switch list of the k-th surface."""
        rng = np.random.default_rng([self.seed, surface_number])
        levels = np.linspace(-1.0, 1.0, self.levels)
        amp = math.radians(self.amplitude_deg)
        out = []
        t = self.start_s
        last = None
        while t < self.duration_s:
            choices = levels if last is None else levels[levels != last]
            level = float(rng.choice(choices))
            out.append((t, level * amp))
            last = level
            t += float(rng.uniform(self.hold_min_s, self.hold_max_s))
        return out

    def program(self, vehicle: Vehicle) -> Program:
        self.check_limits(vehicle)
        return Program.empty(self.duration_s, {s: self.sequence(k) for k, s in enumerate(self.surfaces)})


@dataclass(frozen=True, kw_only=True)
class Step3211(Maneuver):
    """The 3211 step sequence on one surface (Klein and Morelli): from ``start_s`` the
    deflection holds +A for 3 ``step_s``, -A for 2, +A for 1 and -A for 1, then returns
    to zero for the free response. ``first`` is the sign of the first step in the
    vehicle's own deflection convention (as in schedules)."""

    type: ClassVar[str] = "3211"
    pattern: ClassVar[tuple[int, ...]] = (3, 2, 1, 1)
    surface: str = "rudder"
    amplitude_deg: float = 10.0
    step_s: float = 2.0
    first: str = "positive"
    start_s: float = 2.0
    duration_s: float = 40.0

    def default_label(self) -> str:
        sign = "+" if self.first == "positive" else "-"
        return (
            f"{self.type} {self.surface.split('_')[0]} {sign}{self.amplitude_deg:g} deg x {self.step_s:g} s"
        )

    def check_limits(self, vehicle: Vehicle) -> None:
        self._check_common()
        checks.choice(self.surface, "surface", SURFACES)
        checks.number(self.amplitude_deg, "amplitude_deg", lo=0.0, lo_open=True, hi=90)
        checks.number(self.step_s, "step_s", lo=MIN_HOLD_S, allowed=f"a step time >= {MIN_HOLD_S:g} s")
        checks.choice(self.first, "first", STEP_FIRST)
        checks.number(self.start_s, "start_s", lo=0.0)
        end = self.start_s + sum(self.pattern) * self.step_s
        if end > self.duration_s + 1e-9:
            raise InputError(
                f"the steps end at {end:g} s, after the end of the run ({self.duration_s:g} s)",
                field="duration_s",
                allowed=f"duration_s >= start_s + {sum(self.pattern)} x step_s",
            )
        _check_surface(vehicle, self.surface, self.amplitude_deg, "amplitude_deg")

    def steps(self) -> list[tuple[float, float]]:
        """(time, deflection rad) switch list: the alternating steps, then zero."""
        amp = math.radians(self.amplitude_deg) * (1.0 if self.first == "positive" else -1.0)
        out, t = [], self.start_s
        for k, n in enumerate(self.pattern):
            out.append((t, amp if k % 2 == 0 else -amp))
            t += n * self.step_s
        if t < self.duration_s - 1e-9:
            out.append((t, 0.0))
        return out

    def program(self, vehicle: Vehicle) -> Program:
        self.check_limits(vehicle)
        return Program.empty(self.duration_s, {self.surface: self.steps()})


@dataclass(frozen=True, kw_only=True)
class Step211(Step3211):
    """The 211 step sequence: +A for 2 ``step_s``, -A for 1, +A for 1, then zero."""

    type: ClassVar[str] = "211"
    pattern: ClassVar[tuple[int, ...]] = (2, 1, 1)
    duration_s: float = 30.0


@dataclass(frozen=True, kw_only=True)
class Multisine(Maneuver):
    """Orthogonal phase-optimised multisine (Morelli): every listed surface is driven
    at once by a sum of cosines at harmonics of 1 / T (T = ``duration_s - start_s``,
    one period of the signal) inside ``band_hz``; the harmonics are dealt out to the
    surfaces in turn, so each surface has its own disjoint set and the inputs are
    mutually orthogonal over the period. Equal power per harmonic; the phases start
    from Schroeder's and are optimised for a low relative peak factor, then each
    signal is shifted in time to start (and end) at zero. ``amplitude_deg``: the peak
    deflection, one value for every surface or one per surface. The command is held
    in steps of 0.1 s."""

    type: ClassVar[str] = "multisine"
    surfaces: tuple[str, ...] = ("rudder", "stern_plane")
    amplitude_deg: tuple[float, ...] = (10.0,)
    band_hz: tuple[float, ...] = (0.02, 0.25)
    start_s: float = 2.0
    duration_s: float = 62.0

    def default_label(self) -> str:
        amps = "/".join(f"{a:g}" for a in self.amplitude_deg)
        lo, hi = (tuple(self.band_hz) + (0.0, 0.0))[:2]
        return (
            f"multisine {'+'.join(s.split('_')[0] for s in self.surfaces)} {amps} deg "
            f"{lo:g}-{hi:g} Hz {self.duration_s - self.start_s:g} s"
        )

    def amplitudes(self) -> tuple[float, ...]:
        """Peak deflection (deg) of each surface."""
        a = tuple(self.amplitude_deg)
        return a * len(self.surfaces) if len(a) == 1 else a

    def _check_fields(self) -> None:
        self._check_common()
        if not self.surfaces:
            raise InputError("no surface given", field="surfaces", allowed=", ".join(SURFACES))
        for k, s in enumerate(self.surfaces):
            checks.choice(s, f"surfaces[{k}]", SURFACES)
            if s in self.surfaces[:k]:
                raise InputError(
                    f"{s} is listed twice", field=f"surfaces[{k}]", allowed="each surface at most once"
                )
        if len(self.amplitude_deg) not in (1, len(self.surfaces)):
            raise InputError(
                f"has {len(self.amplitude_deg)} values for {len(self.surfaces)} surfaces",
                field="amplitude_deg",
                allowed="one value for every surface, or one per surface",
            )
        for k, a in enumerate(self.amplitude_deg):
            checks.number(a, f"amplitude_deg[{k}]", lo=0.0, lo_open=True, hi=90)
        if len(self.band_hz) != 2:
            raise InputError(
                f"has {len(self.band_hz)} values",
                field="band_hz",
                allowed="[lowest, highest] frequency in Hz",
            )
        lo = checks.number(self.band_hz[0], "band_hz[0]", lo=0.0)
        checks.number(
            self.band_hz[1],
            "band_hz[1]",
            lo=lo,
            lo_open=True,
            hi=MAX_MULTISINE_HZ,
            allowed=f"above band_hz[0] and at most {MAX_MULTISINE_HZ:g} Hz (10 steps of 0.1 s a cycle)",
        )
        checks.number(self.start_s, "start_s", lo=0.0)
        if self.start_s >= self.duration_s:
            raise InputError(
                f"start {self.start_s:g} s is not before the end of the run ({self.duration_s:g} s)",
                field="start_s",
                allowed="0 <= start_s < duration_s",
            )

    def design(self) -> MultisineDesign:
        """The harmonic sets and optimised phases (InputError when the band holds fewer
        harmonics of 1 / T than there are surfaces)."""
        self._check_fields()
        return design_multisine(len(self.surfaces), self.duration_s - self.start_s, tuple(self.band_hz))

    def check_limits(self, vehicle: Vehicle) -> None:
        self._check_fields()
        for s, a in zip(self.surfaces, self.amplitudes()):
            _check_surface(vehicle, s, a, "amplitude_deg")
        self.design()

    def signals(self, t: np.ndarray) -> np.ndarray:
        """Commanded deflections (len(t), n_surfaces) in rad at times ``t`` (s); zero
        outside [start_s, duration_s]."""
        d = self.design()
        tau = np.asarray(t, float) - self.start_s
        out = d.values(tau) * np.radians(self.amplitudes())[None, :]
        out[(tau < 0) | (tau > d.period)] = 0.0
        return out

    def program(self, vehicle: Vehicle) -> Program:
        self.check_limits(vehicle)
        n = max(1, math.floor((self.duration_s - self.start_s) / MIN_HOLD_S + 1e-9))
        t = self.start_s + MIN_HOLD_S * np.arange(n)
        held = self.signals(t + 0.5 * MIN_HOLD_S)  # each hold at the signal's mid-step value
        sched = {}
        for j, s in enumerate(self.surfaces):
            entries = [(float(tk), float(v)) for tk, v in zip(t, held[:, j])]
            end = float(t[-1] + MIN_HOLD_S)
            if end < self.duration_s - 1e-9:
                entries.append((end, 0.0))
            sched[s] = entries
        return Program.empty(self.duration_s, sched)


MAX_MULTISINE_HZ = 1.0


MANEUVER_TYPES: dict[str, type[Maneuver]] = {
    cls.type: cls
    for cls in (
        Zigzag,
        VerticalZigzag,
        TurningCircle,
        StraightRun,
        Schedule,
        MultiStep,
        Step3211,
        Step211,
        Multisine,
    )
}


def maneuver_from_dict(data: Any) -> Maneuver:
    """Build a maneuver from a session-file mapping; unknown keys are errors."""
    if not isinstance(data, Mapping):
        raise InputError(
            f"expected a mapping, got {type(data).__name__}", allowed="a mapping with a 'type' key"
        )
    kind = data.get("type")
    if isinstance(kind, int) and not isinstance(kind, bool) and str(kind) in MANEUVER_TYPES:
        kind = str(kind)  # YAML reads `type: 3211` as a number
    if not isinstance(kind, str) or kind not in MANEUVER_TYPES:
        raise InputError(
            f"unknown maneuver type {checks.shown(kind)}", field="type", allowed=", ".join(MANEUVER_TYPES)
        )
    cls = MANEUVER_TYPES[kind]
    names = {f.name: f for f in fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key == "type":
            continue
        if key not in names:
            raise InputError("unknown key", field=str(key), allowed=", ".join(["type"] + list(names)))
        if isinstance(value, list):
            value = tuple(value)
        kwargs[key] = value
    for key in ("name",):
        if key in kwargs and kwargs[key] is not None and not isinstance(kwargs[key], str):
            raise InputError("expected text", field=key, allowed="a string")
    for key in ("first", "side", "plane", "surface"):
        if key in kwargs and not isinstance(kwargs[key], str):
            raise InputError(f"expected text, got {checks.shown(kwargs[key])}", field=key)
    for key in ("surfaces",):
        if key in kwargs and not isinstance(kwargs[key], tuple):
            raise InputError("expected a list", field=key, allowed="a list of " + ", ".join(SURFACES))
    if cls is Multisine:
        if "amplitude_deg" in kwargs and not isinstance(kwargs["amplitude_deg"], tuple):
            kwargs["amplitude_deg"] = (kwargs["amplitude_deg"],)  # one value for every surface
        if "band_hz" in kwargs and not isinstance(kwargs["band_hz"], tuple):
            raise InputError(
                f"expected a list, got {checks.shown(kwargs['band_hz'])}",
                field="band_hz",
                allowed="[lowest, highest] frequency in Hz",
            )
    for key in ("times_s", "rudder_deg", "stern_plane_deg", "bow_plane_deg"):
        if cls is Schedule and key in kwargs and not isinstance(kwargs[key], tuple):
            raise InputError(
                f"expected a list, got {checks.shown(kwargs[key])}",
                field=key,
                allowed="a list of numbers, one per entry of times_s",
            )
    maneuver = cls(**kwargs)
    maneuver_static_check(maneuver)
    return maneuver


def maneuver_static_check(m: Maneuver) -> None:
    """The checks that need no vehicle (types, ranges)."""
    m._check_common()
    for f in fields(m):
        value = getattr(m, f.name)
        if f.name.endswith("_s") and f.name != "times_s":
            checks.number(value, f.name, lo=0.0)
        if f.name.endswith("_deg") and f.type in ("float", float):
            checks.number(value, f.name)
        if f.name == "switch_deg" and value is not None:
            checks.number(value, f.name, lo=0.0, lo_open=True, hi=80)
        if f.name == "executes":
            checks.integer(value, f.name)
        if f.name == "seed":
            checks.integer(value, f.name, hi=2**63 - 1)
        if f.name == "levels":
            checks.integer(value, f.name, lo=2)
        if f.name in (
            "times_s",
            "rudder_deg",
            "stern_plane_deg",
            "bow_plane_deg",
            "amplitude_deg",
            "band_hz",
        ) and isinstance(value, tuple):
            for k, x in enumerate(value):
                checks.number(x, f"{f.name}[{k}]")
    start = getattr(m, "start_s", None)
    if isinstance(start, (int, float)) and not isinstance(start, bool) and start >= m.duration_s:
        raise InputError(
            f"starts at {start:g} s, not before the end of the run (duration_s {m.duration_s:g} s)",
            field="start_s",
            allowed="start_s < duration_s",
        )
    if isinstance(m, MultiStep):
        lo = checks.number(m.hold_min_s, "hold_min_s", lo=0.0, lo_open=True, allowed="a hold time in s > 0")
        if m.hold_max_s < lo:
            raise InputError(
                f"hold_max_s {m.hold_max_s:g} s is shorter than hold_min_s {lo:g} s",
                field="hold_max_s",
                allowed="hold_min_s <= hold_max_s",
            )
    if isinstance(m, Schedule) and isinstance(m.times_s, tuple) and m.times_s:
        first = m.times_s[0]
        if isinstance(first, (int, float)) and not isinstance(first, bool) and first >= m.duration_s:
            raise InputError(
                f"the first step at {first:g} s is at or after the end of the run "
                f"(duration_s {m.duration_s:g} s)",
                field="times_s[0]",
                allowed="times within the run",
            )
    if isinstance(m, Zigzag):
        checks.choice(m.first, "first", m._first_options())
    if isinstance(m, TurningCircle):
        checks.choice(m.side, "side", SIDES)
    if isinstance(m, Step3211):
        checks.choice(m.surface, "surface", SURFACES)
        checks.choice(m.first, "first", STEP_FIRST)
        checks.number(m.step_s, "step_s", lo=MIN_HOLD_S, allowed=f"a step time >= {MIN_HOLD_S:g} s")
        checks.number(m.amplitude_deg, "amplitude_deg", lo=0.0, lo_open=True, hi=90)
    if isinstance(m, Multisine):
        m.design()
