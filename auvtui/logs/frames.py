"""Coordinate frames of a log: ``ned-frd`` (the model's) or ``enu-flu`` (ROS REP 103/105).

The model works in a North-East-Down world with a Forward-Right-Down body. ROS tools log an
East-North-Up world with a Forward-Left-Up body. Both are right-handed, so one is the other
turned by two fixed rotations:

* world: ENU -> NED is pi about (1, 1, 0)/sqrt(2): (x_n, y_n, z_n) = (y_e, x_e, -z_e);
* body: FLU -> FRD is pi about x: (u, v, w) -> (u, -v, -w), (p, q, r) -> (p, -q, -r), and the
  body accelerations likewise.

The attitude turns with both: R_NED<-FRD = R_NED<-ENU R_ENU<-FLU R_FLU<-FRD. Written with the
ZYX Euler angles of R_ENU<-FLU = Rz(psi_e) Ry(theta_e) Rx(phi_e), and R_NED<-ENU = Rz(pi/2) Rx(pi),
R_FLU<-FRD = Rx(pi): Rx(pi) Rz(a) = Rz(-a) Rx(pi) and Rx(pi) Ry(b) = Ry(-b) Rx(pi) give

    R_NED<-FRD = Rz(pi/2 - psi_e) Ry(-theta_e) Rx(phi_e),

so phi_n = phi_e, theta_n = -theta_e and psi_n = pi/2 - psi_e: exact for every attitude (not a
small-angle sign flip), each angle on its own. :func:`rotate_quaternion` does the same rotation
on a quaternion (the tests check that the two agree).

Every channel converts on its own samples: a multi-rate log keeps each channel's time stamps.
The only channels that trade places are x and y (north is the ENU y axis).
"""

from __future__ import annotations

import math

import numpy as np

FRAMES = ("ned-frd", "enu-flu")
DEFAULT_FRAME = "ned-frd"
_ALIASES = {"ned": "ned-frd", "frd": "ned-frd", "enu": "enu-flu", "flu": "enu-flu", "ros": "enu-flu"}

#: enu-flu -> ned-frd, channel by channel: canonical channel -> (the file's channel, sign);
#: an angle with an offset is handled by ANGLE_OFFSET
ENU_FLU_TO_NED_FRD: dict[str, tuple[str, float]] = {
    "x": ("y", 1.0),
    "y": ("x", 1.0),
    "z": ("z", -1.0),
    "u": ("u", 1.0),
    "v": ("v", -1.0),
    "w": ("w", -1.0),
    "p": ("p", 1.0),
    "q": ("q", -1.0),
    "r": ("r", -1.0),
    "phi": ("phi", 1.0),
    "theta": ("theta", -1.0),
    "psi": ("psi", -1.0),
    "v_dot": ("v_dot", -1.0),
    "w_dot": ("w_dot", -1.0),
    "p_dot": ("p_dot", 1.0),
    "q_dot": ("q_dot", -1.0),
    "r_dot": ("r_dot", -1.0),
}
#: a constant added after the sign: psi_n = pi/2 - psi_e
ANGLE_OFFSET = {"psi": math.pi / 2}


def frame_name(value: object) -> str | None:
    """The canonical frame name of ``value`` (aliases allowed), or None when unknown."""
    if not isinstance(value, str):
        return None
    name = value.strip().lower().replace("_", "-").replace("/", "-")
    name = _ALIASES.get(name, name)
    return name if name in FRAMES else None


def source_channel(channel: str, frame: str) -> str:
    """The file's channel that canonical ``channel`` is made from in ``frame``."""
    if frame == "enu-flu" and channel in ENU_FLU_TO_NED_FRD:
        return ENU_FLU_TO_NED_FRD[channel][0]
    return channel


def to_ned_frd(channel: str, values: np.ndarray, frame: str) -> np.ndarray:
    """Canonical ``channel`` (NED/FRD) from the file channel it is made of (SI, in ``frame``)."""
    if frame != "enu-flu" or channel not in ENU_FLU_TO_NED_FRD:
        return values
    sign = ENU_FLU_TO_NED_FRD[channel][1]
    out = values * sign if sign != 1.0 else values
    if channel in ANGLE_OFFSET:
        out = out + ANGLE_OFFSET[channel]
    return out


# ---- quaternions (x, y, z, w), Hamilton product ------------------------------------------
_S = math.sqrt(0.5)
#: NED <- ENU (its own inverse up to sign): pi about (1, 1, 0)/sqrt(2)
Q_NED_ENU = (_S, _S, 0.0, 0.0)
#: FLU <- FRD: pi about x
Q_FLU_FRD = (1.0, 0.0, 0.0, 0.0)


def quaternion_product(
    a: tuple[np.ndarray | float, ...], b: tuple[np.ndarray | float, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """a * b of quaternions given as (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        np.asarray(aw * bx + ax * bw + ay * bz - az * by, dtype=float),
        np.asarray(aw * by - ax * bz + ay * bw + az * bx, dtype=float),
        np.asarray(aw * bz + ax * by - ay * bx + az * bw, dtype=float),
        np.asarray(aw * bw - ax * bx - ay * by - az * bz, dtype=float),
    )


def rotate_quaternion(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, w: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """q_NED<-FRD = q_NED<-ENU * q_ENU<-FLU * q_FLU<-FRD of an orientation logged in ENU/FLU."""
    return quaternion_product(quaternion_product(Q_NED_ENU, (x, y, z, w)), Q_FLU_FRD)
