"""ROS 1 (``.bag``) and ROS 2 (bag folder, ``.db3``/``.mcap``) logs through ``rosbags``.

Each channel is mapped with ``columns: {r: "/imu/data:angular_velocity.z"}``: a topic, a colon
and a field path (dots into nested messages, ``[i]`` into arrays: ``/fins:data[0]``). A field
holding a quaternion (x, y, z, w), e.g. ``/imu/data:orientation``, gives phi, theta or psi by
the ZYX (yaw-pitch-roll) convention. Time stamps are the messages' ``header.stamp`` when the
type has a header (and it is set), else the time the bag recorded the message; they are counted
in seconds from the earliest stamp read.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .guard import check_bag_folder, check_regular, first_line, library_errors
from .msgtypes import register_types
from .raw import RawLog, Series

ROS_EXTRA = "auvtui[ros]"
_INDEX = re.compile(r"^([A-Za-z_]\w*)((?:\[\d+\])*)$")
_EULER = ("phi", "theta", "psi")


def bag_paths(path: Path) -> tuple[list[Path], str]:
    """The path(s) rosbags opens and the flavour: a .bag file, or a ROS 2 bag folder."""
    if path.is_dir():
        return [path], "rosbag2"
    if path.suffix.lower() in (".db3", ".mcap") and (path.parent / "metadata.yaml").exists():
        return [path.parent], "rosbag2"
    return [path], "rosbag1"


def parse_field_spec(spec: str, channel: str, source: str) -> tuple[str, list[str | int]]:
    """``/topic:a.b[2].c`` -> ("/topic", ["a", "b", 2, "c"])."""
    allowed = "topic:field.path, e.g. /imu/data:angular_velocity.z"
    topic, sep, fields = spec.rpartition(":")
    if not sep or not topic or not fields:
        raise InputError(
            f"'{spec}' is not topic:field", source=source, field=f"columns.{channel}", allowed=allowed
        )
    path: list[str | int] = []
    for part in fields.split("."):
        m = _INDEX.match(part)
        if not m:
            raise InputError(
                f"bad field path '{fields}'", source=source, field=f"columns.{channel}", allowed=allowed
            )
        path.append(m.group(1))
        path.extend(int(k) for k in re.findall(r"\[(\d+)\]", m.group(2)))
    return topic, path


def _is_quaternion(value: Any) -> bool:
    return all(hasattr(value, a) for a in ("x", "y", "z", "w"))


def quaternion_to_euler(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, w: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZYX Euler angles (phi roll, theta pitch, psi yaw) of unit quaternions (x, y, z, w)."""
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    phi = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    psi = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


def _field_names(value: Any) -> list[str]:
    names = getattr(value, "__dataclass_fields__", None)
    if names:
        return [n for n in names if n != "__msgtype__"]
    return [n for n in dir(value) if not n.startswith("_")]


def _resolve(msg: Any, path: list[str | int], spec: str, channel: str, msgtype: str, source: str) -> Any:
    value = msg
    for k, part in enumerate(path):
        if isinstance(part, int):
            try:
                value = value[part]
            except (IndexError, TypeError, KeyError):
                n = len(value) if hasattr(value, "__len__") else 0
                raise InputError(
                    f"index [{part}] out of range in '{spec}' ({n} elements)",
                    source=source,
                    field=f"columns.{channel}",
                    allowed=f"an index below {n}",
                ) from None
        else:
            if not hasattr(value, part):
                shown = ", ".join(_field_names(value))[:200]
                where = ".".join(str(p) for p in path[:k]) or msgtype
                raise InputError(
                    f"'{spec}': {where} has no field '{part}'",
                    source=source,
                    field=f"columns.{channel}",
                    allowed=f"one of: {shown}",
                )
            value = getattr(value, part)
    return value


def _stamp_ns(msg: Any) -> int | None:
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is None:
        return None
    sec = getattr(stamp, "sec", getattr(stamp, "secs", 0))
    nsec = getattr(stamp, "nanosec", getattr(stamp, "nsecs", 0))
    ns = int(sec) * 1_000_000_000 + int(nsec)
    return ns or None


def _open_reader(path: Path, source: str, msg_types: dict[str, Any] | None) -> tuple[Any, str]:
    """An open rosbags AnyReader of the bag at ``path`` (the standard ROS 2 Humble types as the
    default for bags without definitions, ``msg_types`` registered after the bag's own)."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise InputError(
            f"ROS bags need the rosbags package: pip install '{ROS_EXTRA}'",
            source=source,
            allowed="a CSV or .mat log, or install the extra",
        ) from None
    paths, flavour = bag_paths(path)
    if flavour == "rosbag2":
        check_bag_folder(paths[0], source)
    elif check_regular(path, source) == 0:
        raise InputError("the log is empty", source=source, allowed="a ROS 1 .bag file")
    with library_errors(source, "not a readable ROS bag", _ALLOWED_BAG):
        reader = AnyReader(paths, default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    if msg_types:
        try:
            register_types(reader.typestore, msg_types, source)
        except InputError:
            reader.close()
            raise
    return reader, flavour


_ALLOWED_BAG = "a ROS 1 .bag file or a ROS 2 bag folder (metadata.yaml)"


def _missing_type_error(topic: str, msgtype: str, missing: str, source: str, have_msg: bool) -> InputError:
    given = "the msg_types given define no such type" if have_msg else "no msg_types given"
    needs = (
        f"the type '{missing}'" if missing == msgtype else f"the type '{msgtype}', which needs '{missing}'"
    )
    return InputError(
        f"topic '{topic}' has {needs}, whose definition the bag does not hold ({given})",
        source=source,
        field="msg_types",
        allowed=f"msg_types: [its .msg file {missing}.msg, or a folder holding it]",
    )


def _undefined(store: Any, msgtype: str, seen: set[str] | None = None) -> str | None:
    """The first type ``msgtype`` needs (itself or a field's) that ``store`` does not define."""
    seen = set() if seen is None else seen
    if msgtype in seen:
        return None
    seen.add(msgtype)
    fields = store.fielddefs.get(msgtype)
    if fields is None:
        return msgtype
    for _name, desc in fields[1]:
        for name in _type_names(desc):
            missing = _undefined(store, name, seen)
            if missing:
                return missing
    return None


def _type_names(desc: Any) -> list[str]:
    """Message type names inside a rosbags field description (nodetype, details)."""
    out: list[str] = []
    if isinstance(desc, tuple) and len(desc) == 2:
        kind, detail = desc
        if getattr(kind, "name", "") == "NAME" and isinstance(detail, str):
            out.append(detail)
        elif isinstance(detail, tuple):
            out.extend(_type_names(detail[0] if detail else None))
    return out


def read_bag_log(
    path: Path, source: str, columns: Mapping[str, str], msg_types: dict[str, Any] | None = None
) -> RawLog:
    """Read the mapped fields of each topic (each topic its own time stamps)."""
    specs = {ch: parse_field_spec(spec, ch, source) for ch, spec in columns.items() if ch != "t"}
    if "t" in columns:
        raise InputError(
            "a bag's time comes from the message stamps",
            source=source,
            field="columns.t",
            allowed="leave t out of columns for bags",
        )
    reader, flavour = _open_reader(path, source, msg_types)
    notes: list[str] = []
    try:
        topics = sorted(reader.topics)
        series: dict[str, Series] = {}
        samples = 0
        by_topic: dict[str, list[str]] = {}
        for ch, (topic, _) in specs.items():
            if topic not in reader.topics:
                raise InputError(
                    f"no topic '{topic}' in the bag",
                    source=source,
                    field=f"columns.{ch}",
                    allowed="one of: " + ", ".join(topics)[:300],
                )
            by_topic.setdefault(topic, []).append(ch)
        for topic in by_topic:
            for conn in (c for c in reader.connections if c.topic == topic):
                missing = _undefined(reader.typestore, conn.msgtype)
                if missing:
                    raise _missing_type_error(topic, conn.msgtype, missing, source, bool(msg_types))
        t0_candidates = []
        raw_topics: dict[str, tuple[np.ndarray, dict[str, list[float]], str]] = {}
        for topic, chans in by_topic.items():
            conns = [c for c in reader.connections if c.topic == topic]
            msgtype = conns[0].msgtype
            stamps: list[int] = []
            values: dict[str, list[float]] = {ch: [] for ch in chans}
            quats: dict[str, list[tuple[float, float, float, float]]] = {}
            with library_errors(source, f"the messages of '{topic}' cannot be read", _ALLOWED_BAG, notes):
                use_header = _read_topic(
                    reader, conns, topic, msgtype, chans, specs, columns, source, stamps, values, quats
                )
            if not stamps:
                raise InputError(
                    f"topic '{topic}' has no messages",
                    source=source,
                    field=f"columns.{chans[0]}",
                    allowed="a topic with messages",
                )
            samples = max(samples, len(stamps))
            for ch, q in quats.items():
                arr = np.asarray(q)
                with np.errstate(invalid="ignore", divide="ignore"):
                    values[ch] = list(quaternion_to_euler(*arr.T)[_EULER.index(ch)])
            raw_topics[topic] = (
                np.asarray(stamps, dtype=np.int64),
                values,
                "header.stamp" if use_header else "bag time",
            )
            t0_candidates.append(int(min(stamps)))
    finally:
        with library_errors(source, "the bag cannot be closed", _ALLOWED_BAG):
            reader.close()
    t0 = min(t0_candidates) if t0_candidates else 0
    for topic, (stamp_array, values, _kind) in raw_topics.items():
        t = (stamp_array - t0).astype(np.float64) * 1e-9

        def locate(i: int, topic: str = topic) -> str:
            return f"message {int(i) + 1} of {topic}"

        for ch, vals in values.items():
            series[ch] = Series(ch, t, np.asarray(vals, dtype=np.float64), columns[ch], locate)
    kinds = sorted({v[2] for v in raw_topics.values()})
    return RawLog(
        source=source,
        format=flavour,
        series=series,
        time_where="/".join(kinds) or "stamps",
        samples=samples,
        time_in_seconds=True,
        columns=dict(columns),
        available=tuple(topics),
        notes=notes,
    )


def _read_topic(
    reader: Any,
    conns: list[Any],
    topic: str,
    msgtype: str,
    chans: list[str],
    specs: Mapping[str, tuple[str, list[str | int]]],
    columns: Mapping[str, str],
    source: str,
    stamps: list[int],
    values: dict[str, list[float]],
    quats: dict[str, list[tuple[float, float, float, float]]],
) -> bool:
    """Decode the messages of one topic into ``stamps``, ``values`` and ``quats``; True when
    the stamps are the messages' header stamps (else the bag's record times)."""
    use_header: bool | None = None
    for conn, logtime, rawdata in reader.messages(connections=conns):
        try:
            msg = reader.deserialize(rawdata, conn.msgtype)
        except Exception as err:  # noqa: BLE001 - rosbags raises many error types, per message
            raise InputError(
                f"message {len(stamps) + 1} of '{topic}' ({conn.msgtype}) cannot be decoded "
                f"({first_line(err)})",
                source=source,
                allowed="a bag whose messages match their types (msg_types: the .msg files "
                "the recorder used)",
            ) from None
        stamp = _stamp_ns(msg)
        if use_header is None:
            use_header = stamp is not None
        stamps.append(stamp if use_header and stamp is not None else int(logtime))
        for ch in chans:
            value = _resolve(msg, specs[ch][1], columns[ch], ch, msgtype, source)
            if _is_quaternion(value):
                if ch not in _EULER:
                    raise InputError(
                        f"'{columns[ch]}' is a quaternion",
                        source=source,
                        field=f"columns.{ch}",
                        allowed="a quaternion field only for phi, theta or psi",
                    )
                quats.setdefault(ch, []).append(
                    (float(value.x), float(value.y), float(value.z), float(value.w))
                )
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise InputError(
                    f"'{columns[ch]}' is a {type(value).__name__}, not a number",
                    source=source,
                    field=f"columns.{ch}",
                    allowed="a numeric field, or a quaternion for phi/theta/psi",
                )
            values[ch].append(float(value))
    return bool(use_header)


def scan_bag(
    path: Path, source: str, columns: Mapping[str, str], msg_types: dict[str, Any] | None = None
) -> dict[str, tuple[int, float]]:
    """channel -> (messages of its topic, their duration in s), from the bag's index alone
    (no message is decoded)."""
    reader, _ = _open_reader(path, source, msg_types)
    try:
        out: dict[str, tuple[int, float]] = {}
        for ch, spec in columns.items():
            if ch == "t":
                continue
            topic, _ = parse_field_spec(spec, ch, source)
            conns = [c for c in reader.connections if c.topic == topic]
            if not conns:
                raise InputError(
                    f"no topic '{topic}' in the bag",
                    source=source,
                    field=f"columns.{ch}",
                    allowed="one of: " + ", ".join(sorted(reader.topics))[:300],
                )
            count = sum(int(c.msgcount) for c in conns)
            out[ch] = (count, max(0.0, (reader.end_time - reader.start_time) * 1e-9))
        return out
    finally:
        with library_errors(source, "the bag cannot be closed", _ALLOWED_BAG):
            reader.close()
