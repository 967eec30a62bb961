"""Safe file writing: nothing the user saved is lost when a write fails."""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from pathlib import Path


def _named(exc: OSError, path: Path) -> OSError:
    """``exc`` naming ``path`` (a failed write or fsync names no file by itself)."""
    if getattr(exc, "filename", None):
        return exc
    return OSError(exc.errno or errno.EIO, exc.strerror or str(exc), str(path))


def fsync_folder(folder: Path) -> None:
    """Flush a folder's entries (a rename, a new file) to the disk; a folder that
    cannot be opened or synced is left as it is."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def umask() -> int:
    """The process umask, read without changing it where the system allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def atomic_write_text(path: Path, text: str, mode: int | None = None) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder,
    flushed and fsynced, then renamed over the target. If anything fails the
    old file is untouched, the temporary file is removed and the OSError names
    ``path``. The file keeps the permissions of the file it replaces; a new file
    gets ``mode`` (default: 0o666 less the umask, as ``open`` would give it)."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:100]}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise _named(exc, path) from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        if path.exists():
            os.chmod(tmp, path.stat().st_mode & 0o7777)
        else:
            os.chmod(tmp, (0o666 & ~umask()) if mode is None else mode)
        os.replace(tmp, path)
        fsync_folder(directory)  # the rename itself reaches the disk
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _named(exc, path) from None
        raise


SLUG_MAX = 60  # characters of a maneuver label kept in a CSV file name


def slug(text: str) -> str:
    """A file-name part from a label: ASCII letters and digits, at most SLUG_MAX
    characters (a longer label is cut and keeps a short hash of the whole)."""
    keep = "".join(ch if ch.isascii() and ch.isalnum() else "-" for ch in text.lower())
    while "--" in keep:
        keep = keep.replace("--", "-")
    keep = keep.strip("-") or "run"
    if len(keep) > SLUG_MAX:
        import hashlib

        digest = hashlib.sha1(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]
        keep = keep[: SLUG_MAX - 9].rstrip("-") + "-" + digest
    return keep
