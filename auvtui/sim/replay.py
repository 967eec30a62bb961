"""Fly a model on a record's own inputs: the open-loop (replay) simulator.

Validation against a measured log and output-error refinement both need the
model's response to *what the vehicle actually did*: the logged surge u(t) and
the logged deflections dr, ds, db, from the record's initial state. No command
program, no servo model, no zigzag switching: the deflections are inputs.

Integration is classical RK4 on the record's own uniform grid (step ``dt``);
inputs between two samples are interpolated linearly, so the half-step stages
see the mean of the neighbouring samples. The right-hand side is the one of
Eq. (1)-(6), built from the same functions as :func:`auvtui.model.dynamics.state_rates`
(regressors, rigid-body and restoring terms, kinematics) with the deflections as
inputs and u set per stage, so the replay and the simulator cannot disagree on the
physics; only the hydrodynamic sum skips the zero entries of C (see ``_stage``).

A run that diverges (non-finite state, |v|, |w| > 10 U, a rate beyond 50 U/L,
|theta| >= 85 deg, |phi| >= 90 deg: the simulator's limits, U the record's mean
surge) is NaN from the failing sample on; its status says where and why.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numba
import numpy as np

from ..data.record import RECORD_STATES, Record
from ..errors import SimulationError
from ..model import dynamics
from ..model.dynamics import ALL_TERMS, DOFS, kinematics, regressors, rigid_body_restoring, state_rates
from ..model.vehicle import Vehicle, kernel_params
from .jitcache import kernel_jit

# the kernels below inline dynamics.py: their disk cache follows both files
njit = kernel_jit(__file__, dynamics)
_NX = len(RECORD_STATES)  # 11 rigid-body states
# status codes (the simulator's)
OK, NONFINITE, ABSURD = 0, 1, 2


#: the equation (row of C) of every term of dynamics.ALL_TERMS, in regressor order
_TERM_DOF = np.array([DOFS.index(t.dof) for t in ALL_TERMS], dtype=np.int64)
_N_TERMS = len(ALL_TERMS)


@njit
def _stage(
    x: np.ndarray,
    u: float,
    d: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
    f: np.ndarray,
    out: np.ndarray,
) -> None:
    """Rates of the 11 rigid-body states at state ``x`` with inputs (u, d): Eq. (1)-(6)
    from the building blocks of :mod:`auvtui.model.dynamics` (regressors, rigid-body and
    restoring terms, kinematics) with the deflections as inputs. The hydrodynamic sum
    takes each term in its own equation only (``C[dof(k), k]``; the other entries of a
    column are zero by construction): the same sums as ``hydrodynamic_forces`` without
    the zero products, bit for bit, at a third of the cost."""
    m, Ix, Iy, Iz, mgh, mzg = phys[1], phys[2], phys[3], phys[4], phys[5], phys[7]
    v, w, p, q, r = x[0], x[1], x[2], x[3], x[4]
    phi, theta, psi = x[8], x[9], x[10]
    reg = regressors(u, v, w, p, q, r, d[0], d[1], d[2])
    for i in range(5):
        f[i] = 0.0
    for k in range(_N_TERMS):
        j = _TERM_DOF[k]
        f[j] = f[j] + C[j, k] * reg[k]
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
def replay_kernel(
    x0: np.ndarray,
    dt: float,
    U: np.ndarray,
    D: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
    servo: np.ndarray,
    U_ref: float,
    X: np.ndarray,
) -> tuple[int, int, int]:
    """Integrate one model over the grid of ``U`` (n,) and ``D`` (n, 3) into
    ``X`` (n, 11). Returns (status, sample index, state index)."""
    n = U.shape[0]
    f = np.empty(5)
    x = x0.copy()
    tmp = np.empty(_NX)
    k1 = np.empty(_NX)
    k2 = np.empty(_NX)
    k3 = np.empty(_NX)
    k4 = np.empty(_NX)
    dm = np.empty(3)
    L = phys[6]
    for i in range(_NX):
        X[0, i] = x[i]
    for k in range(n - 1):
        um = 0.5 * (U[k] + U[k + 1])
        for s in range(3):
            dm[s] = 0.5 * (D[k, s] + D[k + 1, s])
        _stage(x, U[k], D[k], C, minv, phys, f, k1)
        for i in range(_NX):
            tmp[i] = x[i] + 0.5 * dt * k1[i]
        _stage(tmp, um, dm, C, minv, phys, f, k2)
        for i in range(_NX):
            tmp[i] = x[i] + 0.5 * dt * k2[i]
        _stage(tmp, um, dm, C, minv, phys, f, k3)
        for i in range(_NX):
            tmp[i] = x[i] + dt * k3[i]
        _stage(tmp, U[k + 1], D[k + 1], C, minv, phys, f, k4)
        status = 0
        bad = -1
        for i in range(_NX):
            x[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            if not np.isfinite(x[i]):
                status = 1
                bad = i
                break
        if status == 0:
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
        if status != 0:
            for j in range(k + 1, n):
                for i in range(_NX):
                    X[j, i] = np.nan
            return status, k + 1, bad
        for i in range(_NX):
            X[k + 1, i] = x[i]
    return 0, n - 1, -1


@njit(parallel=True)
def _replay_many(
    X0: np.ndarray,
    dt: float,
    U: np.ndarray,
    D: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
    servo: np.ndarray,
    U_ref: float,
    X: np.ndarray,
    STATUS: np.ndarray,
) -> None:
    for r in numba.prange(X0.shape[0]):
        st, k, i = replay_kernel(X0[r], dt, U, D, C[r], minv[r], phys[r], servo[r], U_ref, X[r])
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


def _inputs(record: Record) -> tuple[np.ndarray, np.ndarray]:
    U = np.ascontiguousarray(record.u, dtype=float)
    D = np.ascontiguousarray(np.nan_to_num(record.deflections, nan=0.0), dtype=float)
    if not np.all(np.isfinite(U)) or np.any(U <= 0):
        raise SimulationError(f"{record.label}: replay needs a positive, finite surge u(t)")
    return U, D


def replay_params(vehicle: Vehicle, speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    p = kernel_params(vehicle, speed)
    return p.C, p.minv, p.phys, p.servo


def _status(record: Record, st: np.ndarray) -> ReplayStatus:
    code, k, i = int(st[0]), int(st[1]), int(st[2])
    return ReplayStatus(code, k, RECORD_STATES[i] if i >= 0 else None, float(record.t[min(k, record.n - 1)]))


def replay_many(
    vehicles: Sequence[Vehicle], record: Record, x0: np.ndarray | None = None
) -> tuple[np.ndarray, list[ReplayStatus]]:
    """Fly every vehicle (e.g. coefficient sets perturbed for a Jacobian) on
    ``record``'s inputs from ``x0`` (default: its first sample). Returns the
    states (R, n, 11), NaN after a divergence, and one status per vehicle. Runs
    in parallel over the vehicles in one compiled call."""
    if not vehicles:
        return np.zeros((0, record.n, _NX)), []
    U, D = _inputs(record)
    start = record.initial_state() if x0 is None else np.asarray(x0, dtype=float)
    if start.shape != (_NX,):
        raise ValueError(f"x0 must have {_NX} states, got shape {start.shape}")
    U_ref = float(np.mean(U))
    params = [replay_params(v, U_ref) for v in vehicles]
    C = np.ascontiguousarray(np.stack([p[0] for p in params]))
    minv = np.ascontiguousarray(np.stack([p[1] for p in params]))
    phys = np.ascontiguousarray(np.stack([p[2] for p in params]))
    servo = np.ascontiguousarray(np.stack([p[3] for p in params]))
    R = len(vehicles)
    X0 = np.ascontiguousarray(np.repeat(start[None, :], R, axis=0))
    X = np.empty((R, record.n, _NX))
    STATUS = np.zeros((R, 3), dtype=np.int64)
    _replay_many(X0, float(record.dt), U, D, C, minv, phys, servo, U_ref, X, STATUS)
    return X, [_status(record, STATUS[r]) for r in range(R)]


def replay(
    vehicle: Vehicle,
    record: Record,
    x0: np.ndarray | None = None,
    *,
    label: str | None = None,
    errors: str = "raise",
) -> Record:
    """``vehicle`` flown on ``record``'s inputs, as a Record on the same grid
    (same t, u and deflections; states and accelerations from the model).

    A divergence raises :class:`SimulationError` naming the time and the state,
    or with ``errors="return"`` gives NaN states from there on (``meta["status"]``)."""
    U, D = _inputs(record)
    start = record.initial_state() if x0 is None else np.asarray(x0, dtype=float)
    if start.shape != (_NX,):
        raise ValueError(f"x0 must have {_NX} states, got shape {start.shape}")
    U_ref = float(np.mean(U))
    C, minv, phys, servo = replay_params(vehicle, U_ref)
    X = np.empty((record.n, _NX))
    st = np.array(
        replay_kernel(np.ascontiguousarray(start), float(record.dt), U, D, C, minv, phys, servo, U_ref, X)
    )
    status = _status(record, st)
    name = label or f"{record.label} ({vehicle.name})"
    if not status.ok and errors == "raise":
        raise SimulationError(status.message(name))
    acc = _accelerations(X, U, D, C, minv, phys, servo)
    return replace(
        record,
        label=name,
        states=X,
        vehicle=vehicle.name,
        accelerations=acc,
        source="simulated",
        present=frozenset(record.present) | {"x", "y", "z"},
        meta={**record.meta, "replay_of": record.label, "status": status},
    )


def _accelerations(
    X: np.ndarray,
    U: np.ndarray,
    D: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    phys: np.ndarray,
    servo: np.ndarray,
) -> np.ndarray:
    """Model accelerations v_dot .. r_dot at every replayed sample (numpy, elementwise)."""
    full = np.concatenate([X, D], axis=1).T
    ph = np.broadcast_arrays(*([U] + [np.full_like(U, c) for c in phys[1:]]))
    rates = state_rates(full, D.T, C, minv, ph, servo)
    return np.stack([np.asarray(rates[i], dtype=float) for i in range(5)], axis=1)
