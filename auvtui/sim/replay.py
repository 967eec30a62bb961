"""Fly a model on a record's own inputs: the open-loop (replay) simulator.

Validation against a measured log and output-error refinement both need the
model's response to *what the vehicle actually did*: the logged surge u(t), the
logged deflections dr, ds, db and, when logged, the propeller speed (``rpm``), from
the record's initial state. No command program, no zigzag switching: the
deflections are inputs.

Integration is classical RK4 on the record's own uniform grid (step ``dt``). RK4 reads
the inputs at each sample and at the midpoints t_k + dt/2 between samples; the midpoint
values are the inputs' reconstruction between samples (:mod:`auvtui.sim.inputs`: linear
interpolation, or the servo path of :data:`auvtui.sim.inputs.RECONSTRUCTIONS`). The
right-hand side is the one of Eq. (1)-(6), built from the same functions as
:func:`auvtui.model.dynamics.state_rates` (regressors, rigid-body and restoring terms,
kinematics) with the deflections as inputs and u set per stage, so the replay and the
simulator cannot disagree on the physics; only the hydrodynamic sum skips the zero
entries of C (see ``_stage``).

With ``surge=True`` (a session's ``identification.model: 6dof``) the replay flies u as
well: the surge equation of :mod:`auvtui.model.dynamics` (6x6 Eq. 1, thrust from the
propeller speed) makes u a state, started at the record's first value; the logged u is
then only compared with, never used. A replay can also give the model's accelerations
v_dot .. r_dot at every sample (the accelerometer channels the refinement compares).

A run that diverges (non-finite state, |v|, |w| > 10 U, a rate beyond 50 U/L,
|theta| >= 85 deg, |phi| >= 90 deg, in 6-DOF |u| > 10 U: the simulator's limits, U the
record's mean surge) is NaN from the failing sample on; its status says where and why.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numba
import numpy as np

from ..data.record import RECORD_STATES, Record
from ..errors import SimulationError
from ..model import dynamics
from ..model.dynamics import (
    BASE_TERMS,
    DOFS6,
    EXTRA_TERMS,
    accelerations6,
    attitude_rates,
    extra_regressors,
    kinematics,
    regressors,
    rigid_body_restoring,
    state_rates,
)
from ..model.vehicle import Vehicle, kernel_params
from .inputs import input_arrays
from .jitcache import kernel_jit

# the kernels below inline dynamics.py: their disk cache follows both files
njit = kernel_jit(__file__, dynamics)
_NX = len(RECORD_STATES)  # 11 rigid-body states
#: the replay's state names: the 11 rigid-body states, then u (a state in 6-DOF)
REPLAY_STATES: tuple[str, ...] = RECORD_STATES + ("u",)
#: the model accelerations a replay can give after the states (``accelerations=True``)
REPLAY_ACCELERATIONS: tuple[str, ...] = dynamics.ACCELERATIONS
# status codes (the simulator's)
OK, NONFINITE, ABSURD = 0, 1, 2


#: the equation (row of C) of every term, in regressor order: the seed's terms, the extra ones
_BASE_DOF = np.array([DOFS6.index(t.dof) for t in BASE_TERMS], dtype=np.int64)
_N_BASE = len(BASE_TERMS)
_EXTRA_DOF = np.array([DOFS6.index(t.dof) for t in EXTRA_TERMS], dtype=np.int64)
_N_EXTRA = len(EXTRA_TERMS)


def columns(surge: bool, accelerations: bool) -> tuple[str, ...]:
    """The columns of a replay's state array: the 11 rigid-body states, u in 6-DOF, then
    v_dot .. r_dot when the accelerations are asked for."""
    return RECORD_STATES + (("u",) if surge else ()) + (REPLAY_ACCELERATIONS if accelerations else ())


@njit
def _stage5x(
    x: np.ndarray,
    ui: float,
    dr: float,
    ds: float,
    db: float,
    n: float,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
    f: np.ndarray,
    out: np.ndarray,
) -> None:
    """Rates of the 11 rigid-body states at state ``x`` with inputs ``ui`` (u), ``dr``, ``ds``,
    ``db`` and ``n`` (the propeller speed), u an input: Eq. (1)-(6) from the building blocks of
    :mod:`auvtui.model.dynamics` with the deflections as inputs. The hydrodynamic sum
    takes each term in its own equation only (``C[dof(k), k]``; the other entries of a
    column are zero by construction): the same sums as ``hydrodynamic_forces`` without
    the zero products, bit for bit, at a third of the cost; the terms of EXTRA_TERMS only
    when the vehicle has one (``phys[9]``) or flies surge."""
    m, Ix, Iy, Iz, mgh, mzg, c = phys[1], phys[2], phys[3], phys[4], phys[5], phys[7], phys[8]
    v, w, p, q, r = x[0], x[1], x[2], x[3], x[4]
    phi, theta, psi = x[8], x[9], x[10]
    u = ui
    reg = regressors(u, v, w, p, q, r, dr, ds, db)
    for i in range(6):
        f[i] = 0.0
    for k in range(_N_BASE):
        j = _BASE_DOF[k]
        f[j] = f[j] + C[j, k] * reg[k]
    ereg = extra_regressors(u, v, w, p, q, r, dr, ds, db, n, phi, theta, c, phys[10])
    for k in range(_N_EXTRA):
        j = _EXTRA_DOF[k]
        f[j] = f[j] + C[j, _N_BASE + k] * ereg[k]
    gY, gZ, gK, gM, gN = rigid_body_restoring(u, v, w, p, q, r, phi, theta, m, Ix, Iy, Iz, mgh, mzg)
    f0, f1, f2, f3, f4 = f[0] + gY, f[1] + gZ, f[2] + gK, f[3] + gM, f[4] + gN
    for i in range(5):
        out[i] = minv[i, 0] * f0 + minv[i, 1] * f1 + minv[i, 2] * f2 + minv[i, 3] * f3 + minv[i, 4] * f4
    xd, yd, zd, phid, thetad, psid = kinematics(u, v, w, p, q, r, phi, theta, psi)
    out[5] = xd
    out[6] = yd
    out[7] = zd
    out[8] = phid
    out[9] = thetad
    out[10] = psid


@njit
def _stage6(
    x: np.ndarray,
    ui: float,
    dr: float,
    ds: float,
    db: float,
    n: float,
    C: np.ndarray,
    minv: np.ndarray,
    minv6: np.ndarray,
    phys: np.ndarray,
    f: np.ndarray,
    out: np.ndarray,
) -> None:
    """Rates of the rigid-body states and of u (out[11]) at state ``x`` (u in x[11]; ``ui``
    unused) with the deflections ``dr``, ``ds``, ``db`` and ``n``: the 6-DOF Eq. (1)-(6) and
    the surge equation from the building blocks of
    :mod:`auvtui.model.dynamics` with the deflections as inputs. The hydrodynamic sum
    takes each term in its own equation only (``C[dof(k), k]``; the other entries of a
    column are zero by construction): the same sums as ``hydrodynamic_forces`` without
    the zero products, bit for bit, at a third of the cost; the terms of EXTRA_TERMS only
    when the vehicle has one (``phys[9]``) or flies surge."""
    m, Ix, Iy, Iz, mgh, mzg, c = phys[1], phys[2], phys[3], phys[4], phys[5], phys[7], phys[8]
    v, w, p, q, r = x[0], x[1], x[2], x[3], x[4]
    phi, theta, psi = x[8], x[9], x[10]
    u = x[11]
    reg = regressors(u, v, w, p, q, r, dr, ds, db)
    for i in range(6):
        f[i] = 0.0
    for k in range(_N_BASE):
        j = _BASE_DOF[k]
        f[j] = f[j] + C[j, k] * reg[k]
    ereg = extra_regressors(u, v, w, p, q, r, dr, ds, db, n, phi, theta, c, phys[10])
    for k in range(_N_EXTRA):
        j = _EXTRA_DOF[k]
        f[j] = f[j] + C[j, _N_BASE + k] * ereg[k]
    gY, gZ, gK, gM, gN = rigid_body_restoring(u, v, w, p, q, r, phi, theta, m, Ix, Iy, Iz, mgh, mzg)
    f0, f1, f2, f3, f4 = f[0] + gY, f[1] + gZ, f[2] + gK, f[3] + gM, f[4] + gN
    f5 = f[5] + dynamics.surge_rigid_body(u, v, w, p, q, r, m, mzg)
    for i in range(6):
        out[i if i < 5 else 11] = (
            minv6[i, 0] * f0
            + minv6[i, 1] * f1
            + minv6[i, 2] * f2
            + minv6[i, 3] * f3
            + minv6[i, 4] * f4
            + minv6[i, 5] * f5
        )
    xd, yd, zd, phid, thetad, psid = kinematics(u, v, w, p, q, r, phi, theta, psi)
    out[5] = xd
    out[6] = yd
    out[7] = zd
    out[8] = phid
    out[9] = thetad
    out[10] = psid


@njit
def _stage(
    x: np.ndarray,
    ui: float,
    dr: float,
    ds: float,
    db: float,
    n: float,
    C: np.ndarray,
    minv: np.ndarray,
    minv6: np.ndarray,
    phys: np.ndarray,
    f: np.ndarray,
    out: np.ndarray,
    surge: bool,
) -> None:
    """:func:`_stage6` when ``surge`` is flown, else :func:`_stage5x`."""
    if surge:
        _stage6(x, ui, dr, ds, db, n, C, minv, minv6, phys, f, out)
    else:
        _stage5x(x, ui, dr, ds, db, n, C, minv, phys, f, out)


@njit
def _checks(x: np.ndarray, U_ref: float, L: float, surge: bool) -> tuple[int, int]:
    """(status, state index) of a replay state after a step: the simulator's limits."""
    for i in range(_NX):
        if not np.isfinite(x[i]):
            return 1, i
    if surge and not np.isfinite(x[11]):
        return 1, 11
    status, bad = 0, -1
    for i in range(2):
        if abs(x[i]) > 10.0 * U_ref:
            status, bad = 2, i
    for i in range(2, 5):
        if abs(x[i]) > 50.0 * U_ref / L:
            status, bad = 2, i
    if abs(x[9]) >= 85.0 * np.pi / 180.0:
        status, bad = 2, 9
    if abs(x[8]) >= 0.5 * np.pi:
        status, bad = 2, 8
    if surge and abs(x[11]) > 10.0 * U_ref:
        status, bad = 2, 11
    return status, bad


@njit
def _replay5(  # noqa: C901 - the four RK4 stages in one compiled loop body
    x0: np.ndarray,
    dt: float,
    IN: np.ndarray,
    INM: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
    U_ref: float,
    X: np.ndarray,
    xy: bool,
) -> tuple[int, int, int]:
    """:func:`replay_kernel` of the seed's 5-DOF model and terms without accelerations (X
    (n, 11)): the default path, kept free of the extra terms, surge and acceleration branches. An empty ``INM``
    means linear inputs (the midpoints are the means of the neighbouring samples).

    The four stages are one loop body (a function called per stage took its arrays'
    reference counts and its call, a quarter of the step): the rates of the seed's five
    equations and terms at (state, u, dr, ds, db), Eq. (1)-(6) from the building blocks of
    :mod:`auvtui.model.dynamics` with the deflections as inputs. The hydrodynamic sum takes
    each term in its own equation only (``C[dof(k), k]``; the other entries of a column are
    zero by construction): the same sums as ``hydrodynamic_forces`` without the zero
    products, bit for bit, at a third of the cost. ``xy=False``: x and y stay at their
    start values (:func:`auvtui.model.dynamics.attitude_rates`)."""
    n = IN.shape[0]
    linear = INM.shape[0] == 0
    m, Ix, Iy, Iz, mgh, mzg = phys[1], phys[2], phys[3], phys[4], phys[5], phys[7]
    L = phys[6]
    f = np.empty(6)
    x = np.empty(_NX)
    for i in range(_NX):
        x[i] = x0[i]
    tmp = np.empty(_NX)
    K = np.empty((4, _NX))
    for i in range(_NX):
        X[0, i] = x[i]
    for k in range(n - 1):
        j = k + 1
        if linear:  # the mean of the neighbouring samples (no array of midpoints to read)
            um = 0.5 * (IN[k, 0] + IN[j, 0])
            drm = 0.5 * (IN[k, 1] + IN[j, 1])
            dsm = 0.5 * (IN[k, 2] + IN[j, 2])
            dbm = 0.5 * (IN[k, 3] + IN[j, 3])
        else:
            um, drm, dsm, dbm = INM[k, 0], INM[k, 1], INM[k, 2], INM[k, 3]
        for s in range(4):
            if s == 0:
                for i in range(_NX):
                    tmp[i] = x[i]
                u, dr, ds, db = IN[k, 0], IN[k, 1], IN[k, 2], IN[k, 3]
            elif s == 3:
                for i in range(_NX):
                    tmp[i] = x[i] + dt * K[2, i]
                u, dr, ds, db = IN[j, 0], IN[j, 1], IN[j, 2], IN[j, 3]
            else:
                for i in range(_NX):
                    tmp[i] = x[i] + 0.5 * dt * K[s - 1, i]
                u, dr, ds, db = um, drm, dsm, dbm
            # the rates at (tmp, u, dr, ds, db) into K[s]
            v, w, p, q, r = tmp[0], tmp[1], tmp[2], tmp[3], tmp[4]
            phi, theta, psi = tmp[8], tmp[9], tmp[10]
            reg = regressors(u, v, w, p, q, r, dr, ds, db)
            for i in range(6):
                f[i] = 0.0
            for t in range(_N_BASE):
                d = _BASE_DOF[t]
                f[d] = f[d] + C[d, t] * reg[t]
            gY, gZ, gK, gM, gN = rigid_body_restoring(u, v, w, p, q, r, phi, theta, m, Ix, Iy, Iz, mgh, mzg)
            f0, f1, f2, f3, f4 = f[0] + gY, f[1] + gZ, f[2] + gK, f[3] + gM, f[4] + gN
            for i in range(5):
                K[s, i] = (
                    minv[i, 0] * f0 + minv[i, 1] * f1 + minv[i, 2] * f2 + minv[i, 3] * f3 + minv[i, 4] * f4
                )
            if xy:
                xd, yd, zd, phid, thetad, psid = kinematics(u, v, w, p, q, r, phi, theta, psi)
                K[s, 5] = xd
                K[s, 6] = yd
            else:  # x and y feed nothing else: their rates (psi's sine and cosine) skipped
                zd, phid, thetad, psid = attitude_rates(
                    u, v, w, p, q, r, np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
                )
                K[s, 5] = 0.0
                K[s, 6] = 0.0
            K[s, 7] = zd
            K[s, 8] = phid
            K[s, 9] = thetad
            K[s, 10] = psid
        status = 0
        bad = -1
        for i in range(_NX):
            x[i] = x[i] + dt / 6.0 * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])
            if not np.isfinite(x[i]):
                status = 1
                bad = i
                break
        if status == 0:
            status, bad = _checks(x, U_ref, L, False)
        if status != 0:
            for jj in range(k + 1, n):
                for i in range(_NX):
                    X[jj, i] = np.nan
            return status, k + 1, bad
        for i in range(_NX):
            X[k + 1, i] = x[i]
    return 0, n - 1, -1


@njit
def replay_kernel(  # noqa: C901 - one RK4 loop for surge and accelerations, in one compiled kernel
    x0: np.ndarray,
    dt: float,
    IN: np.ndarray,
    INM: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    minv6: np.ndarray,
    phys: np.ndarray,
    U_ref: float,
    X: np.ndarray,
    xy: bool = True,
) -> tuple[int, int, int]:
    """Integrate one model over the grid of the inputs ``IN`` (n, 5: u, dr, ds, db, n in
    rev/s at the samples; ``INM`` the same at the midpoints, row k at t_k + dt/2, or empty
    (0, 5) for linear inputs: the means of the neighbouring samples) into
    ``X`` (n, m). m = 11: the 5-DOF states; 12: 6-DOF, u in column 11 (from ``x0[11]``);
    + 5: the model accelerations v_dot .. r_dot at each sample after them. Returns
    (status, sample index, state index). The RK4 loops run over the 11 rigid-body states
    (a constant: the compiler unrolls them), u and the accelerations beside them; the
    default 5-DOF path is :func:`_replay5`, where ``xy=False`` leaves x and y at their start
    values (they feed no other state; the refinement compares neither)."""
    n = IN.shape[0]
    m = X.shape[1]
    if m == _NX and phys[9] == 0.0:
        return _replay5(x0, dt, IN, INM, C, minv, phys, U_ref, X, xy)
    surge = m == 12 or m == 17
    ns = 12 if surge else 11
    acc = m > 12
    f = np.empty(6)
    x = np.empty(12)
    for i in range(12):
        x[i] = x0[i] if i < x0.shape[0] else 0.0
    if not surge:
        x[11] = IN[0, 0]
    tmp = np.empty(12)
    k1 = np.zeros(12)
    k2 = np.zeros(12)
    k3 = np.zeros(12)
    k4 = np.zeros(12)
    L = phys[6]
    for i in range(_NX):
        X[0, i] = x[i]
    if surge:
        X[0, 11] = x[11]
    for k in range(n - 1):
        _stage(x, IN[k, 0], IN[k, 1], IN[k, 2], IN[k, 3], IN[k, 4], C, minv, minv6, phys, f, k1, surge)
        if acc:
            for i in range(5):
                X[k, ns + i] = k1[i]
        for i in range(_NX):
            tmp[i] = x[i] + 0.5 * dt * k1[i]
        if surge:
            tmp[11] = x[11] + 0.5 * dt * k1[11]
        if INM.shape[0] == 0:  # linear inputs
            um = 0.5 * (IN[k, 0] + IN[k + 1, 0])
            drm = 0.5 * (IN[k, 1] + IN[k + 1, 1])
            dsm = 0.5 * (IN[k, 2] + IN[k + 1, 2])
            dbm = 0.5 * (IN[k, 3] + IN[k + 1, 3])
            nm = 0.5 * (IN[k, 4] + IN[k + 1, 4])
        else:
            um, drm, dsm, dbm, nm = INM[k, 0], INM[k, 1], INM[k, 2], INM[k, 3], INM[k, 4]
        _stage(tmp, um, drm, dsm, dbm, nm, C, minv, minv6, phys, f, k2, surge)
        for i in range(_NX):
            tmp[i] = x[i] + 0.5 * dt * k2[i]
        if surge:
            tmp[11] = x[11] + 0.5 * dt * k2[11]
        _stage(tmp, um, drm, dsm, dbm, nm, C, minv, minv6, phys, f, k3, surge)
        for i in range(_NX):
            tmp[i] = x[i] + dt * k3[i]
        if surge:
            tmp[11] = x[11] + dt * k3[11]
        j = k + 1
        _stage(tmp, IN[j, 0], IN[j, 1], IN[j, 2], IN[j, 3], IN[j, 4], C, minv, minv6, phys, f, k4, surge)
        for i in range(_NX):
            x[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if surge:
            x[11] = x[11] + dt / 6.0 * (k1[11] + 2.0 * k2[11] + 2.0 * k3[11] + k4[11])
        status, bad = _checks(x, U_ref, L, surge)
        if status != 0:
            for j in range(k + 1, n):
                for i in range(m):
                    X[j, i] = np.nan
            return status, k + 1, bad
        for i in range(_NX):
            X[k + 1, i] = x[i]
        if surge:
            X[k + 1, 11] = x[11]
    if acc:
        j = n - 1
        _stage(x, IN[j, 0], IN[j, 1], IN[j, 2], IN[j, 3], IN[j, 4], C, minv, minv6, phys, f, k1, surge)
        for i in range(5):
            X[n - 1, ns + i] = k1[i]
    return 0, n - 1, -1


@njit(parallel=True)
def _replay_many(
    X0: np.ndarray,
    dt: float,
    IN: np.ndarray,
    INM: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    minv6: np.ndarray,
    phys: np.ndarray,
    U_ref: float,
    X: np.ndarray,
    STATUS: np.ndarray,
) -> None:
    for r in numba.prange(X0.shape[0]):
        st, k, i = replay_kernel(X0[r], dt, IN, INM, C[r], minv[r], minv6[r], phys[r], U_ref, X[r])
        STATUS[r, 0] = st
        STATUS[r, 1] = k
        STATUS[r, 2] = i


@dataclass(frozen=True)
class ReplayStatus:
    """How a replay ended: ``ok``, or where (time, state) and why it diverged."""

    code: int
    sample: int
    state: str | None
    time: float

    @property
    def ok(self) -> bool:
        return self.code == OK

    def message(self, label: str = "") -> str:
        if self.ok:
            return "ok"
        why = "became non-finite" if self.code == NONFINITE else "left the physical range"
        head = f"{label}: " if label else ""
        return f"{head}replay diverged at t = {self.time:.2f} s: {self.state} {why}"


def replay_params(vehicle: Vehicle, speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(C, minv, minv6, phys) of ``vehicle`` for the replay kernel."""
    p = kernel_params(vehicle, speed)
    assert p.minv6 is not None
    return p.C, p.minv, p.minv6, p.phys


def _status(record: Record, st: np.ndarray) -> ReplayStatus:
    code, k, i = int(st[0]), int(st[1]), int(st[2])
    return ReplayStatus(code, k, REPLAY_STATES[i] if i >= 0 else None, float(record.t[min(k, record.n - 1)]))


def _start(record: Record, x0: np.ndarray | None) -> np.ndarray:
    """The 12-entry start (11 states and u) of a replay of ``record``."""
    start = record.initial_state() if x0 is None else np.asarray(x0, dtype=float)
    if start.shape == (_NX,):
        start = np.append(start, float(record.u[0]))
    if start.shape != (_NX + 1,):
        raise ValueError(f"x0 must have {_NX} or {_NX + 1} states, got shape {start.shape}")
    return np.ascontiguousarray(start)


def replay_many(
    vehicles: Sequence[Vehicle],
    record: Record,
    x0: np.ndarray | None = None,
    *,
    surge: bool = False,
    reconstruction: str = "linear",
) -> tuple[np.ndarray, list[ReplayStatus]]:
    """Fly every vehicle (e.g. coefficient sets perturbed for a Jacobian) on
    ``record``'s inputs from ``x0`` (default: its first sample). Returns the
    states (R, n, 11; 12 with u when ``surge``), NaN after a divergence, and one status
    per vehicle. Runs in parallel over the vehicles in one compiled call."""
    nx = _NX + (1 if surge else 0)
    if not vehicles:
        return np.zeros((0, record.n, nx)), []
    IN, INM = input_arrays(record, reconstruction, vehicles[0])
    start = _start(record, x0)
    U_ref = float(np.mean(record.u))
    params = [replay_params(v, U_ref) for v in vehicles]
    C, minv, minv6, phys = (np.ascontiguousarray(np.stack([p[i] for p in params])) for i in range(4))
    R = len(vehicles)
    X0 = np.ascontiguousarray(np.repeat(start[None, :], R, axis=0))
    X = np.empty((R, record.n, nx))
    STATUS = np.zeros((R, 3), dtype=np.int64)
    _replay_many(X0, float(record.dt), IN, INM, C, minv, minv6, phys, U_ref, X, STATUS)
    return X, [_status(record, STATUS[r]) for r in range(R)]


def replay(
    vehicle: Vehicle,
    record: Record,
    x0: np.ndarray | None = None,
    *,
    label: str | None = None,
    errors: str = "raise",
    surge: bool = False,
    reconstruction: str = "linear",
) -> Record:
    """``vehicle`` flown on ``record``'s inputs, as a Record on the same grid
    (same t and deflections, u as logged or, with ``surge``, as flown; states and
    accelerations from the model). ``reconstruction`` names how the inputs are
    reconstructed between samples (:data:`auvtui.sim.inputs.RECONSTRUCTIONS`).

    A divergence raises :class:`SimulationError` naming the time and the state,
    or with ``errors="return"`` gives NaN states from there on (``meta["status"]``)."""
    IN, INM = input_arrays(record, reconstruction, vehicle)
    start = _start(record, x0)
    U_ref = float(np.mean(record.u))
    C, minv, minv6, phys = replay_params(vehicle, U_ref)
    X = np.empty((record.n, _NX + (1 if surge else 0)))
    st = np.array(replay_kernel(start, float(record.dt), IN, INM, C, minv, minv6, phys, U_ref, X))
    status = _status(record, st)
    name = label or f"{record.label} ({vehicle.name})"
    if not status.ok and errors == "raise":
        raise SimulationError(status.message(name))
    U = X[:, _NX].copy() if surge else IN[:, 0]
    D = IN[:, 1:4]
    if surge:
        acc = _accelerations6(X, IN, C, minv6, phys)
    else:
        acc = _accelerations(X, IN[:, 0], D, IN[:, 4], C, minv, phys)
    out = replace(
        record,
        label=name,
        states=np.ascontiguousarray(X[:, :_NX]),
        vehicle=vehicle.name,
        accelerations=acc,
        source="simulated",
        present=frozenset(record.present) | {"x", "y", "z"},
        meta={**record.meta, "replay_of": record.label, "status": status},
    )
    if surge:
        out = replace(out, u=U, meta={**out.meta, "surge": "flown"})
    return out


def _accelerations(
    X: np.ndarray,
    U: np.ndarray,
    D: np.ndarray,
    N: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
) -> np.ndarray:
    """Model accelerations v_dot .. r_dot at every replayed sample (numpy, elementwise).
    The terms of EXTRA_TERMS are added here with the logged propeller speed."""
    full = np.concatenate([X[:, :_NX], D], axis=1).T
    ph = [U] + [np.full_like(U, c) for c in phys[1:9]] + [0.0, phys[10]]
    rates = state_rates(full, D.T, C, minv, ph, np.ones((3, 3)))
    acc = np.stack([np.asarray(rates[i], dtype=float) for i in range(5)], axis=1)
    if phys[9] != 0.0:
        # with the extra terms the logged propeller speed counts: the 6-DOF path without
        # its surge row gives the same five accelerations of the seed's 5x5 Eq. (1)
        v, w, p, q, r = (X[:, i] for i in range(5))
        phi, theta = X[:, 8], X[:, 9]
        Cm = C.copy()
        Cm[5] = 0.0
        big = np.zeros((6, 6))
        big[:5, :5] = minv
        out = accelerations6(
            v, w, p, q, r, phi, theta, D[:, 0], D[:, 1], D[:, 2], U, N, Cm, big, *_masses(phys)
        )
        acc = np.stack([np.asarray(out[i], dtype=float) for i in range(5)], axis=1)
    return acc


def _masses(phys: np.ndarray) -> tuple[float, float, float, float, float, float, float, float]:
    """(m, Ix, Iy, Iz, m g h, m z_G, c, strip length) of ``phys``: the constants accelerations6 takes."""
    return (
        float(phys[1]),
        float(phys[2]),
        float(phys[3]),
        float(phys[4]),
        float(phys[5]),
        float(phys[7]),
        float(phys[8]),
        float(phys[10]),
    )


def _accelerations6(
    X: np.ndarray, IN: np.ndarray, C: np.ndarray, minv6: np.ndarray, phys: np.ndarray
) -> np.ndarray:
    """Model accelerations v_dot .. r_dot at every sample of a 6-DOF replay (numpy)."""
    v, w, p, q, r = (X[:, i] for i in range(5))
    out = accelerations6(
        v,
        w,
        p,
        q,
        r,
        X[:, 8],
        X[:, 9],
        IN[:, 1],
        IN[:, 2],
        IN[:, 3],
        X[:, _NX],
        IN[:, 4],
        C,
        minv6,
        *_masses(phys),
    )
    return np.stack([np.asarray(out[i], dtype=float) for i in range(5)], axis=1)
