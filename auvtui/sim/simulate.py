"""Fixed-step RK4 simulation of the 5-DOF model with actuators and exact switching.

The integrator is classical 4th-order Runge-Kutta on a uniform output grid
(step ``dt``). The right-hand side (:func:`auvtui.model.dynamics.state_rates`) is smooth
between command changes, so RK4 keeps its 4th order if each command change
happens at a step boundary. Command changes therefore are *events*:

* schedule switches and the start of a zigzag happen at known times; the step
  is split there;
* zigzag reversals happen when the heading (or pitch) deviation reaches the
  switch angle; the crossing inside a step is found by the Illinois method on
  the RK4 sub-step length, the step is split there and then completed, so the
  output stays on the uniform grid.

A run stops with :class:`~auvtui.errors.SimulationError` naming the time and the
state when a state becomes non-finite or absurd (|v|, |w| > 10 U; a rate beyond
50 U/L; |theta| >= 85 deg, where Euler angles become singular; |phi| >= 90 deg).

The loop is compiled with numba (cached on disk); :func:`simulate_many` runs many
vehicles / programs in one compiled call with the same code path, so every run
equals its single-run result bit for bit. The forces are the sum over every
term of :data:`auvtui.model.dynamics.ALL_TERMS` (the optional constant terms too).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np

from ..errors import Cancelled, InputError, SimulationError
from ..model import dynamics
from ..model.dynamics import (
    ACCELERATIONS,
    N_STATES,
    STATE_INDEX,
    STATES,
    SURFACES,
    KernelParams,
    rates_many,
    state_rates,
)
from ..model.maneuvers import Maneuver, Program
from ..model.timestep import (  # noqa: F401 - the time step and speed helpers, kept importable from here
    DEFAULT_DT,
    KNOT,
    MAX_DT,
    MAX_STEPS,
    MIN_DT,
    SESSION_MIN_DT,
    check_steps,
    speed_m_s,
)
from ..model.vehicle import Vehicle, kernel_params
from ..progress import ProgressCallback, emit
from .jitcache import kernel_jit

# the kernels below inline dynamics.py: their disk cache follows both files
njit = kernel_jit(__file__, dynamics)
MAX_EVENTS = 4096
# simulate_many runs a call with at least this many runs of one length in the parallel
# kernel; fewer go through the serial one (no parallel compile for a small batch)
PARALLEL_MIN_RUNS = 8

# status codes of the compiled loop
_OK, _NONFINITE, _ABSURD, _STALLED = 0, 1, 2, 3


# ---- compiled kernel -----------------------------------------------------------------


@njit
def rhs(
    x: np.ndarray,
    cmd: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
    servo: np.ndarray,
    out: np.ndarray,
) -> None:
    d = state_rates(x, cmd, C, minv, phys, servo)
    for i in range(14):
        out[i] = d[i]


@njit
def _rk4(
    x: np.ndarray,
    h: float,
    cmd: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
    servo: np.ndarray,
    k1: np.ndarray,
    k2: np.ndarray,
    k3: np.ndarray,
    k4: np.ndarray,
    tmp: np.ndarray,
    out: np.ndarray,
) -> None:
    rhs(x, cmd, C, minv, phys, servo, k1)
    for i in range(14):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    rhs(tmp, cmd, C, minv, phys, servo, k2)
    for i in range(14):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    rhs(tmp, cmd, C, minv, phys, servo, k3)
    for i in range(14):
        tmp[i] = x[i] + h * k3[i]
    rhs(tmp, cmd, C, minv, phys, servo, k4)
    for i in range(14):
        out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit
def _commands(
    t: float,
    tiny: float,
    sched_t: np.ndarray,
    sched_v: np.ndarray,
    sched_n: np.ndarray,
    cur: np.ndarray,
    zz_on: np.ndarray,
    zz_amp: np.ndarray,
    phase: np.ndarray,
    cmd: np.ndarray,
) -> None:
    """Commands at time t (right-continuous). ``cur[s]`` counts the schedule
    entries of surface s already passed; time only moves forward, so the
    cursor advances and each entry is looked at once."""
    for s in range(3):
        if zz_on[s] == 1:
            cmd[s] = phase[s] * zz_amp[s]
        else:
            while cur[s] < sched_n[s] and sched_t[s, cur[s]] <= t + tiny:
                cur[s] += 1
            cmd[s] = sched_v[s, cur[s] - 1] if cur[s] > 0 else 0.0


@njit
def _zz_g(
    x: np.ndarray,
    s: int,
    zz_idx: np.ndarray,
    zz_dir: np.ndarray,
    zz_thr: np.ndarray,
    phase: np.ndarray,
    ref: np.ndarray,
) -> float:
    return zz_dir[s] * phase[s] * (x[zz_idx[s]] - ref[s]) - zz_thr[s]


@njit
def _locate(
    x: np.ndarray,
    h: float,
    g0: float,
    g1: float,
    s: int,
    cmd: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
    servo: np.ndarray,
    k1: np.ndarray,
    k2: np.ndarray,
    k3: np.ndarray,
    k4: np.ndarray,
    tmp: np.ndarray,
    xn: np.ndarray,
    zz_idx: np.ndarray,
    zz_dir: np.ndarray,
    zz_thr: np.ndarray,
    phase: np.ndarray,
    ref: np.ndarray,
) -> float:
    """Sub-step length in (0, h] where zigzag surface s's switch function crosses
    zero: Illinois (regula falsi) on the RK4 sub-step; both bracket ends stay
    valid and the iterate converges superlinearly. Overwrites xn."""
    a, fa, b, fb = 0.0, g0, h, g1
    side = 0
    c = b
    for _ in range(100):
        c = b - fb * (b - a) / (fb - fa)
        _rk4(x, c, cmd, C, minv, phys, servo, k1, k2, k3, k4, tmp, xn)
        fc = _zz_g(xn, s, zz_idx, zz_dir, zz_thr, phase, ref)
        if not np.isfinite(fc):
            return c
        if fc >= 0.0:
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
        else:
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
        if abs(fc) <= 1e-15 * (1.0 + zz_thr[s]) or b - a <= 1e-15 * h:
            break
    return c


@njit
def _event(EV: np.ndarray, n_ev: int, t: float, s: int, command: float) -> int:
    """Log the event (time, surface, new command) while EV has room; the new count."""
    if n_ev < EV.shape[0]:
        EV[n_ev, 0] = t
        EV[n_ev, 1] = s
        EV[n_ev, 2] = command
        n_ev += 1
    return n_ev


@njit
def _start(
    s: int,
    t: float,
    x: np.ndarray,
    zz_idx: np.ndarray,
    zz_amp: np.ndarray,
    started: np.ndarray,
    phase: np.ndarray,
    execs: np.ndarray,
    ref: np.ndarray,
    EV: np.ndarray,
    n_ev: int,
) -> int:
    """Start zigzag surface s at time t: its first execute, its reference angle taken
    from the state x. Returns the event count."""
    started[s] = 1
    phase[s] = 1.0
    execs[s] = 1
    ref[s] = x[zz_idx[s]]
    return _event(EV, n_ev, t, s, zz_amp[s])


@njit
def _next_known_event(
    t: float,
    t_end: float,
    tiny: float,
    zz_on: np.ndarray,
    zz_t0: np.ndarray,
    started: np.ndarray,
    sched_t: np.ndarray,
    sched_n: np.ndarray,
    cur: np.ndarray,
) -> float:
    """The earliest known-time event (a schedule switch, a zigzag start) inside
    (t, t_end), else t_end."""
    t_ev = t_end
    for s in range(3):
        if zz_on[s] == 1:
            if started[s] == 0 and zz_t0[s] > t + tiny and zz_t0[s] < t_ev - tiny:
                t_ev = zz_t0[s]
        elif cur[s] < sched_n[s]:
            tk = sched_t[s, cur[s]]
            if tk < t_ev - tiny:
                t_ev = tk
    return t_ev


@njit
def _reverse(
    s: int,
    t: float,
    zz_maxexec: np.ndarray,
    zz_amp: np.ndarray,
    execs: np.ndarray,
    phase: np.ndarray,
    finished: np.ndarray,
    EV: np.ndarray,
    n_ev: int,
) -> int:
    """Zigzag surface s reaches its switch angle at t: the next execute, or the end after
    the last one (command 0). Returns the event count."""
    execs[s] += 1
    if zz_maxexec[s] > 0 and execs[s] > zz_maxexec[s]:
        phase[s] = 0.0
        finished[s] = 1
    else:
        phase[s] = -phase[s]
    return _event(EV, n_ev, t, s, phase[s] * zz_amp[s])


@njit
def _diverged(x: np.ndarray, u: float, L: float) -> tuple[int, int]:
    """(_ABSURD, state index) when the state left the physical range (see the module
    docstring), else (_OK, -1)."""
    for i in range(2):
        if abs(x[i]) > 10.0 * u:
            return _ABSURD, i
    for i in range(2, 5):
        if abs(x[i]) > 50.0 * u / L:
            return _ABSURD, i
    if abs(x[9]) >= 85.0 * np.pi / 180.0:
        return _ABSURD, 9
    if abs(x[8]) >= 0.5 * np.pi:
        return _ABSURD, 8
    return _OK, -1


@njit
def _store(X: np.ndarray, CMD: np.ndarray, row: int, x: np.ndarray, cmd: np.ndarray) -> None:
    for i in range(14):
        X[row, i] = x[i]
    for s in range(3):
        CMD[row, s] = cmd[s]


@njit
def _integrate(
    x0: np.ndarray,
    dt: float,
    nsteps: int,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
    servo: np.ndarray,
    sched_t: np.ndarray,
    sched_v: np.ndarray,
    sched_n: np.ndarray,
    zz_on: np.ndarray,
    zz_idx: np.ndarray,
    zz_maxexec: np.ndarray,
    zz_t0: np.ndarray,
    zz_amp: np.ndarray,
    zz_thr: np.ndarray,
    zz_dir: np.ndarray,
    X: np.ndarray,
    CMD: np.ndarray,
    EV: np.ndarray,
    W: np.ndarray,
    IW: np.ndarray,
) -> tuple[int, int, int, int]:
    """Integrate one run. Returns (status, step, state index, event count).

    X (nsteps+1, 14) and CMD (nsteps+1, 3) receive the grid states and commands;
    EV (MAX_EVENTS, 3) the events: (time, surface, new command). W (12, 14) and
    IW (4, 3) are zeroed work arrays (passed in: no array is allocated here, so the
    kernel compiles no numpy allocation of its own).

    Each output step is cut at the known-time events inside it (schedule switches,
    zigzag starts); a sub-step in which a zigzag reaches its switch angle is cut again
    at the switch (:func:`_locate`), so every command change falls on a sub-step
    boundary. The per-sub-step work stays in this loop: a call that takes the
    kernel's arrays costs more than the few lines it would hold (measured)."""
    x = W[0]
    for i in range(14):
        x[i] = x0[i]
    xn = W[1]
    k1 = W[2]
    k2 = W[3]
    k3 = W[4]
    k4 = W[5]
    tmp = W[6]
    cmd = W[7]
    phase = W[8]
    ref = W[9]
    g0s = W[10]
    g1s = W[11]
    cur = IW[0]
    execs = IW[1]
    started = IW[2]
    finished = IW[3]
    tiny = 1e-9 * dt
    u = phys[0]
    n_ev = 0
    # start events at t = 0 are applied before the first step
    for s in range(3):
        if zz_on[s] == 1 and zz_t0[s] <= tiny:
            n_ev = _start(s, 0.0, x, zz_idx, zz_amp, started, phase, execs, ref, EV, n_ev)
    _commands(0.0, tiny, sched_t, sched_v, sched_n, cur, zz_on, zz_amp, phase, cmd)
    _store(X, CMD, 0, x, cmd)
    t = 0.0
    for step in range(nsteps):
        t_end = (step + 1) * dt
        substeps = 0
        while t_end - t > tiny:
            substeps += 1
            if substeps > 1000:
                return _STALLED, step + 1, 0, n_ev
            _commands(t, tiny, sched_t, sched_v, sched_n, cur, zz_on, zz_amp, phase, cmd)
            t_ev = _next_known_event(t, t_end, tiny, zz_on, zz_t0, started, sched_t, sched_n, cur)
            h = t_ev - t
            _rk4(x, h, cmd, C, minv, phys, servo, k1, k2, k3, k4, tmp, xn)
            for i in range(14):
                if not np.isfinite(xn[i]):
                    return _NONFINITE, step + 1, i, n_ev
            # state events: zigzag reversals, earliest first (switch functions of
            # every surface are taken from the full sub-step before any search)
            for s in range(3):
                g0s[s] = _zz_g(x, s, zz_idx, zz_dir, zz_thr, phase, ref)
                g1s[s] = _zz_g(xn, s, zz_idx, zz_dir, zz_thr, phase, ref)
            s_hit = -1
            h_hit = h
            for s in range(3):
                if zz_on[s] == 1 and started[s] == 1 and finished[s] == 0 and g0s[s] < 0.0 and g1s[s] >= 0.0:
                    c = _locate(
                        x,
                        h,
                        g0s[s],
                        g1s[s],
                        s,
                        cmd,
                        C,
                        minv,
                        phys,
                        servo,
                        k1,
                        k2,
                        k3,
                        k4,
                        tmp,
                        xn,
                        zz_idx,
                        zz_dir,
                        zz_thr,
                        phase,
                        ref,
                    )
                    if c < h_hit:
                        h_hit = c
                        s_hit = s
            if s_hit >= 0:
                _rk4(x, h_hit, cmd, C, minv, phys, servo, k1, k2, k3, k4, tmp, xn)
                t = t + h_hit
                n_ev = _reverse(s_hit, t, zz_maxexec, zz_amp, execs, phase, finished, EV, n_ev)
            else:
                t = t_ev if t_ev < t_end else t_end
                for s in range(3):
                    if zz_on[s] == 1 and started[s] == 0 and zz_t0[s] <= t + tiny:
                        n_ev = _start(s, t, xn, zz_idx, zz_amp, started, phase, execs, ref, EV, n_ev)
            for i in range(14):
                x[i] = xn[i]
        t = t_end
        _commands(t, tiny, sched_t, sched_v, sched_n, cur, zz_on, zz_amp, phase, cmd)
        _store(X, CMD, step + 1, x, cmd)
        status, index = _diverged(x, u, phys[6])
        if status != _OK:
            return status, step + 1, index, n_ev
    return _OK, nsteps, -1, n_ev


@njit(parallel=True)
def _integrate_many(
    X0: np.ndarray,
    dt: float,
    nsteps: int,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
    servo: np.ndarray,
    sched_t: np.ndarray,
    sched_v: np.ndarray,
    sched_n: np.ndarray,
    zz_on: np.ndarray,
    zz_idx: np.ndarray,
    zz_maxexec: np.ndarray,
    zz_t0: np.ndarray,
    zz_amp: np.ndarray,
    zz_thr: np.ndarray,
    zz_dir: np.ndarray,
    X: np.ndarray,
    CMD: np.ndarray,
    EV: np.ndarray,
    STATUS: np.ndarray,
) -> None:
    for r in numba.prange(X0.shape[0]):
        W = np.zeros((12, 14))
        IW = np.zeros((4, 3), dtype=np.int64)
        st, stp, idx, nev = _integrate(
            X0[r],
            dt,
            nsteps,
            C[r],
            minv[r],
            phys[r],
            servo[r],
            sched_t[r],
            sched_v[r],
            sched_n[r],
            zz_on[r],
            zz_idx[r],
            zz_maxexec[r],
            zz_t0[r],
            zz_amp[r],
            zz_thr[r],
            zz_dir[r],
            X[r],
            CMD[r],
            EV[r],
            W,
            IW,
        )
        STATUS[r, 0] = st
        STATUS[r, 1] = stp
        STATUS[r, 2] = idx
        STATUS[r, 3] = nev


# ---- results ------------------------------------------------------------------------


@dataclass
class SimResult:
    """One simulated maneuver: time, all states, deflections, commands, true accelerations."""

    label: str
    vehicle: str
    speed: float  # m/s (constant surge u)
    dt: float
    L: float
    t: np.ndarray  # (n,)
    states: np.ndarray  # (n, 14), columns = dynamics.STATES
    commands: np.ndarray  # (n, 3) commanded deflections, rad
    accelerations: np.ndarray  # (n, 5) v_dot, w_dot, p_dot, q_dot, r_dot (true, from the model)
    events: np.ndarray  # (k, 3) time, surface index, new command (rad)
    maneuver: Maneuver | None = None
    noise: Mapping[str, float] = field(default_factory=dict)
    u: np.ndarray | None = None  # measured surge (n,), None = the constant ``speed``
    measurement: object | None = None  # the MeasurementModel that logged it (None: the truth)

    def __getitem__(self, name: str) -> np.ndarray:
        if name in STATE_INDEX:
            return self.states[:, STATE_INDEX[name]]
        if name in ACCELERATIONS:
            return self.accelerations[:, ACCELERATIONS.index(name)]
        if name in ("cmd_" + s for s in SURFACES):
            return self.commands[:, SURFACES.index(name[4:])]
        if name == "t":
            return self.t
        if name == "u":
            return np.full_like(self.t, self.speed) if self.u is None else self.u
        raise KeyError(name)

    @property
    def channels(self) -> tuple[str, ...]:
        return ("t",) + STATES + ACCELERATIONS + tuple("cmd_" + s for s in SURFACES)

    def to_columns(self) -> dict[str, np.ndarray]:
        return {name: self[name] for name in self.channels}


def _program_arrays(prog: Program) -> tuple:
    return (
        prog.sched_t,
        prog.sched_v,
        prog.sched_n,
        prog.zz_on,
        prog.zz_idx,
        prog.zz_maxexec,
        prog.zz_t0,
        prog.zz_amp,
        prog.zz_thr,
        prog.zz_dir,
    )


def _raise_status(status: int, step: int, index: int, dt: float, X: np.ndarray, label: str) -> None:
    if status == _OK:
        return
    t = step * dt
    name = STATES[index]
    value = X[step, index]
    if status == _NONFINITE:
        raise SimulationError(f"{label}: simulation diverged at t = {t:.2f} s: {name} became non-finite")
    if name in ("phi", "theta", "psi"):
        shown = f"{name} = {math.degrees(value):.1f} deg"
    else:
        shown = f"{name} = {value:.4g}"
    if status == _STALLED:
        raise SimulationError(
            f"{label}: simulation stalled at t = {t:.2f} s: more than 1000 "
            "command switches inside one time step (the model chatters)"
        )
    reason = {
        _NONFINITE: "became non-finite",
        _ABSURD: "left the physical range",
    }.get(status, "failed")
    extra = ""
    if name == "theta":
        extra = " (|theta| >= 85 deg: Euler angles are singular; the vehicle cannot do this maneuver)"
    elif name == "phi":
        extra = " (the vehicle capsized)"
    raise SimulationError(f"{label}: simulation diverged at t = {t:.2f} s: {shown} {reason}{extra}")


def initial_state(z0: float = 0.0, psi0: float = 0.0) -> np.ndarray:
    x0 = np.zeros(N_STATES)
    x0[STATE_INDEX["z"]] = z0
    x0[STATE_INDEX["psi"]] = psi0
    return x0


def _check_speed(speed: object) -> None:
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
        raise InputError(f"speed must be positive, got {speed!r}", field="speed", allowed="a speed > 0")


def _work() -> tuple[np.ndarray, np.ndarray]:
    """Zeroed work arrays of one :func:`_integrate` call (W (12, 14), IW (4, 3))."""
    return np.zeros((12, N_STATES)), np.zeros((4, 3), dtype=np.int64)


def simulate(
    vehicle: Vehicle, maneuver: Maneuver, speed: float, dt: float = DEFAULT_DT, x0: np.ndarray | None = None
) -> SimResult:
    """Simulate ``maneuver`` with ``vehicle`` at constant surge ``speed`` (m/s)."""
    _check_speed(speed)
    prog = maneuver.program(vehicle)
    n = check_steps(dt, prog.duration)
    params = kernel_params(vehicle, speed)
    phys = params.phys
    X = np.empty((n + 1, N_STATES))
    CMD = np.empty((n + 1, 3))
    EV = np.zeros((MAX_EVENTS, 3))
    start = initial_state() if x0 is None else np.asarray(x0, dtype=float)
    status, step, index, n_ev = _integrate(
        start,
        float(dt),
        n,
        params.C,
        params.minv,
        phys,
        params.servo,
        *_program_arrays(prog),
        X,
        CMD,
        EV,
        *_work(),
    )
    label = maneuver.label()
    _raise_status(status, step, index, dt, X, label)
    return _result(vehicle, maneuver, speed, dt, n, X, CMD, EV[:n_ev].copy(), params)


def _result(
    vehicle: Vehicle,
    maneuver: Maneuver,
    speed: float,
    dt: float,
    n: int,
    X: np.ndarray,
    CMD: np.ndarray,
    EV: np.ndarray,
    params: KernelParams,
    acc: np.ndarray | None = None,
) -> SimResult:
    t = np.arange(n + 1) * dt
    if acc is None:
        # the true accelerations at every logged state: the same right-hand side, evaluated
        # by numpy on all samples at once (no kernel to compile for it)
        acc = rates_many(X, CMD, params)[:, :5]
    return SimResult(
        maneuver.label(), vehicle.name, float(speed), float(dt), vehicle.L, t, X, CMD, acc, EV, maneuver
    )


def simulate_many(
    runs: Sequence[tuple],
    dt: float = DEFAULT_DT,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
    chunk: int = 64,
    errors: str = "raise",
) -> list[Any]:
    """Simulate many ``(vehicle, maneuver, speed)`` runs in compiled batches.

    A run may carry a fourth element, a ready :class:`Program` (the command
    program of another vehicle, e.g. the unperturbed one in a sensitivity study).

    All runs share ``dt``; runs of different length are padded to the longest
    in their batch and trimmed afterwards. Each result equals :func:`simulate`
    of the same run. ``progress`` gets a ``simulate`` :class:`~auvtui.progress.ProgressEvent` per batch and
    ``cancel`` (an Event) is checked between batches. With ``errors="return"`` a
    run that diverges gives its :class:`SimulationError` in its place instead of
    stopping the batch."""
    results: list[SimResult | SimulationError] = []
    total = len(runs)
    for start in range(0, total, chunk):
        if cancel is not None and cancel.is_set():
            raise Cancelled("simulation cancelled")
        batch = runs[start : start + chunk]
        for run in batch:
            _check_speed(run[2])
        progs = [run[3] if len(run) > 3 else run[1].program(run[0]) for run in batch]
        batch = [run[:3] for run in batch]
        ns = [check_steps(dt, p.duration) for p in progs]
        nmax = max(ns)
        params = [kernel_params(v, s) for v, _, s in batch]
        R = len(batch)
        K = max(p.sched_t.shape[1] for p in progs)

        def stack(
            getter: Callable[[Program], np.ndarray], dtype: type = float, pad_k: bool = False
        ) -> np.ndarray:
            arrays = []
            for p in progs:
                a = getter(p)
                if pad_k and a.shape[1] < K:
                    a = np.concatenate([a, np.zeros((3, K - a.shape[1]), dtype=a.dtype)], axis=1)
                arrays.append(a)
            return np.ascontiguousarray(np.stack(arrays).astype(dtype))

        prog_arrays = (
            stack(lambda p: p.sched_t, pad_k=True),
            stack(lambda p: p.sched_v, pad_k=True),
            stack(lambda p: p.sched_n, np.int64),
            stack(lambda p: p.zz_on, np.int64),
            stack(lambda p: p.zz_idx, np.int64),
            stack(lambda p: p.zz_maxexec, np.int64),
            stack(lambda p: p.zz_t0),
            stack(lambda p: p.zz_amp),
            stack(lambda p: p.zz_thr),
            stack(lambda p: p.zz_dir),
        )
        C = np.stack([p.C for p in params])
        minv = np.stack([p.minv for p in params])
        phys = np.stack([p.phys for p in params])
        servo = np.stack([p.servo for p in params])
        X0 = np.stack([initial_state() for _ in batch])
        X = np.empty((R, nmax + 1, N_STATES))
        CMD = np.empty((R, nmax + 1, 3))
        EV = np.zeros((R, MAX_EVENTS, 3))
        STATUS = np.zeros((R, 4), dtype=np.int64)
        # one compiled call per run length (runs of a call share the step count)
        for n in sorted(set(ns)):
            idx = [i for i, k in enumerate(ns) if k == n]
            sel = np.array(idx)
            sub = tuple(np.ascontiguousarray(a[sel]) for a in prog_arrays)
            Xs = np.empty((len(idx), n + 1, N_STATES))
            CMDs = np.empty((len(idx), n + 1, 3))
            EVs = np.zeros((len(idx), MAX_EVENTS, 3))
            STs = np.zeros((len(idx), 4), dtype=np.int64)
            if len(idx) >= PARALLEL_MIN_RUNS:
                _integrate_many(
                    np.ascontiguousarray(X0[sel]),
                    float(dt),
                    n,
                    np.ascontiguousarray(C[sel]),
                    np.ascontiguousarray(minv[sel]),
                    np.ascontiguousarray(phys[sel]),
                    np.ascontiguousarray(servo[sel]),
                    *sub,
                    Xs,
                    CMDs,
                    EVs,
                    STs,
                )
            else:
                # a few runs: the serial kernel simulate() uses (the same code; the parallel
                # kernel is compiled only when a call has many runs)
                for j, i in enumerate(idx):
                    st = _integrate(
                        X0[i],
                        float(dt),
                        n,
                        C[i],
                        minv[i],
                        phys[i],
                        servo[i],
                        *(a[j] for a in sub),
                        Xs[j],
                        CMDs[j],
                        EVs[j],
                        *_work(),
                    )
                    STs[j] = st
            for j, i in enumerate(idx):
                X[i, : n + 1] = Xs[j]
                CMD[i, : n + 1] = CMDs[j]
                EV[i] = EVs[j]
                STATUS[i] = STs[j]
        for j, (vehicle, maneuver, speed) in enumerate(batch):
            n = ns[j]
            try:
                _raise_status(
                    int(STATUS[j, 0]), int(STATUS[j, 1]), int(STATUS[j, 2]), dt, X[j], maneuver.label()
                )
            except SimulationError as exc:
                if errors != "return":
                    raise
                results.append(exc)
                continue
            results.append(
                _result(
                    vehicle,
                    maneuver,
                    speed,
                    dt,
                    n,
                    X[j, : n + 1].copy(),
                    CMD[j, : n + 1].copy(),
                    EV[j, : int(STATUS[j, 3])].copy(),
                    params[j],
                )
            )
        emit(progress, "simulate", len(results) / total, f"simulated {len(results)}/{total} runs")
    return results


# ---- measurement layer ----------------------------------------------------------------
