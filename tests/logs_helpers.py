"""Small trial logs built by the tests: known signals, written as CSV, .mat or bags."""

from __future__ import annotations

from pathlib import Path

import numpy as np

CANON = ("t", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "dr", "ds", "db")


def signals(n: int = 1001, dt: float = 0.02, t0: float = 0.0) -> dict[str, np.ndarray]:
    """Smooth, distinct signals in SI, each rate the derivative of its angle (as on a vehicle):
    phi = 0.06 sin(0.3 t + 5), p = phi'; theta = 0.07 sin(0.3 t + 6), q = theta';
    psi = 0.2 t + 0.5 sin(0.3 t), r = psi' (a steady turn with a weave)."""
    t = t0 + dt * np.arange(n)
    out = {"t": t, "u": 1.5 + 0.05 * np.sin(0.2 * t)}
    for k, ch in enumerate(("v", "w")):
        out[ch] = 0.01 * (k + 1) * np.sin(0.3 * t + k)
    out["phi"], out["p"] = 0.06 * np.sin(0.3 * t + 5), 0.018 * np.cos(0.3 * t + 5)
    out["theta"], out["q"] = 0.07 * np.sin(0.3 * t + 6), 0.021 * np.cos(0.3 * t + 6)
    out["psi"], out["r"] = 0.2 * t + 0.5 * np.sin(0.3 * t), 0.2 + 0.15 * np.cos(0.3 * t)
    for k, ch in enumerate(("dr", "ds", "db")):
        out[ch] = 0.1 * np.sin(0.5 * t + k)
    return {c: out[c] for c in CANON}


def write_csv(
    path: Path,
    cols: dict[str, np.ndarray],
    *,
    delimiter: str = ",",
    header_comment: str = "",
    fmt: str = "{:.17g}",
    extra: dict[str, list[str]] | None = None,
) -> Path:
    """Columns as a CSV with a header row (``extra`` adds text columns)."""
    names = list(cols) + list(extra or {})
    n = len(next(iter(cols.values())))
    lines = []
    if header_comment:
        lines.append(f"# {header_comment}")
    lines.append(delimiter.join(names))
    for i in range(n):
        row = [fmt.format(float(cols[c][i])) for c in cols]
        row += [extra[c][i] for c in (extra or {})]
        lines.append(delimiter.join(row))
    path.write_text("\n".join(lines) + "\n")
    return path


def write_mat73(path: Path, variables: dict, *, header: bool = True) -> Path:
    """A MATLAB v7.3 file as MATLAB writes one: HDF5 after a 512-byte text header, arrays stored
    column-major (transposed), MATLAB_class attributes, strings as uint16 char arrays, cell
    arrays of strings as object references, structs as groups."""
    import h5py

    def put(group, name, value, refs):
        if isinstance(value, dict):
            sub = group.create_group(name)
            sub.attrs["MATLAB_class"] = np.bytes_("struct")
            for k, v in value.items():
                put(sub, k, v, refs)
        elif isinstance(value, str):
            ds = group.create_dataset(name, data=np.array([[ord(c)] for c in value], dtype=np.uint16))
            ds.attrs["MATLAB_class"] = np.bytes_("char")
        elif isinstance(value, list):  # cell array of strings (a k x 1 cell)
            ref_list = []
            for j, text in enumerate(value):
                ds = refs.create_dataset(
                    f"{name}_{j}", data=np.array([[ord(c) for c in text]], dtype=np.uint16).T
                )
                ds.attrs["MATLAB_class"] = np.bytes_("char")
                ref_list.append(ds.ref)
            cell = group.create_dataset(name, data=np.array([ref_list], dtype=h5py.ref_dtype))
            cell.attrs["MATLAB_class"] = np.bytes_("cell")
        else:
            arr = np.asarray(value, dtype=np.float64)
            if arr.ndim == 1:
                arr = arr[:, None]  # MATLAB vectors are n x 1
            ds = group.create_dataset(name, data=arr.T)  # column-major: stored k x n
            ds.attrs["MATLAB_class"] = np.bytes_("double")

    with h5py.File(path, "w", userblock_size=512 if header else 0) as f:
        refs = f.create_group("#refs#")
        for k, v in variables.items():
            put(f, k, v, refs)
    if header:
        text = (
            b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Tue Dec 15 12:00:00 2026 HDF5 schema 1.00 ."
        )
        block = text.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02IM"
        with open(path, "r+b") as f:
            f.write(block)
    return path


def quaternion_zyx(phi, theta, psi):
    """(x, y, z, w) of the rotation Rz(psi) Ry(theta) Rx(phi) (the textbook half-angle formulas)."""
    cr, sr = np.cos(phi / 2), np.sin(phi / 2)
    cp, sp = np.cos(theta / 2), np.sin(theta / 2)
    cy, sy = np.cos(psi / 2), np.sin(psi / 2)
    w = cr * cp * cy + sr * sp * sy
    x = sr * cp * cy - cr * sp * sy
    y = cr * sp * cy + sr * cp * sy
    z = cr * cp * sy - sr * sp * cy
    return x, y, z, w


def write_bag(
    path: Path,
    ros: int,
    *,
    duration: float = 8.0,
    t0_ns: int = 1_700_000_000_000_000_000,
    latency_ns: int = 3_000_000,
    skip_imu: tuple[int, int] | None = None,
    stamp_back_imu: int | None = None,
    compression: str | None = None,
) -> Path:
    """A small bag as a vehicle logs one: IMU (sensor_msgs/Imu, 50 Hz, header stamps), DVL
    (geometry_msgs/TwistStamped, 10 Hz), fins (std_msgs/Float64MultiArray, 20 Hz, no header) and
    depth (std_msgs/Float64, 5 Hz). Signals (t in s from the first stamp):
    u = 1.5 + 0.01 t, v = 0.02 - 0.001 t, w = 0.005 t; phi = 0.05 sin t, theta = 0.03 cos t,
    psi = 0.5 t + 0.2 (1 - cos 0.5 t) (wraps); p = phi', q = theta', r = psi';
    dr = 0.001 t, ds = -0.002 t, db = 0.0005 t; z = 10 + 0.1 t. ``compression``: ROS 1 chunks
    compressed with ``bz2`` or ``lz4``."""
    from rosbags.typesys import Stores, get_typestore

    if ros == 1:
        from rosbags.rosbag1 import Writer

        store = get_typestore(Stores.ROS1_NOETIC)
        writer = Writer(path)
        if compression:
            writer.set_compression(getattr(Writer.CompressionFormat, compression.upper()))
        serialize = store.serialize_ros1
    else:
        from rosbags.rosbag2 import Writer

        store = get_typestore(Stores.ROS2_HUMBLE)
        writer = Writer(path, version=9)
        serialize = store.serialize_cdr
    T = store.types
    Time = T["builtin_interfaces/msg/Time"]
    Header = T["std_msgs/msg/Header"]
    V3 = T["geometry_msgs/msg/Vector3"]
    Q = T["geometry_msgs/msg/Quaternion"]
    Imu, Twist, TwistStamped = (
        T["sensor_msgs/msg/Imu"],
        T["geometry_msgs/msg/Twist"],
        T["geometry_msgs/msg/TwistStamped"],
    )
    F64, F64A = T["std_msgs/msg/Float64"], T["std_msgs/msg/Float64MultiArray"]
    Layout = T["std_msgs/msg/MultiArrayLayout"]

    def header(ns, seq=0):
        stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        if ros == 1:
            return Header(seq=seq, stamp=stamp, frame_id="base_link")
        return Header(stamp=stamp, frame_id="base_link")

    cov = np.zeros(9)
    msgs = []
    for k in range(round(duration * 50) + 1):
        if skip_imu and skip_imu[0] <= k < skip_imu[1]:
            continue
        t = k * 0.02
        ns = t0_ns + k * 20_000_000
        stamp = ns - 50_000_000 if k == stamp_back_imu else ns  # a stamp before its predecessor's
        x, y, z, w = quaternion_zyx(0.05 * np.sin(t), 0.03 * np.cos(t), 0.5 * t + 0.2 * (1 - np.cos(0.5 * t)))
        msg = Imu(
            header=header(stamp, k),
            orientation=Q(x=x, y=y, z=z, w=w),
            orientation_covariance=cov,
            angular_velocity=V3(x=0.05 * np.cos(t), y=-0.03 * np.sin(t), z=0.5 + 0.1 * np.sin(0.5 * t)),
            angular_velocity_covariance=cov,
            linear_acceleration=V3(x=0.0, y=0.0, z=9.81),
            linear_acceleration_covariance=cov,
        )
        msgs.append(("/imu/data", Imu, ns + latency_ns, msg))
    for k in range(round(duration * 10) + 1):
        t = k * 0.1
        ns = t0_ns + k * 100_000_000
        tw = Twist(
            linear=V3(x=1.5 + 0.01 * t, y=0.02 - 0.001 * t, z=0.005 * t), angular=V3(x=0.0, y=0.0, z=0.0)
        )
        msgs.append(
            ("/dvl/twist", TwistStamped, ns + latency_ns, TwistStamped(header=header(ns, k), twist=tw))
        )
    for k in range(round(duration * 20) + 1):
        t = k * 0.05
        ns = t0_ns + k * 50_000_000
        fins = F64A(layout=Layout(dim=[], data_offset=0), data=np.array([0.001 * t, -0.002 * t, 0.0005 * t]))
        msgs.append(("/fins/feedback", F64A, ns, fins))
    for k in range(round(duration * 5) + 1):
        t = k * 0.2
        msgs.append(("/depth", F64, t0_ns + k * 200_000_000, F64(data=10 + 0.1 * t)))
    msgs.sort(key=lambda m: m[2])
    with writer:
        conns = {}
        for topic, typ in (
            ("/imu/data", Imu),
            ("/dvl/twist", TwistStamped),
            ("/fins/feedback", F64A),
            ("/depth", F64),
        ):
            conns[topic] = writer.add_connection(topic, typ.__msgtype__, typestore=store)
        for topic, typ, ns, msg in msgs:
            writer.write(conns[topic], ns, serialize(msg, typ.__msgtype__))
    return path


BAG_COLUMNS = {
    "u": "/dvl/twist:twist.linear.x",
    "v": "/dvl/twist:twist.linear.y",
    "w": "/dvl/twist:twist.linear.z",
    "p": "/imu/data:angular_velocity.x",
    "q": "/imu/data:angular_velocity.y",
    "r": "/imu/data:angular_velocity.z",
    "phi": "/imu/data:orientation",
    "theta": "/imu/data:orientation",
    "psi": "/imu/data:orientation",
    "dr": "/fins/feedback:data[0]",
    "ds": "/fins/feedback:data[1]",
    "db": "/fins/feedback:data[2]",
    "z": "/depth:data",
}


# ---- a vehicle's motion with consistent kinematics, in NED/FRD and as ROS ENU/FLU -------------


def kinematic_signals(n: int = 2501, dt: float = 0.02, z0: float = 20.0) -> dict[str, np.ndarray]:
    """A turning, pitching, rolling run in NED/FRD whose channels agree exactly (Fossen,
    Handbook of Marine Craft Hydrodynamics, Eq. 2.29 and 2.41): the attitude is given, p, q,
    r follow from the Euler rates, x, y, z from R(phi, theta, psi) (u, v, w) integrated
    (trapezoid, a 10x finer step)."""
    fine = 10
    tf = dt / fine * np.arange((n - 1) * fine + 1)

    def at(t):
        u = 1.5 + 0.05 * np.sin(0.2 * t)
        v = 0.05 * np.sin(0.3 * t)
        w = 0.02 * np.cos(0.25 * t)
        phi, dphi = 0.05 * np.sin(0.4 * t), 0.02 * np.cos(0.4 * t)
        theta, dtheta = 0.15 * np.sin(0.1 * t), 0.015 * np.cos(0.1 * t)
        psi, dpsi = 0.1 * t + 0.5 * np.sin(0.3 * t), 0.1 + 0.15 * np.cos(0.3 * t)
        return u, v, w, phi, dphi, theta, dtheta, psi, dpsi

    u, v, w, phi, dphi, theta, dtheta, psi, dpsi = at(tf)
    cf, sf, ct, st, cs, ss = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    xd = u * cs * ct + v * (cs * st * sf - ss * cf) + w * (ss * sf + cs * cf * st)
    yd = u * ss * ct + v * (cs * cf + sf * st * ss) + w * (ss * st * cf - cs * sf)
    zd = -u * st + v * ct * sf + w * ct * cf

    def integral(f):
        return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * (tf[1] - tf[0]))])[::fine]

    t = dt * np.arange(n)
    u, v, w, phi, dphi, theta, dtheta, psi, dpsi = at(t)
    out = {"t": t, "u": u, "v": v, "w": w}
    out["p"] = dphi - dpsi * np.sin(theta)
    out["q"] = dtheta * np.cos(phi) + dpsi * np.cos(theta) * np.sin(phi)
    out["r"] = -dtheta * np.sin(phi) + dpsi * np.cos(theta) * np.cos(phi)
    out.update(phi=phi, theta=theta, psi=psi)
    for k, ch in enumerate(("dr", "ds", "db")):
        out[ch] = 0.1 * np.sin(0.5 * t + k)
    out.update(x=100.0 + integral(xd), y=-50.0 + integral(yd), z=z0 + integral(zd))
    return out


def enu_flu(s: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """NED/FRD channels as a ROS (REP 103/105) log has them: x_e = y_n, y_e = x_n, z_u = -z_d;
    FLU body (u, -v, -w), (p, -q, -r); ZYX Euler angles of the ENU<-FLU attitude phi, -theta,
    pi/2 - psi (wrapped, as a quaternion's yaw is)."""
    out = dict(s)
    out["x"], out["y"], out["z"] = s["y"], s["x"], -s["z"]
    for ch in ("v", "w", "q", "r"):
        out[ch] = -s[ch]
    out["theta"] = -s["theta"]
    out["psi"] = np.angle(np.exp(1j * (np.pi / 2 - s["psi"])))
    return out


def quaternion_of_rotation(R: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix (Shepperd's method, the largest-diagonal branch)."""
    tr = np.trace(R)
    if tr > 0:
        S = np.sqrt(tr + 1.0) * 2
        return ((R[2, 1] - R[1, 2]) / S, (R[0, 2] - R[2, 0]) / S, (R[1, 0] - R[0, 1]) / S, 0.25 * S)
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    S = np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k]) * 2
    q = np.zeros(4)
    q[i] = 0.25 * S
    q[j] = (R[j, i] + R[i, j]) / S
    q[k] = (R[k, i] + R[i, k]) / S
    q[3] = (R[k, j] - R[j, k]) / S
    return float(q[0]), float(q[1]), float(q[2]), float(q[3])


def rot_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rz(psi) Ry(theta) Rx(phi), typed from the elementary rotations."""
    cf, sf, ct, st, cs, ss = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    Rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    Ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    Rz = np.array([[cs, -ss, 0], [ss, cs, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


#: NED <- ENU and FLU <- FRD as matrices (typed: swap x and y, negate z; negate y and z)
R_NED_ENU = np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]])
R_FLU_FRD = np.diag([1.0, -1, -1])

ROS_COLUMNS = {
    "u": "/odom:twist.twist.linear.x",
    "v": "/odom:twist.twist.linear.y",
    "w": "/odom:twist.twist.linear.z",
    "p": "/imu/data:angular_velocity.x",
    "q": "/imu/data:angular_velocity.y",
    "r": "/imu/data:angular_velocity.z",
    "phi": "/imu/data:orientation",
    "theta": "/imu/data:orientation",
    "psi": "/imu/data:orientation",
    "dr": "/fins/joint_states:position[0]",
    "ds": "/fins/joint_states:position[1]",
    "x": "/odom:pose.pose.position.x",
    "y": "/odom:pose.pose.position.y",
    "z": "/odom:pose.pose.position.z",
}


def write_ros_bag(
    path: Path,
    s: dict[str, np.ndarray],
    *,
    rates: tuple[int, int, int] = (50, 10, 25),
    noise: dict[str, float] | None = None,
    seed: int = 1,
    custom_fins: str | None = None,
    t0_ns: int = 1_714_000_000_000_000_000,
    odom_offset_ns: int = 0,
) -> Path:
    """A ROS 2 bag of the NED/FRD channels ``s`` (sampled at ``rates[0]`` Hz) as a ROS vehicle
    records them (REP 103/105): sensor_msgs/Imu at rates[0] (the ENU<-FLU orientation as
    R_NED<-ENU^T R R_FLU<-FRD^T, FLU rates), nav_msgs/Odometry at rates[1] (ENU position, FLU
    twist), sensor_msgs/JointState fins (dr, ds) at rates[2]. ``noise`` (SI, per channel) is
    added on each topic's own samples. ``custom_fins``: the fins as that custom type
    (``rudder``, ``stern`` fields) in a bag without definitions (ROS 2 Humble's layout)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    if custom_fins:
        store.register(get_types_from_msg(FIN_MSG, custom_fins))
    T = store.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    V3, Q, P = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Point"]
    Pose, PoseC = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/PoseWithCovariance"]
    Tw, TwC = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/TwistWithCovariance"]
    rng = np.random.default_rng(seed)
    n = s["t"].size
    dt = float(s["t"][1] - s["t"][0])
    step = {k: round(rates[0] / r) for k, r in zip(("imu", "odom", "fins"), rates)}

    def noisy(ch, idx):
        x = s[ch][idx]
        sigma = (noise or {}).get(ch, 0.0)
        return x + sigma * rng.standard_normal(x.size) if sigma else x

    def header(i, frame="base_link"):
        ns = t0_ns + round(s["t"][i] * 1e9)
        return Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=frame)

    msgs = []
    i_imu = np.arange(0, n, step["imu"])
    ch = {c: noisy(c, i_imu) for c in ("p", "q", "r", "phi", "theta", "psi")}
    for j, i in enumerate(i_imu):
        R = R_NED_ENU.T @ rot_zyx(ch["phi"][j], ch["theta"][j], ch["psi"][j]) @ R_FLU_FRD.T
        x, y, z, w = quaternion_of_rotation(R)
        msg = T["sensor_msgs/msg/Imu"](
            header=header(i),
            orientation=Q(x=x, y=y, z=z, w=w),
            orientation_covariance=np.zeros(9),
            angular_velocity=V3(x=float(ch["p"][j]), y=float(-ch["q"][j]), z=float(-ch["r"][j])),
            angular_velocity_covariance=np.zeros(9),
            linear_acceleration=V3(x=0.0, y=0.0, z=9.81),
            linear_acceleration_covariance=np.zeros(9),
        )
        msgs.append(("/imu/data", "sensor_msgs/msg/Imu", t0_ns + round(s["t"][i] * 1e9) + 2_000_000, msg))
    i_odom = np.arange(0, n, step["odom"])
    ch = {c: noisy(c, i_odom) for c in ("u", "v", "w", "x", "y", "z")}
    for j, i in enumerate(i_odom):
        pose = Pose(
            position=P(x=float(ch["y"][j]), y=float(ch["x"][j]), z=float(-ch["z"][j])),
            orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0),
        )
        twist = Tw(
            linear=V3(x=float(ch["u"][j]), y=float(-ch["v"][j]), z=float(-ch["w"][j])),
            angular=V3(x=0.0, y=0.0, z=0.0),
        )
        hdr = header(i, "odom")
        if odom_offset_ns:
            ns = t0_ns + odom_offset_ns + round(s["t"][i] * 1e9)
            hdr = Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id="odom")
        msg = T["nav_msgs/msg/Odometry"](
            header=hdr,
            child_frame_id="base_link",
            pose=PoseC(pose=pose, covariance=np.zeros(36)),
            twist=TwC(twist=twist, covariance=np.zeros(36)),
        )
        msgs.append(("/odom", "nav_msgs/msg/Odometry", t0_ns + round(s["t"][i] * 1e9) + 2_000_000, msg))
    i_fins = np.arange(0, n, step["fins"])
    ch = {c: noisy(c, i_fins) for c in ("dr", "ds", "db") if c in s}
    for j, i in enumerate(i_fins):
        if custom_fins:
            msg = T[custom_fins](
                header=header(i), rudder=float(ch["dr"][j]), stern=float(ch["ds"][j]), bow=0.0, rpm=1000.0
            )
            msgs.append(("/fins", custom_fins, t0_ns + round(s["t"][i] * 1e9) + 1_000_000, msg))
        else:
            names = ["rudder", "stern_plane", "bow_plane"][: len(ch)]
            msg = T["sensor_msgs/msg/JointState"](
                header=header(i),
                name=names,
                position=np.array([ch[c][j] for c in ch]),
                velocity=np.zeros(len(ch)),
                effort=np.zeros(0),
            )
            msgs.append(
                (
                    "/fins/joint_states",
                    "sensor_msgs/msg/JointState",
                    t0_ns + round(s["t"][i] * 1e9) + 1_000_000,
                    msg,
                )
            )
    msgs.sort(key=lambda m: m[2])
    del dt
    if custom_fins:
        write_humble_bag(path, msgs, store)
        return path
    from rosbags.rosbag2 import Writer

    with Writer(path, version=9) as writer:
        conns = {}
        for topic, msgtype, _, _ in msgs:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
        for topic, msgtype, ns, msg in msgs:
            writer.write(conns[topic], ns, store.serialize_cdr(msg, msgtype))
    return path


FIN_MSG = """\
# Fin angles (rad)
std_msgs/Header header
float64 rudder
float64 stern
float64 bow
float64 rpm
"""


def write_humble_bag(folder: Path, msgs: list, store) -> None:
    """A bag as ROS 2 Humble's recorder writes it: metadata version 5, sqlite schema 3, no
    message definitions (rosbags' Writer always stores them, so the files are written here)."""
    import sqlite3

    folder.mkdir(parents=True)
    db = f"{folder.name}_0.db3"
    con = sqlite3.connect(folder / db)
    con.executescript(
        "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);"
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,"
        " serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,"
        " timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
        "INSERT INTO schema(schema_version, ros_distro) VALUES (3, 'humble');"
    )
    topics: dict[str, tuple[int, str]] = {}
    for topic, msgtype, _, _ in msgs:
        if topic not in topics:
            topics[topic] = (len(topics) + 1, msgtype)
            con.execute("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", (topics[topic][0], topic, msgtype))
    con.executemany(
        "INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
        [(topics[t][0], ns, bytes(store.serialize_cdr(m, mt))) for t, mt, ns, m in msgs],
    )
    con.commit()
    con.close()
    counts = {t: sum(1 for m in msgs if m[0] == t) for t in topics}
    start, end = msgs[0][2], msgs[-1][2]
    lines = [
        "rosbag2_bagfile_information:",
        "  version: 5",
        "  storage_identifier: sqlite3",
        f"  duration:\n    nanoseconds: {end - start}",
        f"  starting_time:\n    nanoseconds_since_epoch: {start}",
        f"  message_count: {len(msgs)}",
        "  topics_with_message_count:",
    ]
    for topic, (_, msgtype) in topics.items():
        lines += [
            "    - topic_metadata:",
            f"        name: {topic}",
            f"        type: {msgtype}",
            "        serialization_format: cdr",
            '        offered_qos_profiles: ""',
            f"      message_count: {counts[topic]}",
        ]
    lines += [
        '  compression_format: ""',
        '  compression_mode: ""',
        f"  relative_file_paths:\n    - {db}",
        f"  files:\n    - path: {db}\n      starting_time:\n        nanoseconds_since_epoch: {start}",
        f"      duration:\n        nanoseconds: {end - start}\n      message_count: {len(msgs)}",
    ]
    (folder / "metadata.yaml").write_text("\n".join(lines) + "\n")
