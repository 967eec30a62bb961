"""The readers' boundary with the file system and the file libraries.

* :func:`check_regular`: a log is opened like a session file: a regular file only, checked
  without blocking (a FIFO named as a log is refused at once, never waited on);
* :func:`library_errors`: around every call into a file library (scipy.io, h5py, rosbags and
  the decompressors under it: zlib, bz2, lz4, zstd; sqlite3) any exception the library raises
  on a corrupt file (its own error classes, ``OSError``, ``KeyError``, ``RuntimeError``,
  ``RecursionError``, a bare ``AssertionError`` ...) becomes one :class:`InputError` line naming
  the file; the library's warnings are kept as notes for the summary instead of reaching
  stderr. Errors auvtui raises on purpose pass through unchanged.
"""

from __future__ import annotations

import contextlib
import os
import stat
import warnings
from collections.abc import Iterator
from pathlib import Path

from ..errors import AuvError, InputError

MAX_NOTES = 5  # library warnings kept per log (the rest counted)


def file_kind(mode: int) -> str:
    """What a non-regular file is, in words."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_regular(path: Path, source: str, what: str = "log") -> int:
    """The size of ``path``, a regular file (opened without blocking and checked with fstat);
    anything else is refused with one line naming it."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except IsADirectoryError:
        raise InputError("a folder, not a file", source=source, allowed=f"a {what} file") from None
    except OSError as exc:
        raise InputError(f"cannot read the {what}: {exc.strerror or exc}", source=source) from None
    try:
        st = os.fstat(fd)
    finally:
        os.close(fd)
    if not stat.S_ISREG(st.st_mode):
        raise InputError(
            f"{file_kind(st.st_mode)}, not a regular file", source=source, allowed=f"a regular {what} file"
        )
    return int(st.st_size)


def check_bag_folder(folder: Path, source: str) -> None:
    """Every file of a ROS 2 bag folder is a regular file (rosbags opens them by name)."""
    try:
        entries = sorted(folder.iterdir())
    except OSError as exc:
        raise InputError(f"cannot read the bag folder: {exc.strerror or exc}", source=source) from None
    for entry in entries:
        try:
            mode = entry.lstat().st_mode
        except OSError as exc:
            raise InputError(f"cannot read {entry.name}: {exc.strerror or exc}", source=source) from None
        if stat.S_ISDIR(mode):
            continue
        if stat.S_ISLNK(mode):
            check_regular(entry, f"{source}/{entry.name}", "bag")
            continue
        if not stat.S_ISREG(mode):
            raise InputError(
                f"{entry.name} in the bag folder is {file_kind(mode)}, not a regular file",
                source=source,
                allowed="a ROS 2 bag folder of regular files",
            )


def first_line(err: BaseException, limit: int = 160) -> str:
    """``Type: first line of the message`` (the type alone when the message is empty)."""
    text = str(err).strip()
    if isinstance(err, KeyError) and err.args:
        text = str(err.args[0])
    line = text.splitlines()[0][:limit] if text else ""
    name = type(err).__name__
    return f"{name}: {line}" if line else name


@contextlib.contextmanager
def library_errors(source: str, problem: str, allowed: str, notes: list[str] | None = None) -> Iterator[None]:
    """Run a file library: its exceptions as ``problem (Type: message)`` naming ``source``,
    its warnings appended to ``notes`` (at most :data:`MAX_NOTES`, the rest counted)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        except AuvError:
            raise
        except MemoryError:
            raise InputError(
                f"{problem}: not enough memory to read it", source=source, allowed=allowed
            ) from None
        except Exception as err:  # noqa: BLE001 - a corrupt file makes libraries raise anything
            raise InputError(f"{problem} ({first_line(err)})", source=source, allowed=allowed) from None
        finally:
            if notes is not None:
                add_notes(notes, [f"{w.category.__name__}: {w.message}" for w in caught])


def add_notes(notes: list[str], new: list[str]) -> None:
    """Append ``new`` to ``notes``, keeping at most MAX_NOTES lines plus a count of the rest."""
    for text in new:
        line = " ".join(str(text).split())[:200]
        if line in notes:
            continue
        if len(notes) < MAX_NOTES:
            notes.append(line)
        elif len(notes) == MAX_NOTES:
            notes.append("and more warnings of the file reader")
