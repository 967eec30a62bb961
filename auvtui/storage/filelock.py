"""An advisory lock on a file shared by processes (two TUIs on one session).

:func:`locked_append` opens a file for appending under an exclusive ``fcntl.flock``, so
what two processes append never interleaves and each reads the other's lines before it
writes its own. Where ``fcntl`` does not exist (Windows) the file is opened without a
lock: one process per session is then the rule."""

from __future__ import annotations

import contextlib
import errno
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO

LOCK_WAIT_S = 5.0  # another process holds the lock for one append: milliseconds


@contextlib.contextmanager
def locked_append(path: Path, wait_s: float = LOCK_WAIT_S) -> Iterator[IO[str]]:
    """``path`` opened for reading and appending (created if new) under an exclusive
    lock, held until the block ends; writes are flushed and synced to the disk before the
    lock is released. OSError (EWOULDBLOCK) when the lock is not free within ``wait_s``."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on Linux / macOS
        fcntl = None  # type: ignore[assignment]
    with open(path, "a+", encoding="utf-8", newline="\n") as handle:
        if fcntl is not None:
            deadline = time.monotonic() + wait_s
            while True:
                try:
                    fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if time.monotonic() > deadline:
                        raise OSError(
                            errno.EWOULDBLOCK, "locked by another process for too long", str(path)
                        ) from None
                    time.sleep(0.02)
        try:
            handle.seek(0)
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        finally:
            if fcntl is not None:
                fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
