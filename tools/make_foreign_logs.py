"""Make FOREIGN test data: trial logs of a vehicle simulated by a model that is not auvtui's.

The vehicle is the REMUS 100 of Fossen's PythonVehicleSimulator (PVS, MIT licence,
github.com/cybergalactic/PythonVehicleSimulator). PVS is neither part of this repository nor a
dependency: ``--pvs DIR`` names a checkout (its ``src`` folder, the repository root or the
``python_vehicle_simulator`` package itself) and this script imports PVS's ``remus100`` class and
``attitudeEuler`` from there. The motion is PVS's own: ``remus100.dynamics`` (its forward Euler
step of the 6-DOF model, fin servos of 0.1 s and a propeller of 1 s time constant) followed by
``gnc.attitudeEuler``, as PVS's own main loop does, at ``--dt`` (0.005 s). Only the commands are
ours: zigzags, turns, a vertical zigzag, multisteps, an rpm step and PVS's own depth/heading
autopilot with set-point changes.

PVS conventions (read from its remus100.py; the logs keep them):

* state: eta = [x, y, z, phi, theta, psi] (NED position, m; ZYX Euler angles, rad; psi is not
  wrapped), nu = [u, v, w, p, q, r] (FRD body, m/s and rad/s), u_actual = [delta_r, delta_s, n]
  (fin servo states in rad, propeller in rpm); L = 1.6 m, diameter 0.19 m, m = 31 kg;
* fins: a positive rudder turns the vehicle to STARBOARD (N = -x_r Y, Y_r = -k delta_r): the
  opposite of auvtui's remus100 prior (N_dr < 0), so a session needs ``scale: {dr: -1}``; a
  positive stern plane pitches the nose DOWN (dives), as in auvtui's prior (M_ds < 0);
* PVS saturates the fins at 15 deg; this script sets the limit to ``--fin-limit-deg`` (20, as
  MSS remus100.m and auvtui's prior) so that 20 deg zigzags and turns are flown as named;
* propeller: thrust rho D^4 K_T(J) n|n| with K_T linear in J, torque K_Q likewise; the torque
  (scaled by 1/10 in PVS) heels the vehicle about 0.6 deg at 2 m/s. The steady speed is very
  nearly proportional to rpm: 1.675e-3 m/s per rpm (1525 rpm, PVS's default and maximum, gives
  2.55 m/s; 1194 rpm 2.0 m/s). The rpm of each speed is found here by flying straight;
* damping: linear (surge and sway terms fading with exp(-3U)), cross-flow drag in sway/yaw only,
  a lift/drag force on the angle of attack, restoring from z_G = 0.02 m; no current.

Outputs under ``--out DIR``:

* ``DIR/clean/*.csv`` and ``DIR/clean/session.yaml``: canonical CSV logs
  (t,u,v,w,p,q,r,phi,theta,psi,dr,ds,x,y,z,rpm; SI, rad, 50 Hz; NED/FRD; psi wrapped to
  (-pi, pi]; PVS fin signs; rpm is an extra column the reader ignores; no db: no bow planes);
* ``DIR/noisy/``: the same with white sensor noise (1 sigma): gyro p,q,r 0.1 deg/s, phi and theta
  0.25 deg, heading 0.5 deg, DVL u,v,w 0.01 m/s, depth 0.01 m, x and y 0.1 m (a white position
  fix, not a drifting dead-reckoning track), fins 0.1 deg; rpm is not noisy. Seeds: one child
  of ``numpy.random.SeedSequence(--seed)`` per run, one grandchild per channel;
* ``DIR/mat/*.mat``: MATLAB v7.3 (HDF5) files of the noisy runs, one struct ``auv`` per file with
  fields in degrees and deg/s (heading in [0, 360)), and ``mat/session.yaml`` reading them;
* ``DIR/bags/<run>/``: ROS 2 bags (rosbag2 sqlite3, metadata v9 with message definitions) of the
  noisy runs in REP 103/105 frames: ``/imu/data`` sensor_msgs/msg/Imu at 50 Hz (ENU<-FLU
  orientation, FLU angular velocity, FLU specific force with 0.02 m/s^2 noise),
  ``/odom`` nav_msgs/msg/Odometry at 10 Hz (ENU position, FLU body twist),
  ``/fins/joint_states`` sensor_msgs/msg/JointState at 25 Hz (rudder, stern_plane in rad with PVS
  signs; propeller angle and rad/s); ``DIR/bags/custom-fins/<run>/``: one run in the ROS 2 Humble
  layout (metadata v5, sqlite schema 3, no message definitions) with the fins as the custom
  ``auv_msgs/msg/FinAngles`` (``DIR/bags/custom-fins/auv_msgs/msg/FinAngles.msg``).

    python tools/make_foreign_logs.py --out /work/foreign/pvs-remus100
    python tools/make_foreign_logs.py --pvs ~/PythonVehicleSimulator --out DIR --no-noise

Frames of the bags: x_e = y_n, y_e = x_n, z_u = -z_d; body (u, -v, -w), (p, -q, -r); the
orientation quaternion is q_ENU<-NED * q_NED<-FRD * q_FRD<-FLU (a rotation, not angle flips),
so its ZYX yaw is pi/2 - psi, its pitch -theta and its roll phi.
"""

from __future__ import annotations

import argparse
import importlib
import math
import shutil
import sqlite3
import sys
import time
import types
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

DEFAULT_PVS = Path("/work/ext/PythonVehicleSimulator/src")
DEG = math.pi / 180.0
LOG_HZ = 50.0
Z0 = 20.0  # m, start depth of every run

# ---- the canonical CSV -------------------------------------------------------------------

#: (channel, decimals) in file order
CSV_COLUMNS = (
    ("t", 3),
    ("u", 6),
    ("v", 6),
    ("w", 6),
    ("p", 7),
    ("q", 7),
    ("r", 7),
    ("phi", 7),
    ("theta", 7),
    ("psi", 7),
    ("dr", 7),
    ("ds", 7),
    ("db", 7),
    ("x", 4),
    ("y", 4),
    ("z", 5),
    ("rpm", 2),
)
#: white sensor noise, 1 sigma, SI
NOISE = {
    "p": 0.1 * DEG,
    "q": 0.1 * DEG,
    "r": 0.1 * DEG,
    "phi": 0.25 * DEG,
    "theta": 0.25 * DEG,
    "psi": 0.5 * DEG,
    "u": 0.01,
    "v": 0.01,
    "w": 0.01,
    "z": 0.01,
    "x": 0.1,
    "y": 0.1,
    "dr": 0.1 * DEG,
    "ds": 0.1 * DEG,
    "db": 0.1 * DEG,
}
NOISE_ORDER = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "dr", "ds", "db", "x", "y", "z")
ACCEL_NOISE = 0.02  # m/s^2, the bags' accelerometer (not a canonical channel)


def wrap_pi(a: np.ndarray) -> np.ndarray:
    """Angles to (-pi, pi]."""
    out = np.mod(np.asarray(a) + math.pi, 2.0 * math.pi) - math.pi
    return np.where(out == -math.pi, math.pi, out)


@dataclass
class Log:
    """One run at the logging rate: canonical channels (SI, NED/FRD) plus extras."""

    slug: str
    label: str
    group: str
    channels: dict[str, np.ndarray]
    extra: dict[str, np.ndarray] = field(default_factory=dict)  # nu_dot (n x 6) etc.
    notes: str = ""

    @property
    def t(self) -> np.ndarray:
        return self.channels["t"]


def add_noise(log: Log, seed: np.random.SeedSequence, scale: float = 1.0) -> Log:
    """A copy with white noise on every channel of :data:`NOISE` it has (one seed per channel);
    psi is wrapped again. ``extra['f_noise']`` is the accelerometer noise (n x 3)."""
    children = seed.spawn(len(NOISE_ORDER) + 1)
    ch = {k: v.copy() for k, v in log.channels.items()}
    n = ch["t"].size
    for name, child in zip(NOISE_ORDER, children):
        if name in ch:
            ch[name] = ch[name] + scale * NOISE[name] * np.random.default_rng(child).standard_normal(n)
    ch["psi"] = wrap_pi(ch["psi"])
    extra = dict(log.extra)
    extra["f_noise"] = scale * ACCEL_NOISE * np.random.default_rng(children[-1]).standard_normal((n, 3))
    return Log(log.slug, log.label, log.group, ch, extra, log.notes)


def write_csv(path: Path, log: Log, header: str) -> None:
    cols = [(c, d) for c, d in CSV_COLUMNS if c in log.channels]
    data = np.column_stack([log.channels[c] for c, _ in cols])
    fmt = ",".join(f"%.{d}f" for _, d in cols)
    lines = [f"# {line}" for line in header.splitlines()]
    body = "\n".join(fmt % tuple(row) for row in data)
    path.write_text("\n".join(lines) + "\n" + ",".join(c for c, _ in cols) + "\n" + body + "\n")


def session_text(
    name: str,
    description: str,
    vehicle: str,
    speed_m_s: float,
    entries: Mapping[str, Sequence[str]],
    header: str,
    identification: str,
) -> str:
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += [
        "version: 1",
        f"name: {name}",
        "description: >-",
        *[f"  {line}" for line in description.splitlines()],
        f"vehicle: {vehicle}",
        f"speed_m_s: {speed_m_s:g}",
        "dt: 0.02",
        "",
    ]
    for group in ("training", "validation"):
        lines.append(f"{group}:")
        lines += [f"  - {e}" for e in entries.get(group, ())]
    lines.append("identification:")
    lines += [f"  {line}" for line in identification.strip().splitlines()]
    return "\n".join(lines) + "\n"


def flow(mapping: Mapping[str, object]) -> str:
    """A YAML flow mapping of plain keys and values."""
    return "{" + ", ".join(f"{k}: {v}" for k, v in mapping.items()) + "}"


# ---- MATLAB v7.3 ---------------------------------------------------------------------------


def _mat_header() -> bytes:
    text = (
        "MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: "
        + time.strftime("%a %b %d %H:%M:%S %Y", time.gmtime(0))
        + " HDF5 schema 1.00 ."
    )
    head = text.encode("ascii").ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM"
    return head.ljust(512, b"\x00")


def write_mat73(path: Path, struct_name: str, fields: Mapping[str, np.ndarray], info: str) -> None:
    """A MATLAB v7.3 file: one struct of column vectors (double) and a char variable ``info``.
    HDF5 holds MATLAB's column-major arrays transposed: an n x 1 vector is a 1 x n dataset."""
    import h5py

    with h5py.File(path, "w", userblock_size=512) as f:
        g = f.create_group(struct_name)
        g.attrs["MATLAB_class"] = np.bytes_("struct")
        for name, values in fields.items():
            d = g.create_dataset(name, data=np.asarray(values, dtype=np.float64).reshape(1, -1))
            d.attrs["MATLAB_class"] = np.bytes_("double")
        d = f.create_dataset(
            "info", data=np.frombuffer(info.encode("ascii"), np.uint8).astype(np.uint16)[:, None]
        )
        d.attrs["MATLAB_class"] = np.bytes_("char")
        d.attrs["MATLAB_int_decode"] = np.int32(2)
    with open(path, "r+b") as f:
        f.write(_mat_header())


#: MAT struct field -> (canonical channel, factor from SI to the file's unit, unit name)
MAT_FIELDS = {
    "time": ("t", 1.0, "s"),
    "u": ("u", 1.0, "m/s"),
    "v": ("v", 1.0, "m/s"),
    "w": ("w", 1.0, "m/s"),
    "roll_rate": ("p", 1 / DEG, "deg/s"),
    "pitch_rate": ("q", 1 / DEG, "deg/s"),
    "yaw_rate": ("r", 1 / DEG, "deg/s"),
    "roll": ("phi", 1 / DEG, "deg"),
    "pitch": ("theta", 1 / DEG, "deg"),
    "heading": ("psi", 1 / DEG, "deg"),
    "rudder": ("dr", 1 / DEG, "deg"),
    "stern": ("ds", 1 / DEG, "deg"),
    "bow": ("db", 1 / DEG, "deg"),
    "north": ("x", 1.0, "m"),
    "east": ("y", 1.0, "m"),
    "depth": ("z", 1.0, "m"),
    "rpm": ("rpm", 1.0, "rpm"),
}


def mat_fields(log: Log) -> dict[str, np.ndarray]:
    out = {}
    for name, (ch, factor, _unit) in MAT_FIELDS.items():
        if ch in log.channels:
            values = log.channels[ch] * factor
            if ch == "psi":
                values = np.mod(values, 360.0)
            out[name] = values
    return out


def mat_entry_keys(log: Log, struct_name: str = "auv") -> tuple[dict[str, str], dict[str, str]]:
    """``columns:`` and ``units:`` of a session entry reading :func:`mat_fields`."""
    columns, units = {}, {}
    for name, (ch, _factor, unit) in MAT_FIELDS.items():
        if ch in log.channels and ch != "rpm":
            columns[ch] = f"{struct_name}.{name}"
            if unit.startswith("deg"):
                units[ch] = unit
    return columns, units


# ---- quaternions and REP 103/105 frames ----------------------------------------------------


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) arrays in (w, x, y, z) order."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_zyx(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of the rotation Rz(psi) Ry(theta) Rx(phi) (body -> world)."""
    cr, sr = np.cos(phi / 2), np.sin(phi / 2)
    cp, sp = np.cos(theta / 2), np.sin(theta / 2)
    cy, sy = np.cos(psi / 2), np.sin(psi / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


#: NED coordinates -> ENU coordinates: pi about (1, 1, 0)/sqrt(2)
Q_ENU_NED = np.array([0.0, math.sqrt(0.5), math.sqrt(0.5), 0.0])
#: FLU body -> FRD body: pi about x
Q_FRD_FLU = np.array([0.0, 1.0, 0.0, 0.0])


def enu_flu_quaternion(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """The orientation REP 103/105 tools expect (FLU body in the ENU world), (w, x, y, z)."""
    q = quat_mul(quat_mul(np.broadcast_to(Q_ENU_NED, (phi.size, 4)), quat_zyx(phi, theta, psi)), Q_FRD_FLU)
    return q * np.where(q[:, :1] < 0, -1.0, 1.0)  # w >= 0


def euler_of_quaternion(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w, x, y, z = q.T
    phi = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    psi = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return phi, theta, psi


def specific_force_frd(log: Log, g: float = 9.81) -> np.ndarray:
    """What a strapdown accelerometer at the body origin reads (FRD, m/s^2):
    dv/dt + omega x v - R^T (0, 0, g), with dv/dt PVS's own acceleration of the step."""
    nu, nu_dot = log.extra["true_nu"], log.extra["nu_dot"]
    v, w = nu[:, :3], nu[:, 3:]
    phi, th = log.extra["true_phi"], log.extra["true_theta"]
    grav = g * np.column_stack([-np.sin(th), np.cos(th) * np.sin(phi), np.cos(th) * np.cos(phi)])
    return nu_dot[:, :3] + np.cross(w, v) - grav


# ---- ROS 2 bags ----------------------------------------------------------------------------

BAG_EPOCH_NS = 1_714_000_000 * 1_000_000_000  # 2024-04-24 23:06:40 UTC
RECEIVE_DELAY_NS = 2_000_000  # the recorder's clock: 2 ms after the header stamp
FIN_MSG = """\
# Fin angles of a torpedo AUV, as its fin controller reports them (rad).
# Signs: rudder > 0 turns the vehicle to starboard; stern > 0 pitches the nose down.
std_msgs/Header header
float64 rudder
float64 stern
float64 bow
float64 rpm
"""
FIN_TYPE = "auv_msgs/msg/FinAngles"
HUMBLE_QOS = (
    "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 2147483647\n"
    "    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n"
    "  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  avoid_ros_namespace_conventions: false"
)


def _typestore(custom: bool = False):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    if custom:
        store.register(get_types_from_msg(FIN_MSG, FIN_TYPE))
    return store


def bag_messages(log: Log, store, custom_fins: bool = False) -> list[tuple[str, str, int, object]]:
    """(topic, msgtype, receive time ns, message) of one run, sorted by time."""
    T = store.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Quat, Vec3, Point = (
        T["geometry_msgs/msg/Quaternion"],
        T["geometry_msgs/msg/Vector3"],
        T["geometry_msgs/msg/Point"],
    )
    Imu, Odometry, JointState = (
        T["sensor_msgs/msg/Imu"],
        T["nav_msgs/msg/Odometry"],
        T["sensor_msgs/msg/JointState"],
    )
    Pose, PoseCov, Twist, TwistCov = (
        T["geometry_msgs/msg/Pose"],
        T["geometry_msgs/msg/PoseWithCovariance"],
        T["geometry_msgs/msg/Twist"],
        T["geometry_msgs/msg/TwistWithCovariance"],
    )
    c = log.channels
    n = c["t"].size
    stamps = BAG_EPOCH_NS + np.round(c["t"] * 1e9).astype(np.int64)
    q = enu_flu_quaternion(c["phi"], c["theta"], c["psi"])
    gyro = np.column_stack([c["p"], -c["q"], -c["r"]])
    f = specific_force_frd(log) + log.extra.get("f_noise", 0.0)
    f_flu = np.column_stack([f[:, 0], -f[:, 1], -f[:, 2]])
    pos = np.column_stack([c["y"], c["x"], -c["z"]])
    vel = np.column_stack([c["u"], -c["v"], -c["w"]])
    noisy = "f_noise" in log.extra
    s2 = (lambda k: NOISE[k] ** 2) if noisy else (lambda k: 0.0)

    def header(i: int, frame: str):
        ns = int(stamps[i])
        return Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=frame)

    def diag3(a, b, cc):
        return np.array([a, 0, 0, 0, b, 0, 0, 0, cc], dtype=np.float64)

    def diag6(vals):
        return np.diag(np.asarray(vals, dtype=np.float64)).ravel()

    out: list[tuple[str, str, int, object]] = []
    ori_cov = diag3(s2("phi"), s2("theta"), s2("psi"))
    gyro_cov = diag3(s2("p"), s2("q"), s2("r"))
    acc_cov = diag3(*(3 * [ACCEL_NOISE**2 if noisy else 0.0]))
    for i in range(n):
        quat = Quat(w=float(q[i, 0]), x=float(q[i, 1]), y=float(q[i, 2]), z=float(q[i, 3]))
        msg = Imu(
            header=header(i, "base_link"),
            orientation=quat,
            orientation_covariance=ori_cov,
            angular_velocity=Vec3(x=float(gyro[i, 0]), y=float(gyro[i, 1]), z=float(gyro[i, 2])),
            angular_velocity_covariance=gyro_cov,
            linear_acceleration=Vec3(x=float(f_flu[i, 0]), y=float(f_flu[i, 1]), z=float(f_flu[i, 2])),
            linear_acceleration_covariance=acc_cov,
        )
        out.append(("/imu/data", "sensor_msgs/msg/Imu", int(stamps[i]) + RECEIVE_DELAY_NS, msg))
    pose_cov = diag6([s2("y"), s2("x"), s2("z"), s2("phi"), s2("theta"), s2("psi")])
    twist_cov = diag6([s2("u"), s2("v"), s2("w"), s2("p"), s2("q"), s2("r")])
    for i in range(0, n, int(LOG_HZ // 10)):
        quat = Quat(w=float(q[i, 0]), x=float(q[i, 1]), y=float(q[i, 2]), z=float(q[i, 3]))
        msg = Odometry(
            header=header(i, "odom"),
            child_frame_id="base_link",
            pose=PoseCov(
                pose=Pose(
                    position=Point(x=float(pos[i, 0]), y=float(pos[i, 1]), z=float(pos[i, 2])),
                    orientation=quat,
                ),
                covariance=pose_cov,
            ),
            twist=TwistCov(
                twist=Twist(
                    linear=Vec3(x=float(vel[i, 0]), y=float(vel[i, 1]), z=float(vel[i, 2])),
                    angular=Vec3(x=float(gyro[i, 0]), y=float(gyro[i, 1]), z=float(gyro[i, 2])),
                ),
                covariance=twist_cov,
            ),
        )
        out.append(("/odom", "nav_msgs/msg/Odometry", int(stamps[i]) + RECEIVE_DELAY_NS, msg))
    dt = float(c["t"][1] - c["t"][0])
    omega = c["rpm"] * 2 * math.pi / 60
    prop_angle = np.mod(np.concatenate([[0.0], np.cumsum(0.5 * (omega[1:] + omega[:-1]) * dt)]), 2 * math.pi)
    fin_rate = {k: np.gradient(c[k], dt) for k in ("dr", "ds")}
    for i in range(0, n, int(LOG_HZ // 25)):
        if custom_fins:
            msg = store.types[FIN_TYPE](
                header=header(i, "base_link"),
                rudder=float(c["dr"][i]),
                stern=float(c["ds"][i]),
                bow=float(c.get("db", np.zeros(n))[i]),
                rpm=float(c["rpm"][i]),
            )
            out.append(("/fins", FIN_TYPE, int(stamps[i]) + RECEIVE_DELAY_NS, msg))
        else:
            msg = JointState(
                header=header(i, "base_link"),
                name=["rudder", "stern_plane", "propeller"],
                position=np.array([c["dr"][i], c["ds"][i], prop_angle[i]], dtype=np.float64),
                velocity=np.array([fin_rate["dr"][i], fin_rate["ds"][i], omega[i]], dtype=np.float64),
                effort=np.array([], dtype=np.float64),
            )
            out.append(
                ("/fins/joint_states", "sensor_msgs/msg/JointState", int(stamps[i]) + RECEIVE_DELAY_NS, msg)
            )
    out.sort(key=lambda m: m[2])
    return out


def write_bag(folder: Path, log: Log) -> None:
    """A rosbag2 (sqlite3, metadata v9) with the message definitions, through rosbags."""
    from rosbags.rosbag2 import Writer

    store = _typestore()
    msgs = bag_messages(log, store)
    with Writer(folder, version=9) as writer:
        conns = {}
        for topic, msgtype, _, _ in msgs:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
        for topic, msgtype, ns, msg in msgs:
            writer.write(conns[topic], ns, store.serialize_cdr(msg, msgtype))


def write_humble_bag(folder: Path, log: Log) -> None:
    """A bag as ROS 2 Humble's recorder writes it: metadata version 5, sqlite schema 3 (topics
    with QoS, no type hash) and NO message definitions, the fins in the custom FinAngles type.
    rosbags' Writer always stores definitions (it needs one for every type), so the database and
    metadata.yaml are written here; the messages are CDR-serialized by rosbags."""
    store = _typestore(custom=True)
    msgs = bag_messages(log, store, custom_fins=True)
    folder.mkdir(parents=True)
    db_name = f"{folder.name}_0.db3"
    con = sqlite3.connect(folder / db_name)
    con.executescript(
        """
        CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
        CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
          serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
        CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
          timestamp INTEGER NOT NULL, data BLOB NOT NULL);
        CREATE INDEX timestamp_idx ON messages (timestamp ASC);
        INSERT INTO schema(schema_version, ros_distro) VALUES (3, 'humble');
        """
    )
    topics: dict[str, tuple[int, str]] = {}
    counts: dict[str, int] = {}
    for topic, msgtype, _, _ in msgs:
        if topic not in topics:
            topics[topic] = (len(topics) + 1, msgtype)
            con.execute(
                "INSERT INTO topics VALUES (?, ?, ?, 'cdr', ?)",
                (topics[topic][0], topic, msgtype, HUMBLE_QOS),
            )
    con.executemany(
        "INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
        [
            (topics[topic][0], ns, bytes(store.serialize_cdr(msg, msgtype)))
            for topic, msgtype, ns, msg in msgs
        ],
    )
    con.commit()
    con.close()
    for topic, *_ in msgs:
        counts[topic] = counts.get(topic, 0) + 1
    start, end = msgs[0][2], msgs[-1][2]
    qos = HUMBLE_QOS.replace('"', '\\"').replace("\n", "\\n")
    lines = [
        "rosbag2_bagfile_information:",
        "  version: 5",
        "  storage_identifier: sqlite3",
        "  duration:",
        f"    nanoseconds: {end - start}",
        "  starting_time:",
        f"    nanoseconds_since_epoch: {start}",
        f"  message_count: {len(msgs)}",
        "  topics_with_message_count:",
    ]
    for topic, (_, msgtype) in topics.items():
        lines += [
            "    - topic_metadata:",
            f"        name: {topic}",
            f"        type: {msgtype}",
            "        serialization_format: cdr",
            f'        offered_qos_profiles: "{qos}"',
            f"      message_count: {counts[topic]}",
        ]
    lines += [
        '  compression_format: ""',
        '  compression_mode: ""',
        "  relative_file_paths:",
        f"    - {db_name}",
        "  files:",
        f"    - path: {db_name}",
        "      starting_time:",
        f"        nanoseconds_since_epoch: {start}",
        "      duration:",
        f"        nanoseconds: {end - start}",
        f"      message_count: {len(msgs)}",
    ]
    (folder / "metadata.yaml").write_text("\n".join(lines) + "\n")


def check_bag(folder: Path, log: Log, custom: bool = False) -> str:
    """Read a bag back with rosbags and compare it with the log it was made from."""
    from rosbags.highlevel import AnyReader

    store = _typestore(custom=custom)
    n_msgs: dict[str, int] = {}
    psi_err = pos_err = 0.0
    c = log.channels
    with AnyReader([folder], default_typestore=store) as reader:
        for conn, _ns, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            n_msgs[conn.topic] = n_msgs.get(conn.topic, 0) + 1
            st = msg.header.stamp
            i = int(round(((st.sec * 1_000_000_000 + st.nanosec) - BAG_EPOCH_NS) * 1e-9 * LOG_HZ))
            if conn.topic == "/imu/data":
                o = msg.orientation
                _, _, yaw = euler_of_quaternion(np.array([[o.w, o.x, o.y, o.z]]))
                psi_err = max(psi_err, abs(float(wrap_pi(math.pi / 2 - yaw[0] - c["psi"][i]))))
            elif conn.topic == "/odom":
                p = msg.pose.pose.position
                pos_err = max(pos_err, abs(p.x - c["y"][i]), abs(p.y - c["x"][i]), abs(p.z + c["z"][i]))
    counts = ", ".join(f"{k} {v}" for k, v in sorted(n_msgs.items()))
    return f"{counts}; max |psi error| {psi_err:.1e} rad, |position error| {pos_err:.1e} m"


def custom_bag_fails_without_definition(folder: Path) -> str:
    """What a reader with only the standard Humble types says about the custom topic."""
    from rosbags.highlevel import AnyReader

    try:
        with AnyReader([folder], default_typestore=_typestore()) as reader:
            conns = [c for c in reader.connections if c.topic == "/fins"]
            for conn, _ns, raw in reader.messages(connections=conns):
                reader.deserialize(raw, conn.msgtype)
                break
    except Exception as err:  # noqa: BLE001 - any rosbags error is the expected answer
        return f"{type(err).__name__}: {str(err).splitlines()[0][:100]}"
    return "read without the definition (unexpected)"


# ---- PVS -----------------------------------------------------------------------------------


def load_pvs(path: Path):
    """PVS's remus100 module and gnc module from a checkout, without running the package
    ``__init__`` files (they import matplotlib for PVS's plots, which the dynamics do not use)."""
    path = Path(path).expanduser().resolve()
    candidates = [path, path / "src" / "python_vehicle_simulator", path / "python_vehicle_simulator"]
    pkg = next((p for p in candidates if (p / "vehicles" / "remus100.py").is_file()), None)
    if pkg is None:
        raise SystemExit(f"--pvs {path}: no python_vehicle_simulator/vehicles/remus100.py there")
    for name, sub in (
        ("python_vehicle_simulator", pkg),
        ("python_vehicle_simulator.lib", pkg / "lib"),
        ("python_vehicle_simulator.vehicles", pkg / "vehicles"),
    ):
        if name not in sys.modules:
            module = types.ModuleType(name)
            module.__path__ = [str(sub)]
            sys.modules[name] = module
    remus = importlib.import_module("python_vehicle_simulator.vehicles.remus100")
    gnc = importlib.import_module("python_vehicle_simulator.lib.gnc")
    return remus, gnc, pkg


@dataclass
class State:
    eta: np.ndarray
    nu: np.ndarray
    u_actual: np.ndarray

    def copy(self) -> State:
        return State(self.eta.copy(), self.nu.copy(), self.u_actual.copy())


class Flight:
    """Flies PVS's remus100 with its own dynamics and attitude integration."""

    def __init__(self, pvs_path: Path, dt: float, fin_limit_deg: float) -> None:
        self.remus, self.gnc, self.pkg = load_pvs(pvs_path)
        self.dt = dt
        self.fin_limit = fin_limit_deg * DEG
        self.every = int(round(1.0 / (LOG_HZ * dt)))
        if abs(self.every * dt * LOG_HZ - 1.0) > 1e-9:
            raise SystemExit(f"--dt {dt} does not divide the {LOG_HZ:g} Hz logging interval")

    def vehicle(self, *args):
        v = self.remus.remus100(*args)
        v.deltaMax_r = v.deltaMax_s = self.fin_limit
        return v

    def step(self, v, s: State, command: np.ndarray) -> tuple[State, np.ndarray]:
        nu_before = s.nu.copy()
        nu, ua = v.dynamics(s.eta.copy(), s.nu.copy(), s.u_actual.copy(), command, self.dt)
        eta = self.gnc.attitudeEuler(s.eta.copy(), nu, self.dt)
        return State(eta, np.asarray(nu, float), np.asarray(ua, float)), (nu - nu_before) / self.dt

    def settle(self, rpm: float, seconds: float = 60.0, start: State | None = None) -> State:
        """A straight run at ``rpm`` with the fins at zero; position and heading reset after."""
        v = self.vehicle()
        s = (
            start.copy()
            if start
            else State(np.zeros(6), np.array([1.675e-3 * rpm, 0, 0, 0, 0, 0.0]), np.array([0, 0, rpm]))
        )
        cmd = np.array([0.0, 0.0, rpm])
        for _ in range(int(round(seconds / self.dt))):
            s, _ = self.step(v, s, cmd)
        s.eta[[0, 1, 5]] = 0.0
        s.eta[2] = Z0
        return s

    def rpm_for(self, speed: float) -> tuple[float, State]:
        """The rpm whose straight run settles at ``speed`` (u nearly proportional to rpm)."""
        rpm = speed / 1.675e-3
        s = None
        for _ in range(3):
            s = self.settle(rpm, 60.0, s)
            rpm *= speed / s.nu[0]
        s = self.settle(rpm, 40.0, s)
        return rpm, s

    def fly(self, start: State, controller, duration: float, vehicle=None) -> dict[str, np.ndarray]:
        v = vehicle or self.vehicle()
        s = start.copy()
        controller.reset(v, s)
        n_log = int(round(duration * LOG_HZ)) + 1
        rows, nu_dots = [], []
        cmd = np.zeros(3)
        for i in range((n_log - 1) * self.every + 1):
            t = i * self.dt
            cmd = controller(t, s, i)
            s_next, nu_dot = self.step(v, s, cmd)
            if i % self.every == 0:
                fins = np.clip(s.u_actual[:2], -self.fin_limit, self.fin_limit)  # what PVS uses
                rows.append(np.concatenate([[t], s.eta, s.nu, fins, [min(s.u_actual[2], v.nMax)], cmd]))
                nu_dots.append(nu_dot)
            s = s_next
        a = np.array(rows)
        return {"a": a, "nu_dot": np.array(nu_dots)}


def to_log(slug: str, label: str, group: str, flown: dict[str, np.ndarray], notes: str) -> Log:
    a = flown["a"]
    ch = {
        "t": a[:, 0],
        "u": a[:, 7],
        "v": a[:, 8],
        "w": a[:, 9],
        "p": a[:, 10],
        "q": a[:, 11],
        "r": a[:, 12],
        "phi": a[:, 4],
        "theta": a[:, 5],
        "psi": wrap_pi(a[:, 6]),
        "dr": a[:, 13],
        "ds": a[:, 14],
        "x": a[:, 1],
        "y": a[:, 2],
        "z": a[:, 3],
        "rpm": a[:, 15],
    }
    extra = {
        "nu_dot": flown["nu_dot"],
        "true_nu": a[:, 7:13].copy(),
        "true_phi": a[:, 4].copy(),
        "true_theta": a[:, 5].copy(),
    }
    return Log(slug, label, group, ch, extra, notes)


# ---- our command programs ------------------------------------------------------------------


class Zigzag:
    """Rudder (psi) or stern-plane (theta) zigzag: ``direction`` +1 drives the angle up
    (starboard, rise). A positive PVS rudder raises psi; a positive stern plane lowers theta."""

    def __init__(
        self, surface: str, amp_deg: float, switch_deg: float, first: str, rpm: float, start_s: float = 2.0
    ):
        self.k = 0 if surface == "rudder" else 1
        self.idx = 5 if surface == "rudder" else 4
        self.gain = 1.0 if surface == "rudder" else -1.0
        self.amp, self.switch = amp_deg * DEG, switch_deg * DEG
        self.first = 1.0 if first in ("starboard", "rise") else -1.0
        self.rpm, self.start = rpm, start_s

    def reset(self, vehicle, s: State) -> None:
        self.d = self.first
        self.ref = float(s.eta[self.idx])

    def __call__(self, t: float, s: State, i: int) -> np.ndarray:
        cmd = np.array([0.0, 0.0, self.rpm])
        if t < self.start:
            self.ref = float(s.eta[self.idx])
            return cmd
        if self.d * (s.eta[self.idx] - self.ref) >= self.switch:
            self.d = -self.d
        cmd[self.k] = self.gain * self.d * self.amp
        return cmd


class Schedule:
    """Piecewise-constant fins and rpm: ``steps[k]`` = [(t, value), ...] for k = rudder, stern,
    rpm (radians, rpm); each holds from its time on."""

    def __init__(self, rudder=(), stern=(), rpm=((0.0, 0.0),)):
        self.steps = [sorted(rudder), sorted(stern), sorted(rpm)]

    def reset(self, vehicle, s: State) -> None:
        pass

    def __call__(self, t: float, s: State, i: int) -> np.ndarray:
        out = np.zeros(3)
        for k, steps in enumerate(self.steps):
            for t0, value in steps:
                if t >= t0:
                    out[k] = value
        return out


def multistep(rng: np.random.Generator, amp: float, t0: float, t1: float, hold: tuple[float, float]):
    """Three-level (-A, 0, +A) steps with random holds; consecutive levels differ."""
    out, t, last = [(0.0, 0.0)], t0, None
    while t < t1:
        level = float(rng.choice([x for x in (-1.0, 0.0, 1.0) if x != last]))
        out.append((t, level * amp))
        last = level
        t += float(rng.uniform(*hold))
    return out


class Autopilot:
    """PVS's own depthHeadingAutopilot (integral SMC heading, successive-loop PID depth), called
    at 50 Hz with its set points changed at the given times."""

    def __init__(self, rpm: float, psi_steps, z_steps, every: int, dt: float):
        self.rpm, self.psi_steps, self.z_steps = rpm, psi_steps, z_steps
        self.every, self.dt = every, dt

    def reset(self, vehicle, s: State) -> None:
        self.v = vehicle
        vehicle.z_d = float(s.eta[2])  # the depth reference filter starts at the start depth
        vehicle.psi_d = float(s.eta[5])
        self.cmd = np.array([0.0, 0.0, self.rpm])

    def __call__(self, t: float, s: State, i: int) -> np.ndarray:
        if i % self.every == 0:
            self.v.ref_psi = [v for t0, v in self.psi_steps if t >= t0][-1]
            self.v.ref_z = [v for t0, v in self.z_steps if t >= t0][-1]
            self.v.ref_n = self.rpm
            self.cmd = np.asarray(
                self.v.depthHeadingAutopilot(s.eta.copy(), s.nu.copy(), self.every * self.dt), float
            )
        return self.cmd


# ---- the run list --------------------------------------------------------------------------

SPEEDS = {"cruise": 2.0, "slow": 1.16, "fast": 2.53, "low": 1.1}


@dataclass(frozen=True)
class RunSpec:
    slug: str
    label: str
    group: str
    speed: str
    duration_s: float
    make: Callable[[dict[str, float], Flight], object]
    note: str = ""


def run_specs(seed: int = 5) -> list[RunSpec]:
    specs: list[RunSpec] = []
    side = {"stbd": "starboard", "port": "port"}

    def zz(amp, sp, first):
        return lambda rpm, fl: Zigzag("rudder", amp, amp, side[first], rpm[sp])

    for amp in (20, 10):
        for first in ("stbd", "port"):
            group = "training" if amp == 20 else "validation"
            specs.append(
                RunSpec(
                    f"zigzag-{amp}-{amp}-{first}",
                    f"zigzag {amp}/{amp} {first}",
                    group,
                    "cruise",
                    60.0,
                    zz(amp, "cruise", first),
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
                        90.0 if sp == "slow" else 60.0,
                        zz(amp, sp, first),
                    )
                )
    for deg in (20, 10):
        for s_name, sign in (("stbd", 1.0), ("port", -1.0)):
            group = "training" if deg == 20 else "validation"
            specs.append(
                RunSpec(
                    f"turn-{deg}-{s_name}",
                    f"turn {deg} deg {s_name}",
                    group,
                    "cruise",
                    100.0,
                    lambda rpm, fl, d=deg, sg=sign: Schedule(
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
            60.0,
            lambda rpm, fl: Zigzag("stern", 10, 10, "dive", rpm["cruise"]),
        )
    )
    specs.append(
        RunSpec(
            "multistep-rudder-stern",
            "multistep rudder 15 + stern 6 deg",
            "training",
            "cruise",
            90.0,
            lambda rpm, fl: Schedule(
                rudder=multistep(np.random.default_rng([seed, 0]), 15 * DEG, 2.0, 88.0, (2.0, 5.0)),
                stern=multistep(np.random.default_rng([seed, 1]), 6 * DEG, 3.0, 88.0, (1.5, 4.0)),
                rpm=[(0.0, rpm["cruise"])],
            ),
            "rudder levels -15/0/15 deg held 2-5 s, stern -6/0/6 deg held 1.5-4 s",
        )
    )
    specs.append(
        RunSpec(
            "rpm-step-2.0-1.1ms",
            "rpm step 2.0 -> 1.1 m/s with rudder steps",
            "validation",
            "cruise",
            120.0,
            lambda rpm, fl: Schedule(
                rudder=multistep(np.random.default_rng([seed, 2]), 10 * DEG, 5.0, 118.0, (3.0, 6.0)),
                rpm=[(0.0, rpm["cruise"]), (30.0, rpm["low"])],
            ),
            "rpm steps from the 2.0 m/s value to the 1.1 m/s value at t = 30 s; rudder -10/0/10 deg held 3-6 s",
        )
    )
    specs.append(
        RunSpec(
            "autopilot-heading-depth",
            "autopilot heading and depth",
            "validation",
            "cruise",
            150.0,
            lambda rpm, fl: Autopilot(
                rpm["cruise"],
                psi_steps=[(0.0, 0.0), (5.0, 40.0), (55.0, -30.0), (105.0, 15.0)],
                z_steps=[(0.0, Z0), (10.0, Z0 + 8.0), (80.0, Z0 - 4.0)],
                every=fl.every,
                dt=fl.dt,
            ),
            "PVS depthHeadingAutopilot at 50 Hz; psi set points 0, 40 (5 s), -30 (55 s), 15 deg (105 s); "
            f"depth {Z0:g}, {Z0 + 8:g} (10 s), {Z0 - 4:g} m (80 s) through its 0.02 rad/s reference filter",
        )
    )
    return specs


IDENTIFICATION = """\
derivatives: savgol
solver: svr-fast
dofs: [Y, Z, K, M, N]
"""


def write_set(
    folder: Path,
    logs: list[Log],
    kind: str,
    speed: float,
    vehicle: str,
    tool: str,
    extra_keys: str = "",
    desc: str = "",
) -> int:
    """CSV logs and session.yaml in ``folder``; returns the bytes written."""
    folder.mkdir(parents=True, exist_ok=True)
    total = 0
    entries: dict[str, list[str]] = {"training": [], "validation": []}
    for log in logs:
        path = folder / f"{log.slug}.csv"
        header = (
            f"{log.label}: {desc}, {kind} ({tool})\n"
            f"{LOG_HZ:g} Hz; SI units, angles in rad; NED / FRD body axes; fins with the simulator's sign\n"
            + (f"{log.notes}\n" if log.notes else "")
        )
        write_csv(path, log, header.rstrip("\n"))
        total += path.stat().st_size
        entries[log.group].append(f"{{type: log, file: {path.name}, label: {log.label}{extra_keys}}}")
    text = session_text(
        name=f"{folder.parent.name}-{folder.name}",
        description=f"{desc}: {kind} logs, identified with the bundled {vehicle} as the prior.",
        vehicle=vehicle,
        speed_m_s=speed,
        entries=entries,
        header=f"Foreign test data written by {tool}: the logs are not auvtui's own model.",
        identification=IDENTIFICATION,
    )
    (folder / "session.yaml").write_text(text)
    return total


def write_readme(out: Path, doc: str | None, said: Sequence[str], argv: Sequence[str] | None) -> None:
    """OUT/README.txt: what the files are (the script's docstring) and this run's summary."""
    cmd = " ".join(["python", sys.argv[0], *(sys.argv[1:] if argv is None else argv)])
    text = (doc or "").strip() + "\n\nWritten by: " + cmd + "\n\n" + "\n".join(said) + "\n"
    out.mkdir(parents=True, exist_ok=True)
    (out / "README.txt").write_text(text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--pvs", type=Path, default=DEFAULT_PVS, help="PythonVehicleSimulator checkout (src folder)"
    )
    ap.add_argument("--out", type=Path, required=True, help="output root: clean/, noisy/, mat/, bags/")
    ap.add_argument("--dt", type=float, default=0.005, help="integration step, s (divides 0.02)")
    ap.add_argument("--seed", type=int, default=2026, help="noise seed (numpy SeedSequence)")
    ap.add_argument(
        "--noise", type=float, default=1.0, help="multiple of the listed sensor noise (default 1)"
    )
    ap.add_argument("--no-noise", action="store_true", help="write clean/ only (no noisy/, mat/, bags/)")
    ap.add_argument("--no-mat", action="store_true", help="skip the MATLAB files")
    ap.add_argument("--no-bags", action="store_true", help="skip the ROS 2 bags")
    ap.add_argument("--fin-limit-deg", type=float, default=20.0, help="fin saturation (PVS ships 15 deg)")
    ap.add_argument("--only", nargs="*", default=None, help="only these run slugs (quick tries)")
    args = ap.parse_args(argv)
    said: list[str] = []

    def say(line: str) -> None:
        print(line)
        said.append(line)

    tool = "tools/make_foreign_logs.py"
    fl = Flight(args.pvs, args.dt, args.fin_limit_deg)
    say(f"PVS remus100 from {fl.pkg}; dt {args.dt:g} s, fin limit {args.fin_limit_deg:g} deg")
    rpm, starts = {}, {}
    for name, speed in SPEEDS.items():
        rpm[name], starts[name] = fl.rpm_for(speed)
        s = starts[name]
        say(
            f"  {name:6s} {speed:.2f} m/s: {rpm[name]:7.1f} rpm -> steady u {s.nu[0]:.4f} m/s, "
            f"v {s.nu[1]:+.5f}, heel {s.eta[3] / DEG:+.3f} deg, pitch {s.eta[4] / DEG:+.3f} deg"
        )
    specs = [s for s in run_specs() if args.only is None or s.slug in args.only]
    logs: list[Log] = []
    for spec in specs:
        t0 = time.perf_counter()
        ctrl = spec.make(rpm, fl)
        vehicle = (
            fl.vehicle("depthHeadingAutopilot", Z0, 0, rpm["cruise"]) if isinstance(ctrl, Autopilot) else None
        )
        flown = fl.fly(starts[spec.speed], ctrl, spec.duration_s, vehicle)
        note = f"PVS remus100, start {SPEEDS[spec.speed]:.2f} m/s ({rpm[spec.speed]:.1f} rpm). {spec.note}".strip()
        log = to_log(spec.slug, spec.label, spec.group, flown, note)
        logs.append(log)
        c = log.channels
        say(
            f"  {spec.slug:32s} {spec.group:10s} {spec.duration_s:5.0f} s  u {c['u'].min():.2f}-{c['u'].max():.2f}  "
            f"|r| {np.abs(c['r']).max() / DEG:4.1f} deg/s  phi {c['phi'].min() / DEG:+5.1f}..{c['phi'].max() / DEG:+5.1f}  "
            f"theta {c['theta'].min() / DEG:+5.1f}..{c['theta'].max() / DEG:+5.1f}  z {c['z'].min():.1f}-{c['z'].max():.1f}  "
            f"|dr| {np.abs(c['dr']).max() / DEG:4.1f} |ds| {np.abs(c['ds']).max() / DEG:4.1f} deg  ({time.perf_counter() - t0:.1f} s)"
        )
    desc = "PythonVehicleSimulator remus100 (not auvtui's model)"
    scale = ", scale: {dr: -1}"
    size = write_set(args.out / "clean", logs, "noise-free", SPEEDS["cruise"], "remus100", tool, scale, desc)
    say(f"clean/: {len(logs)} logs, {size / 1e6:.1f} MB, session.yaml")
    if args.no_noise:
        write_readme(args.out, __doc__, said, argv)
        return 0
    root = np.random.SeedSequence(args.seed)
    noisy = [add_noise(log, child, args.noise) for log, child in zip(logs, root.spawn(len(logs)))]
    kind = f"noisy ({args.noise:g} x: gyro 0.1 deg/s, phi/theta 0.25 deg, psi 0.5 deg, DVL 0.01 m/s, depth 0.01 m, x/y 0.1 m, fins 0.1 deg; seed {args.seed})"
    size = write_set(args.out / "noisy", noisy, kind, SPEEDS["cruise"], "remus100", tool, scale, desc)
    say(f"noisy/: {len(noisy)} logs, {size / 1e6:.1f} MB, session.yaml")
    if not args.no_mat:
        folder = args.out / "mat"
        folder.mkdir(parents=True, exist_ok=True)
        entries: dict[str, list[str]] = {"training": [], "validation": []}
        for log in noisy:
            info = f"{log.label}; {desc}; {kind}; struct auv: degrees, deg/s, m, m/s, rpm; PVS fin signs ({tool})"
            write_mat73(folder / f"{log.slug}.mat", "auv", mat_fields(log), info)
            columns, units = mat_entry_keys(log)
            entries[log.group].append(
                f"{{type: log, file: {log.slug}.mat, label: {log.label}, columns: {flow(columns)}, "
                f"units: {flow(units)}, scale: {{dr: -1}}}}"
            )
        text = session_text(
            name="pvs-remus100-mat",
            description=f"{desc}: the noisy logs as MATLAB v7.3 structs in degrees.",
            vehicle="remus100",
            speed_m_s=SPEEDS["cruise"],
            entries=entries,
            header=f"Foreign test data written by {tool}.",
            identification=IDENTIFICATION,
        )
        (folder / "session.yaml").write_text(text)
        say(f"mat/: {len(noisy)} MATLAB v7.3 files, session.yaml")
    if not args.no_bags:
        folder = args.out / "bags"
        folder.mkdir(parents=True, exist_ok=True)
        for log in noisy:
            target = folder / log.slug
            if target.exists():
                shutil.rmtree(target)  # rosbags never overwrites a bag
            write_bag(target, log)
            say(f"  bags/{log.slug}: {check_bag(target, log)}")
        pick = next((log for log in noisy if log.slug == "zigzag-20-20-stbd"), noisy[0])
        custom = folder / "custom-fins"
        (custom / "auv_msgs" / "msg").mkdir(parents=True, exist_ok=True)
        (custom / "auv_msgs" / "msg" / "FinAngles.msg").write_text(FIN_MSG)
        target = custom / pick.slug
        if target.exists():
            shutil.rmtree(target)
        write_humble_bag(target, pick)
        say(f"  bags/custom-fins/{pick.slug} (Humble layout): {check_bag(target, pick, custom=True)}")
        say(f"    without auv_msgs/msg/FinAngles registered: {custom_bag_fails_without_definition(target)}")
    write_readme(args.out, __doc__, said, argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
