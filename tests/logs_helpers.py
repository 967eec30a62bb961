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
) -> Path:
    """A small bag as a vehicle logs one: IMU (sensor_msgs/Imu, 50 Hz, header stamps), DVL
    (geometry_msgs/TwistStamped, 10 Hz), fins (std_msgs/Float64MultiArray, 20 Hz, no header) and
    depth (std_msgs/Float64, 5 Hz). Signals (t in s from the first stamp):
    u = 1.5 + 0.01 t, v = 0.02 - 0.001 t, w = 0.005 t; phi = 0.05 sin t, theta = 0.03 cos t,
    psi = 0.5 t + 0.2 (1 - cos 0.5 t) (wraps); p = phi', q = theta', r = psi';
    dr = 0.001 t, ds = -0.002 t, db = 0.0005 t; z = 10 + 0.1 t."""
    from rosbags.typesys import Stores, get_typestore

    if ros == 1:
        from rosbags.rosbag1 import Writer

        store = get_typestore(Stores.ROS1_NOETIC)
        writer = Writer(path)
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
