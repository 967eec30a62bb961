"""Where a TUI process keeps what a dropped connection would lose, and how it finds what
an earlier process left.

Each process has its own files, named with its PID, so two TUIs never share one:

- unsaved edits of a session: ``.mine.yaml.recovery-<pid>.yaml`` next to ``mine.yaml``
  (a bundled example's or a new session's: ``example-NAME.recovery-<pid>.yaml`` /
  ``new-session.recovery-<pid>.yaml`` in :func:`state_dir`);
- the runs of a session that has no file of the user's (a bundled example, a new
  session): ``example-NAME-<pid>.runs.yaml`` and its run folders ``example-NAME-<pid>.runs/``
  in :func:`state_dir` (a session of the user's keeps its runs next to it).

A file whose PID is no live process (or an older file without a PID) was left by a process
that did not quit cleanly: it is offered on the next start (:func:`left_behind`). A file of
this process counts as left behind once the workspace that owned it is closed (tests run
several apps in one process). A file that cannot be read is set aside (:func:`set_aside`):
renamed, never read again, never deleted."""

from __future__ import annotations

import contextlib
import os
import re
import weakref
from collections.abc import Iterable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ...errors import InputError
from ...sessions.files import list_examples

RECOVERY_PREFIX = "."
RECOVERY_SUFFIX = ".recovery.yaml"  # the name an older auvtui used (no PID): offered, then removed
STATE_RUNS_SUFFIX = ".runs.yaml"
_PID_RECOVERY = re.compile(r"\.recovery(?:-(\d+))?\.yaml$")
_PID_RUNS = re.compile(r"-(\d+)\.runs\.yaml$")
SET_ASIDE_TAG = ".unreadable-"


def state_dir() -> Path:
    """Where a session without a file keeps its recovery file and its runs."""
    base = (
        os.environ.get("AUVTUI_STATE_DIR")
        or os.environ.get("XDG_STATE_HOME")
        or str(Path.home() / ".local" / "state")
    )
    return Path(base) / "auvtui" if not os.environ.get("AUVTUI_STATE_DIR") else Path(base)


def session_key(session_path: Path | None, example: str | None = None) -> str:
    """The name part of the state-folder files of a session without a file of the user's."""
    if example is not None:
        return f"example-{example}"
    if session_path is None:
        return "new-session"
    return session_path.name  # a session file in a folder that is gone


def recovery_base(session_path: Path | None, example: str | None = None) -> Path:
    """The recovery file name without its PID: ``dir/.mine.yaml.recovery.yaml``, or the
    state folder's ``example-NAME.recovery.yaml`` / ``new-session.recovery.yaml`` (one
    session's edits are never offered to another)."""
    if example is None and session_path is not None and session_path.parent.is_dir():
        return session_path.with_name(RECOVERY_PREFIX + session_path.name + RECOVERY_SUFFIX)
    return state_dir() / (session_key(session_path, example) + RECOVERY_SUFFIX)


def recovery_path(session_path: Path | None, example: str | None = None, pid: int | None = None) -> Path:
    """This process's recovery file of a session (``...recovery-<pid>.yaml``)."""
    base = recovery_base(session_path, example)
    return base.with_name(base.name.removesuffix(".yaml") + f"-{os.getpid() if pid is None else pid}.yaml")


def state_runs_path(session_path: Path | None, example: str | None = None, pid: int | None = None) -> Path:
    """This process's run history of a session without a file of the user's."""
    key = session_key(session_path, example)
    return state_dir() / f"{key}-{os.getpid() if pid is None else pid}{STATE_RUNS_SUFFIX}"


def pid_of(path: Path) -> int | None:
    """The PID in a recovery or state-run file's name (None: an older file without one)."""
    m = _PID_RECOVERY.search(path.name) or _PID_RUNS.search(path.name)
    return int(m.group(1)) if m and m.group(1) else None


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    except OSError:
        return False
    return True


_OPEN: weakref.WeakSet[Any] = weakref.WeakSet()


def register(owner: Any) -> None:
    """``owner`` (a workspace: ``claims()``, its files; ``is_open()``) is open in this
    process: its files are not left behind while it is open."""
    _OPEN.add(owner)


def claimed_here(path: Path) -> bool:
    key = os.path.abspath(path)
    return any(o.is_open() and key in {os.path.abspath(p) for p in o.claims()} for o in list(_OPEN))


def is_left_behind(path: Path) -> bool:
    """Whether ``path`` belongs to no live process (its owner died or quit uncleanly)."""
    pid = pid_of(path)
    if pid is None:
        return True
    if pid == os.getpid():
        return not claimed_here(path)
    return not pid_alive(pid)


def left_behind(pattern_base: Path, kind: str = "recovery") -> list[Path]:
    """The files of one session that earlier processes left, newest first. ``pattern_base``:
    the file name without PID (:func:`recovery_base`) for ``kind`` recovery, or a
    :func:`state_runs_path` for ``kind`` runs."""
    folder = pattern_base.parent
    if kind == "recovery":
        stem = pattern_base.name.removesuffix(".yaml")

        def match(name: str) -> bool:
            return name == pattern_base.name or (
                name.startswith(stem + "-") and name.endswith(".yaml") and pid_of(Path(name)) is not None
            )

    else:
        key = _PID_RUNS.sub("", pattern_base.name)

        def match(name: str) -> bool:
            return name.startswith(key + "-") and _PID_RUNS.fullmatch(name[len(key) :]) is not None

    try:
        names = [e.name for e in os.scandir(folder) if match(e.name)]
    except OSError:
        return []
    found = [folder / n for n in names if is_left_behind(folder / n)]
    return sorted(found, key=_mtime, reverse=True)


def _mtime(path: Path) -> float:
    try:
        return path.lstat().st_mtime
    except OSError:
        return 0.0


def set_aside(path: Path) -> Path | None:
    """Rename an unreadable file out of the way (``<name>.unreadable-<UTC time>``), so it is
    neither read again nor lost; the new path, or None when it could not be renamed (then
    it is left where it is, and offered no more this process)."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
    target = path.with_name(f"{path.name}{SET_ASIDE_TAG}{stamp}")
    k = 1
    while target.exists():
        k += 1
        target = path.with_name(f"{path.name}{SET_ASIDE_TAG}{stamp}-{k}")
    try:
        os.rename(path, target)
    except OSError:
        return None
    return target


def example_name(path: Path | None) -> str | None:
    """The name of the bundled example ``path`` is, or None."""
    if path is None:
        return None
    try:
        from ...sessions.files import example_path

        resolved = path.resolve()
        return next((n for n in list_examples() if Path(example_path(n)).resolve() == resolved), None)
    except (InputError, OSError):
        return None


def is_example_path(path: Path | None) -> bool:
    return example_name(path) is not None


def same_path(a: str | None, b: Path | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    try:
        return Path(a).resolve() == b.resolve()
    except (OSError, ValueError):
        return False


def remove_quietly(path: Path) -> None:
    with contextlib.suppress(OSError):
        path.unlink()


def remove_all_quietly(paths: Iterable[Path]) -> None:
    for path in paths:
        remove_quietly(path)
