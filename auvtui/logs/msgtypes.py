"""Custom ROS message types: ``.msg`` definition files registered before a bag is read.

ROS 2 Humble's recorder stores no message definitions, so a bag with a vehicle's own message
types (``auv_msgs/msg/FinAngles``) cannot be decoded from the bag alone. The ``msg_types`` key
of a log entry (or of the session's ``logs:`` defaults) lists ``.msg`` files or folders of them
(searched recursively); each file's type name comes from its path, ``<package>/msg/<Name>.msg``
giving ``<package>/msg/<Name>``. The definitions are parsed by rosbags
(``rosbags.typesys.get_types_from_msg``) and registered in the reader's type store (after the
bag's own definitions: a type the bag defines is taken from the bag).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import InputError
from .guard import check_regular, library_errors

MAX_MSG_BYTES = 1 << 20  # a .msg file is a few hundred bytes
MAX_MSG_FILES = 10000


def msg_type_name(path: Path) -> str:
    """``.../auv_msgs/msg/FinAngles.msg`` -> ``auv_msgs/msg/FinAngles`` (a file outside a
    ``msg`` folder: ``<folder>/msg/<Name>``)."""
    parent = path.parent
    if parent.name == "msg" and parent.parent.name:
        return f"{parent.parent.name}/msg/{path.stem}"
    return f"{parent.name or 'custom'}/msg/{path.stem}"


def msg_files(paths: Sequence[str | Path], source: str, field: str = "msg_types") -> list[Path]:
    """The ``.msg`` files named by ``paths`` (files, or folders searched recursively)."""
    out: list[Path] = []
    for item in paths:
        p = Path(item)
        if p.is_dir():
            found = sorted(q for q in p.rglob("*.msg") if not q.is_dir())
            if not found:
                raise InputError(
                    f"no .msg file in the folder {str(p)!r}",
                    source=source,
                    field=field,
                    allowed="folders holding <package>/msg/<Name>.msg files, or .msg files",
                )
            out.extend(found)
        elif p.exists() or p.is_symlink():
            if p.suffix != ".msg":
                raise InputError(
                    f"{str(p)!r} is not a .msg file",
                    source=source,
                    field=field,
                    allowed="ROS message definition files <Name>.msg, or folders of them",
                )
            out.append(p)
        else:
            raise InputError(
                f"no such .msg file or folder {str(p)!r}",
                source=source,
                field=field,
                allowed="paths relative to the session file's folder, or absolute",
            )
        if len(out) > MAX_MSG_FILES:
            raise InputError(
                f"more than {MAX_MSG_FILES} .msg files",
                source=source,
                field=field,
                allowed="the types the bag uses",
            )
    return out


def load_msg_types(paths: Sequence[str | Path], source: str, field: str = "msg_types") -> dict[str, Any]:
    """{type name: parsed definition} of every ``.msg`` file named by ``paths``, for
    ``Typestore.register``. Errors name the .msg file."""
    from rosbags.typesys import get_types_from_msg

    types: dict[str, Any] = {}
    for f in msg_files(paths, source, field):
        where = str(f)
        size = check_regular(f, where, "message definition")
        if size > MAX_MSG_BYTES:
            raise InputError(
                f"{size} bytes, too large for a message definition",
                source=where,
                allowed=f"at most {MAX_MSG_BYTES} bytes",
            )
        try:
            text = f.read_bytes().decode("utf-8")
        except UnicodeDecodeError:
            raise InputError("not UTF-8 text", source=where, allowed="a ROS .msg file") from None
        except OSError as exc:
            raise InputError(f"cannot read it: {exc.strerror or exc}", source=where) from None
        name = msg_type_name(f)
        with library_errors(where, f"not a readable message definition of {name}", "a ROS .msg file"):
            types.update(get_types_from_msg(text, name))
    return types


def register_types(store: Any, types: dict[str, Any], source: str) -> None:
    """Register ``types`` in a rosbags type store, skipping the ones it has already."""
    new = {k: v for k, v in types.items() if k not in store.fielddefs}
    if not new:
        return
    with library_errors(source, "the message definitions cannot be registered", "consistent .msg files"):
        store.register(new)
