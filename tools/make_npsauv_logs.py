"""Make foreign test data of the NPS AUV II: the full nonlinear model of Healey & Lienard (1993).

auvtui's ``npsauv2`` prior is the seed paper's 5-DOF constant-surge model with quadratic terms
standing in for the cross-flow drag. The vehicle flown here is the published 6-DOF model itself,
written for this project from the paper (A. J. Healey and D. Lienard, "Multivariable sliding mode
control for autonomous diving and steering of unmanned underwater vehicles", IEEE J. Oceanic
Eng. 18(3):327-339, 1993, equations and coefficient table of its appendix; the MSS toolbox's
npsauv.m was read to check conventions, no code was taken). It differs from the prior in:

* surge is a state: the surge equation with its velocity, fin-drag and control terms, and the
  propeller thrust X'_prop = Cd0 (eta|eta| - 1), eta = 0.012 n / u (n in rad/s: 2459 rpm at
  6 kn), whose self-propulsion ratio also scales the wake terms through
  eps(n) = -1 + (sqrt(C_t + 1) - 1) / (sqrt(C_t1 + 1) - 1), C_t = 0.008 L^2 eta|eta| / 2;
* cross-flow drag is the strip integral over the hull (Cdy = 0.5, Cdz = 0.6, sections 0.53 m
  high and wide, 16-point Gauss-Legendre over the length), coupling sway and heave through
  the local cross-flow speed, not a sum of quadratic terms;
* the terms the seed model lacks: Y_vq, Y_wr, Y_vw, Y_pq, Y_qr, Z_vp, Z_vr, Z_pp, Z_pr, Z_rr,
  K_vq, K_wp, K_wr, K_vw, K_pq, K_qr, M_vp, M_vr, M_pp, M_pr, M_rr, N_p, N_vq, N_wp, N_wr,
  N_vw, N_pq, N_qr, the eps(n) wake terms, products of inertia (I_xy = I_yz = I_xz = -13.58
  kg m^2) and the full z_G coupling of the rigid-body equations;
* fins through first-order servos (0.1 s) saturating at 20 deg; two bow planes driven together
  (the log's db is each plane's angle, as the prior's Z_db = 2 Z_db/2 expects).

Fin signs are the paper's and the prior's (a positive rudder turns to port, a positive stern
plane dives): the sessions need no ``scale:``. Integration: classical RK4 at ``--dt`` (0.01 s);
logs at 50 Hz in the canonical CSV (as tools/make_foreign_logs.py, whose writers this script
uses), noise-free in ``OUT/clean`` and with the same sensor noise in ``OUT/noisy``.

    python tools/make_npsauv_logs.py --out /work/foreign/npsauv
    python tools/make_npsauv_logs.py --out DIR --perturb-seed 3   # coefficients scaled 0.8-1.2

Maneuvers (speeds scaled from the REMUS set by 3.09 / 2.0): zigzags 10/10 and 20/20 both sides
at 6 kn (3.09 m/s), 1.79 and 3.91 m/s; turns 10 and 20 deg both sides; a vertical zigzag 10/10
(stern planes); a rudder + stern + bow multistep; an rpm step 3.09 -> 1.70 m/s with rudder
steps; a heading and depth PID autopilot run with set-point changes.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import make_foreign_logs as common

DEG = common.DEG
LOG_HZ = common.LOG_HZ
Z0 = 30.0

# ---- the vehicle (Healey & Lienard 1993, appendix table) -----------------------------------

L = 5.3
RHO = 1025.0
G = 9.81
WEIGHT = 53400.0
BUOYANCY = 53400.0
MASS = WEIGHT / G
R_G = np.array([0.0, 0.0, 0.061])
INERTIA = {"Ix": 2038.0, "Iy": 13587.0, "Iz": 13587.0, "Ixy": -13.58, "Iyz": -13.58, "Ixz": -13.58}
CD_Y, CD_Z = 0.5, 0.6
SECTION_H, SECTION_B = 0.53, 0.53  # m, hull section height and breadth
CD0_PROP = 0.00385
K_PROP = 0.012  # eta = K_PROP n / u, n in rad/s
FIN_MAX = 20.0 * DEG
SERVO_T = 0.1

#: prime coefficients (SNAME), grouped by equation; "b2" = one bow plane
PRIME = {
    # surge
    "X_pp": 7.0e-3,
    "X_qq": -1.5e-2,
    "X_rr": 4.0e-3,
    "X_pr": 7.5e-4,
    "X_udot": -7.6e-3,
    "X_wq": -2.0e-1,
    "X_vp": -3.0e-3,
    "X_vr": 2.0e-2,
    "X_qds": 2.5e-2,
    "X_qdb2": -1.3e-3,
    "X_rdr": -1.0e-3,
    "X_vv": 5.3e-2,
    "X_ww": 1.7e-1,
    "X_vdr": 1.7e-3,
    "X_wds": 4.6e-2,
    "X_wdb2": 0.5e-2,
    "X_dsds": -1.0e-2,
    "X_drdr": -1.0e-2,
    "X_qdsn": 2.0e-3,
    "X_wdsn": 3.5e-3,
    "X_dsdsn": -1.6e-3,
    # sway
    "Y_pdot": 1.2e-4,
    "Y_rdot": 1.2e-3,
    "Y_pq": 4.0e-3,
    "Y_qr": -6.5e-3,
    "Y_vdot": -5.5e-2,
    "Y_p": 3.0e-3,
    "Y_r": 3.0e-2,
    "Y_vq": 2.4e-2,
    "Y_wp": 2.3e-1,
    "Y_wr": -1.9e-2,
    "Y_v": -1.0e-1,
    "Y_vw": 6.8e-2,
    "Y_dr": 2.7e-2,
    # heave
    "Z_qdot": -6.8e-3,
    "Z_pp": 1.3e-4,
    "Z_pr": 6.7e-3,
    "Z_rr": -7.4e-3,
    "Z_wdot": -2.4e-1,
    "Z_q": -1.4e-1,
    "Z_vp": -4.8e-2,
    "Z_vr": 4.5e-2,
    "Z_w": -3.0e-1,
    "Z_vv": -6.8e-2,
    "Z_ds": -7.3e-2,
    "Z_db2": -1.3e-2,
    "Z_qn": -2.9e-3,
    "Z_wn": -5.1e-3,
    "Z_dsn": -1.0e-2,
    # roll
    "K_pdot": -1.0e-3,
    "K_rdot": -3.4e-5,
    "K_pq": -6.9e-5,
    "K_qr": 1.7e-2,
    "K_vdot": 1.2e-4,
    "K_p": -1.1e-2,
    "K_r": -8.4e-4,
    "K_vq": -5.1e-3,
    "K_wp": -1.3e-4,
    "K_wr": 1.4e-2,
    "K_v": 3.1e-3,
    "K_vw": -1.9e-1,
    "K_pn": -5.7e-4,
    # pitch
    "M_qdot": -1.7e-2,
    "M_pp": 5.3e-5,
    "M_pr": 5.0e-3,
    "M_rr": 2.9e-3,
    "M_wdot": -6.8e-3,
    "M_q": -6.8e-2,
    "M_vp": 1.2e-3,
    "M_vr": 1.7e-2,
    "M_w": 1.0e-1,
    "M_vv": -2.6e-2,
    "M_ds": -4.1e-2,
    "M_db2": 3.5e-3,
    "M_qn": -1.6e-3,
    "M_wn": -2.9e-3,
    "M_dsn": -5.2e-3,
    # yaw
    "N_pdot": -3.4e-5,
    "N_rdot": -3.4e-3,
    "N_pq": -2.1e-2,
    "N_qr": 2.7e-3,
    "N_vdot": 1.2e-3,
    "N_p": -8.4e-4,
    "N_r": -1.6e-2,
    "N_vq": -1.0e-2,
    "N_wp": -1.7e-2,
    "N_wr": 7.4e-3,
    "N_v": -7.4e-3,
    "N_vw": -2.7e-2,
    "N_dr": -1.3e-2,
}
#: what --perturb-seed may change (viscous and control terms of the prior's equations)
PERTURBABLE = ("Y_v", "Y_r", "Y_dr", "Z_w", "Z_q", "Z_ds", "K_p", "M_w", "M_q", "M_ds", "N_v", "N_r", "N_dr")


def skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class NpsAuv:
    """Equations of motion about the body origin (mid-length), NED / FRD.

    M nu_dot = tau_hydro + tau_crossflow + tau_control + tau_restoring - rigid-body terms,
    M = M_RB + M_A; the rigid-body terms are the Newton-Euler ones of a body with its centre of
    gravity at R_G (m (w x v + w x (w x r_G)), w x I w + m r_G x (w x v)); the hydrodynamic
    derivatives carry the added-mass Coriolis effects, as in the paper."""

    def __init__(self, prime: dict[str, float]) -> None:
        self.c = dict(prime)
        c = self.c
        self.r2, self.r3, self.r4, self.r5 = (0.5 * RHO * L**k for k in (2, 3, 4, 5))
        i = INERTIA
        self.I_o = np.array(
            [
                [i["Ix"], -i["Ixy"], -i["Ixz"]],
                [-i["Ixy"], i["Iy"], -i["Iyz"]],
                [-i["Ixz"], -i["Iyz"], i["Iz"]],
            ]
        )
        m_rb = np.zeros((6, 6))
        m_rb[:3, :3] = MASS * np.eye(3)
        m_rb[:3, 3:] = -MASS * skew(R_G)
        m_rb[3:, :3] = MASS * skew(R_G)
        m_rb[3:, 3:] = self.I_o
        r3, r4, r5 = self.r3, self.r4, self.r5
        m_a = -np.array(
            [
                [r3 * c["X_udot"], 0, 0, 0, 0, 0],
                [0, r3 * c["Y_vdot"], 0, r4 * c["Y_pdot"], 0, r4 * c["Y_rdot"]],
                [0, 0, r3 * c["Z_wdot"], 0, r4 * c["Z_qdot"], 0],
                [0, r4 * c["K_vdot"], 0, r5 * c["K_pdot"], 0, r5 * c["K_rdot"]],
                [0, 0, r4 * c["M_wdot"], 0, r5 * c["M_qdot"], 0],
                [0, r4 * c["N_vdot"], 0, r5 * c["N_pdot"], 0, r5 * c["N_rdot"]],
            ]
        )
        self.M = m_rb + m_a
        self.M_inv = np.linalg.inv(self.M)
        nodes, weights = np.polynomial.legendre.leggauss(16)
        self.xs = 0.5 * L * nodes
        self.ws = 0.5 * L * weights
        self.ct1 = 0.008 * L**2 / 2.0

    def wake(self, u: float, n: float) -> float:
        """eps(n): 0 at the self-propulsion point eta = 1."""
        eta = K_PROP * n / max(u, 0.05)
        ct = 0.008 * L**2 * abs(eta) * eta / 2.0
        return -1.0 + math.copysign(1.0, n) * (math.sqrt(abs(ct) + 1.0) - 1.0) / (
            math.sqrt(self.ct1 + 1.0) - 1.0
        )

    def nu_dot(self, nu: np.ndarray, phi: float, theta: float, fins: np.ndarray, n: float) -> np.ndarray:
        """fins = (rudder, stern, bow port, bow starboard) in rad; n propeller rad/s."""
        c, r2, r3, r4, r5 = self.c, self.r2, self.r3, self.r4, self.r5
        u, v, w, p, q, r = (float(a) for a in nu)
        dr, ds, dbp, dbs = (float(a) for a in fins)
        db = dbp + dbs
        e = self.wake(u, n)
        X = (
            r2 * (c["X_vv"] * v * v + c["X_ww"] * w * w)
            + r3 * (c["X_vr"] * v * r + c["X_wq"] * w * q + c["X_vp"] * v * p)
            + r4 * (c["X_qq"] * q * q + c["X_rr"] * r * r + c["X_pr"] * p * r + c["X_pp"] * p * p)
            + r3 * (c["X_rdr"] * u * r * dr + (c["X_qds"] * ds + c["X_qdb2"] * db) * u * q)
            + r2 * (c["X_vdr"] * u * v * dr + (c["X_wds"] * ds + c["X_wdb2"] * db) * u * w)
            + r2 * u * u * (c["X_dsds"] * ds * ds + c["X_drdr"] * dr * dr)
            + e
            * (
                r3 * c["X_qdsn"] * u * q * ds
                + r2 * (c["X_wdsn"] * u * w * ds + c["X_dsdsn"] * u * u * ds * ds)
            )
            + r2 * CD0_PROP * (abs(K_PROP * n) * K_PROP * n - abs(u) * u)  # u^2 X'_prop
        )
        Y = (
            r2 * (c["Y_v"] * u * v + c["Y_vw"] * v * w)
            + r3
            * (
                c["Y_p"] * u * p
                + c["Y_r"] * u * r
                + c["Y_vq"] * v * q
                + c["Y_wp"] * w * p
                + c["Y_wr"] * w * r
            )
            + r4 * (c["Y_pq"] * p * q + c["Y_qr"] * q * r)
            + r2 * c["Y_dr"] * u * u * dr
        )
        Z = (
            r2 * (c["Z_w"] * u * w + c["Z_vv"] * v * v)
            + r3 * (c["Z_q"] * u * q + c["Z_vp"] * v * p + c["Z_vr"] * v * r)
            + r4 * (c["Z_pp"] * p * p + c["Z_pr"] * p * r + c["Z_rr"] * r * r)
            + r2 * u * u * (c["Z_ds"] * ds + c["Z_db2"] * db)
            + e * (r3 * c["Z_qn"] * u * q + r2 * (c["Z_wn"] * u * w + c["Z_dsn"] * u * u * ds))
        )
        K = (
            r3 * (c["K_v"] * u * v + c["K_vw"] * v * w)
            + r4
            * (
                c["K_p"] * u * p
                + c["K_r"] * u * r
                + c["K_vq"] * v * q
                + c["K_wp"] * w * p
                + c["K_wr"] * w * r
            )
            + r5 * (c["K_pq"] * p * q + c["K_qr"] * q * r)
            + e * r4 * c["K_pn"] * u * p
        )
        Mm = (
            r3 * (c["M_w"] * u * w + c["M_vv"] * v * v)
            + r4 * (c["M_q"] * u * q + c["M_vp"] * v * p + c["M_vr"] * v * r)
            + r5 * (c["M_pp"] * p * p + c["M_pr"] * p * r + c["M_rr"] * r * r)
            + r3 * u * u * (c["M_ds"] * ds + c["M_db2"] * db)
            + e * (r4 * c["M_qn"] * u * q + r3 * (c["M_wn"] * u * w + c["M_dsn"] * u * u * ds))
        )
        N = (
            r3 * (c["N_v"] * u * v + c["N_vw"] * v * w)
            + r4
            * (
                c["N_p"] * u * p
                + c["N_r"] * u * r
                + c["N_vq"] * v * q
                + c["N_wp"] * w * p
                + c["N_wr"] * w * r
            )
            + r5 * (c["N_pq"] * p * q + c["N_qr"] * q * r)
            + r3 * c["N_dr"] * u * u * dr
        )
        # cross-flow drag strips: local sway v + x r, local heave w - x q
        vs = v + self.xs * r
        ws = w - self.xs * q
        ucf = np.sqrt(vs * vs + ws * ws) + 1e-9
        drag = (CD_Y * SECTION_H * vs * vs + CD_Z * SECTION_B * ws * ws) / ucf * self.ws
        fy = -0.5 * RHO * drag * vs
        fz = -0.5 * RHO * drag * ws
        Y += float(fy.sum())
        Z += float(fz.sum())
        Mm -= float(self.xs @ fz)
        N += float(self.xs @ fy)
        # restoring: the weight at R_G = (0, 0, z_G), the buoyancy at the origin
        sth, cth, sph, cph = math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi)
        dw = WEIGHT - BUOYANCY
        zg = float(R_G[2])
        # rigid-body velocity terms (Newton-Euler about the origin, r_G on the z axis):
        # m (w x v + w x (w x r_G)) and w x (I w) + m r_G x (w x v)
        wxv = (q * w - r * v, r * u - p * w, p * v - q * u)
        wxwxr = (zg * p * r, zg * q * r, -zg * (p * p + q * q))
        Iw = self.I_o @ np.array([p, q, r])
        wxIw = np.array([q * Iw[2] - r * Iw[1], r * Iw[0] - p * Iw[2], p * Iw[1] - q * Iw[0]])
        rxwxv = (-zg * wxv[1], zg * wxv[0], 0.0)
        tau = np.array(
            [
                X - dw * sth - MASS * (wxv[0] + wxwxr[0]),
                Y + dw * cth * sph - MASS * (wxv[1] + wxwxr[1]),
                Z + dw * cth * cph - MASS * (wxv[2] + wxwxr[2]),
                K - zg * WEIGHT * cth * sph - wxIw[0] - MASS * rxwxv[0],
                Mm - zg * WEIGHT * sth - wxIw[1] - MASS * rxwxv[1],
                N - wxIw[2] - MASS * rxwxv[2],
            ]
        )
        return self.M_inv @ tau


def kinematics(nu: np.ndarray, eta: np.ndarray) -> np.ndarray:
    phi, th, psi = eta[3:]
    cf, sf, ct, st, cp, sp = (
        math.cos(phi),
        math.sin(phi),
        math.cos(th),
        math.sin(th),
        math.cos(psi),
        math.sin(psi),
    )
    R = np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf],
        ]
    )
    T = np.array([[1.0, sf * st / ct, cf * st / ct], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])
    return np.concatenate([R @ nu[:3], T @ nu[3:]])


def rpm_of(speed: float) -> float:
    """The propeller rpm of a straight run at ``speed`` (eta = 1)."""
    return speed / K_PROP * 60.0 / (2.0 * math.pi)


class Sim:
    """State x = [nu (6), eta (6), rudder, stern, bow, rpm]; RK4 with the commands held."""

    def __init__(self, model: NpsAuv, dt: float) -> None:
        self.m, self.dt = model, dt
        self.every = int(round(1.0 / (LOG_HZ * dt)))
        if abs(self.every * dt * LOG_HZ - 1.0) > 1e-9:
            raise SystemExit(f"--dt {dt} does not divide the {LOG_HZ:g} Hz logging interval")

    def f(self, x: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        nu, eta, act = x[:6], x[6:12], x[12:]
        fins = np.array([act[0], act[1], act[2], act[2]])
        n = act[3] * 2.0 * math.pi / 60.0
        out = np.empty(16)
        out[:6] = self.m.nu_dot(nu, eta[3], eta[4], fins, n)
        out[6:12] = kinematics(nu, eta)
        target = np.concatenate([np.clip(cmd[:3], -FIN_MAX, FIN_MAX), cmd[3:]])
        out[12:15] = (target[:3] - act[:3]) / SERVO_T
        out[15] = (target[3] - act[3]) / 1.0  # shaft: 1 s
        return out

    def step(self, x: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        h = self.dt
        k1 = self.f(x, cmd)
        k2 = self.f(x + 0.5 * h * k1, cmd)
        k3 = self.f(x + 0.5 * h * k2, cmd)
        k4 = self.f(x + h * k3, cmd)
        return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)

    def start(self, speed: float) -> np.ndarray:
        x = np.zeros(16)
        x[0] = speed
        x[8] = Z0
        x[15] = rpm_of(speed)
        return x

    def fly(self, x0: np.ndarray, controller, duration: float) -> dict[str, np.ndarray]:
        x = x0.copy()
        controller.reset(x)
        n_log = int(round(duration * LOG_HZ)) + 1
        rows, nu_dots = [], []
        for i in range((n_log - 1) * self.every + 1):
            t = i * self.dt
            cmd = controller(t, x, i)
            if i % self.every == 0:
                rows.append(np.concatenate([[t], x]))
                nu_dots.append(self.f(x, cmd)[:6])
            x = self.step(x, cmd)
        return {"a": np.array(rows), "nu_dot": np.array(nu_dots)}


def to_log(slug: str, label: str, group: str, flown: dict[str, np.ndarray], notes: str) -> common.Log:
    a = flown["a"]
    names = ("u", "v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi", "dr", "ds", "db", "rpm")
    ch = {"t": a[:, 0], **{k: a[:, 1 + j].copy() for j, k in enumerate(names)}}
    ch["psi"] = common.wrap_pi(ch["psi"])
    extra = {
        "nu_dot": flown["nu_dot"],
        "true_nu": a[:, 1:7].copy(),
        "true_phi": a[:, 10],
        "true_theta": a[:, 11],
    }
    return common.Log(slug, label, group, ch, extra, notes)


# ---- command programs (auvtui's fin signs: + rudder turns to port, + stern dives) ----------


class Zigzag:
    """``direction`` +1 drives the angle up (starboard / rise); a positive rudder lowers psi and a
    positive stern plane lowers theta here, so both take the opposite sign of the direction."""

    def __init__(
        self, surface: str, amp_deg: float, switch_deg: float, first: str, rpm: float, start_s: float = 2.0
    ):
        self.k = {"rudder": 0, "stern": 1}[surface]
        self.idx = {"rudder": 11, "stern": 10}[surface]  # psi, theta in x
        self.amp, self.switch = amp_deg * DEG, switch_deg * DEG
        self.first = 1.0 if first in ("starboard", "rise") else -1.0
        self.rpm, self.start = rpm, start_s

    def reset(self, x: np.ndarray) -> None:
        self.d, self.ref = self.first, float(x[self.idx])

    def __call__(self, t: float, x: np.ndarray, i: int) -> np.ndarray:
        cmd = np.array([0.0, 0.0, 0.0, self.rpm])
        if t < self.start:
            self.ref = float(x[self.idx])
            return cmd
        if self.d * (x[self.idx] - self.ref) >= self.switch:
            self.d = -self.d
        cmd[self.k] = -self.d * self.amp
        return cmd


class Schedule:
    """Piecewise-constant rudder, stern, bow (rad) and rpm: lists of (t, value)."""

    def __init__(self, rudder=(), stern=(), bow=(), rpm=((0.0, 0.0),)):
        self.steps = [sorted(rudder), sorted(stern), sorted(bow), sorted(rpm)]

    def reset(self, x: np.ndarray) -> None:
        pass

    def __call__(self, t: float, x: np.ndarray, i: int) -> np.ndarray:
        out = np.zeros(4)
        for k, steps in enumerate(self.steps):
            for t0, value in steps:
                if t >= t0:
                    out[k] = value
        return out


class PidAutopilot:
    """Heading PID on the rudder and a depth -> pitch -> stern-plane cascade, at 50 Hz, with the
    heading set point rate-limited (3 deg/s) and the commanded pitch limited to 15 deg."""

    def __init__(self, rpm: float, psi_steps, z_steps, every: int, dt: float):
        self.rpm, self.psi_steps, self.z_steps, self.every, self.h = (
            rpm,
            psi_steps,
            z_steps,
            every,
            every * dt,
        )

    def reset(self, x: np.ndarray) -> None:
        self.psi_ref = float(x[11])
        self.e_int = 0.0
        self.z_int = 0.0
        self.cmd = np.array([0.0, 0.0, 0.0, self.rpm])

    def __call__(self, t: float, x: np.ndarray, i: int) -> np.ndarray:
        if i % self.every:
            return self.cmd
        target = [v for t0, v in self.psi_steps if t >= t0][-1] * DEG
        z_ref = [v for t0, v in self.z_steps if t >= t0][-1]
        self.psi_ref += float(
            np.clip(common.wrap_pi(target - self.psi_ref), -3 * DEG * self.h, 3 * DEG * self.h)
        )
        e = float(common.wrap_pi(x[11] - self.psi_ref))
        self.e_int = float(np.clip(self.e_int + e * self.h, -0.5, 0.5))
        r = x[5]
        dr = 1.5 * e + 4.0 * r + 0.05 * self.e_int  # + rudder turns to port: e > 0 needs dr > 0
        ez = float(x[8] - z_ref)
        self.z_int = float(np.clip(self.z_int + ez * self.h, -20.0, 20.0))
        theta_ref = float(np.clip(0.08 * ez + 0.002 * self.z_int, -15 * DEG, 15 * DEG))  # too deep: nose up
        ds = 1.0 * (x[10] - theta_ref) + 1.0 * x[4]  # + stern dives: theta below its set point needs ds < 0
        self.cmd = np.array([dr, ds, 0.0, self.rpm])
        return self.cmd


# ---- the run list --------------------------------------------------------------------------

SPEEDS = {"cruise": 3.09, "slow": 1.79, "fast": 3.91, "low": 1.70}


@dataclass(frozen=True)
class RunSpec:
    slug: str
    label: str
    group: str
    speed: str
    duration_s: float
    make: object
    note: str = ""


def run_specs(sim: Sim, seed: int = 5) -> list[RunSpec]:
    rpm = {k: rpm_of(v) for k, v in SPEEDS.items()}
    side = {"stbd": "starboard", "port": "port"}
    specs: list[RunSpec] = []
    for amp in (20, 10):
        for first in ("stbd", "port"):
            group = "training" if amp == 20 else "validation"
            specs.append(
                RunSpec(
                    f"zigzag-{amp}-{amp}-{first}",
                    f"zigzag {amp}/{amp} {first}",
                    group,
                    "cruise",
                    100.0,
                    lambda a=amp, f=first: Zigzag("rudder", a, a, side[f], rpm["cruise"]),
                )
            )
    for sp in ("slow", "fast"):
        for amp in (10, 20):
            for first in ("stbd", "port"):
                u = SPEEDS[sp]
                specs.append(
                    RunSpec(
                        f"zigzag-{amp}-{amp}-{first}-{u:.2f}ms",
                        f"zigzag {amp}/{amp} {first} {u:.2f} m/s",
                        "validation",
                        sp,
                        150.0 if sp == "slow" else 100.0,
                        lambda a=amp, f=first, s=sp: Zigzag("rudder", a, a, side[f], rpm[s]),
                    )
                )
    for deg in (20, 10):
        for s_name, sign in (("stbd", -1.0), ("port", 1.0)):
            group = "training" if deg == 20 else "validation"
            specs.append(
                RunSpec(
                    f"turn-{deg}-{s_name}",
                    f"turn {deg} deg {s_name}",
                    group,
                    "cruise",
                    150.0,
                    lambda d=deg, sg=sign: Schedule(
                        rudder=[(0.0, 0.0), (2.0, sg * d * DEG)], rpm=[(0.0, rpm["cruise"])]
                    ),
                )
            )
    specs.append(
        RunSpec(
            "vertical-zigzag-10-10-dive",
            "vertical zigzag 10/10 dive",
            "training",
            "cruise",
            100.0,
            lambda: Zigzag("stern", 10, 10, "dive", rpm["cruise"]),
        )
    )
    specs.append(
        RunSpec(
            "multistep-rudder-stern-bow",
            "multistep rudder 20 + stern 6 + bow 6 deg",
            "training",
            "cruise",
            150.0,
            lambda: Schedule(
                rudder=common.multistep(np.random.default_rng([seed, 0]), 20 * DEG, 2.0, 148.0, (3.0, 8.0)),
                stern=common.multistep(np.random.default_rng([seed, 1]), 6 * DEG, 3.0, 148.0, (3.0, 7.0)),
                bow=common.multistep(np.random.default_rng([seed, 3]), 6 * DEG, 4.0, 148.0, (3.0, 7.0)),
                rpm=[(0.0, rpm["cruise"])],
            ),
            "rudder -20/0/20 deg held 3-8 s, stern -6/0/6 and bow -6/0/6 deg held 3-7 s",
        )
    )
    specs.append(
        RunSpec(
            "rpm-step-3.09-1.70ms",
            "rpm step 3.09 -> 1.70 m/s with rudder steps",
            "validation",
            "cruise",
            180.0,
            lambda: Schedule(
                rudder=common.multistep(np.random.default_rng([seed, 2]), 15 * DEG, 5.0, 178.0, (4.0, 9.0)),
                rpm=[(0.0, rpm["cruise"]), (40.0, rpm["low"])],
            ),
            "rpm steps from the 3.09 m/s value to the 1.70 m/s value at t = 40 s; rudder -15/0/15 deg held 4-9 s",
        )
    )
    specs.append(
        RunSpec(
            "autopilot-heading-depth",
            "autopilot heading and depth",
            "validation",
            "cruise",
            200.0,
            lambda: PidAutopilot(
                rpm["cruise"],
                psi_steps=[(0.0, 0.0), (5.0, 45.0), (70.0, -30.0), (140.0, 20.0)],
                z_steps=[(0.0, Z0), (10.0, Z0 + 10.0), (110.0, Z0 - 5.0)],
                every=sim.every,
                dt=sim.dt,
            ),
            f"own PID autopilot at 50 Hz; psi set points 0, 45 (5 s), -30 (70 s), 20 deg (140 s), "
            f"rate-limited to 3 deg/s; depth {Z0:g}, {Z0 + 10:g} (10 s), {Z0 - 5:g} m (110 s)",
        )
    )
    return specs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True, help="output root: clean/ and noisy/")
    ap.add_argument("--dt", type=float, default=0.01, help="RK4 step, s (divides 0.02)")
    ap.add_argument("--seed", type=int, default=2027, help="noise seed (numpy SeedSequence)")
    ap.add_argument("--noise", type=float, default=1.0, help="multiple of the sensor noise")
    ap.add_argument("--no-noise", action="store_true", help="write clean/ only")
    ap.add_argument(
        "--perturb-seed",
        type=int,
        default=0,
        help="0: the published coefficients; N > 0: some scaled by 0.8-1.2",
    )
    ap.add_argument("--only", nargs="*", default=None, help="only these run slugs (quick tries)")
    args = ap.parse_args(argv)
    said: list[str] = []

    def say(line: str) -> None:
        print(line)
        said.append(line)

    prime = dict(PRIME)
    changes = ""
    if args.perturb_seed:
        rng = np.random.default_rng(args.perturb_seed)
        for k in PERTURBABLE:
            prime[k] *= float(rng.uniform(0.8, 1.2))
        moved = ", ".join(f"{k} {100 * (prime[k] / PRIME[k] - 1):+.0f} %" for k in PERTURBABLE)
        changes = f"; perturbed (seed {args.perturb_seed}): {moved}"
        say(changes[2:])
    sim = Sim(NpsAuv(prime), args.dt)
    for name, speed in SPEEDS.items():
        x = sim.start(speed)
        for _ in range(int(round(20.0 / args.dt))):
            x = sim.step(x, np.array([0.0, 0.0, 0.0, rpm_of(speed)]))
        say(f"  {name:6s} {speed:.2f} m/s: {rpm_of(speed):7.1f} rpm -> u after 20 s straight {x[0]:.5f} m/s")
    logs = []
    for spec in run_specs(sim):
        if args.only is not None and spec.slug not in args.only:
            continue
        t0 = time.perf_counter()
        flown = sim.fly(sim.start(SPEEDS[spec.speed]), spec.make(), spec.duration_s)
        note = f"NPS AUV II (Healey & Lienard 1993), start {SPEEDS[spec.speed]:.2f} m/s ({rpm_of(SPEEDS[spec.speed]):.0f} rpm){changes}. {spec.note}".strip()
        log = to_log(spec.slug, spec.label, spec.group, flown, note)
        logs.append(log)
        c = log.channels
        say(
            f"  {spec.slug:32s} {spec.group:10s} {spec.duration_s:5.0f} s  u {c['u'].min():.2f}-{c['u'].max():.2f}  "
            f"|r| {np.abs(c['r']).max() / DEG:4.1f} deg/s  phi {c['phi'].min() / DEG:+5.1f}..{c['phi'].max() / DEG:+5.1f}  "
            f"theta {c['theta'].min() / DEG:+5.1f}..{c['theta'].max() / DEG:+5.1f}  z {c['z'].min():.1f}-{c['z'].max():.1f}  "
            f"|dr| {np.abs(c['dr']).max() / DEG:4.1f} |ds| {np.abs(c['ds']).max() / DEG:4.1f} deg  ({time.perf_counter() - t0:.1f} s)"
        )
    tool = "tools/make_npsauv_logs.py"
    desc = "NPS AUV II full nonlinear model of Healey & Lienard 1993 (not auvtui's model)"
    size = common.write_set(
        args.out / "clean", logs, "noise-free", SPEEDS["cruise"], "npsauv2", tool, "", desc
    )
    say(f"clean/: {len(logs)} logs, {size / 1e6:.1f} MB, session.yaml")
    if not args.no_noise:
        root = np.random.SeedSequence(args.seed)
        noisy = [common.add_noise(log, child, args.noise) for log, child in zip(logs, root.spawn(len(logs)))]
        kind = f"noisy ({args.noise:g} x the sensor noise of tools/make_foreign_logs.py; seed {args.seed})"
        size = common.write_set(args.out / "noisy", noisy, kind, SPEEDS["cruise"], "npsauv2", tool, "", desc)
        say(f"noisy/: {len(noisy)} logs, {size / 1e6:.1f} MB, session.yaml")
    common.write_readme(args.out, __doc__, said, argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
