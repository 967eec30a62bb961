"""Where unsaved edits are kept across a dropped connection: the recovery file of a
session (next to it, or in the state folder for a new session or a bundled example)."""

from __future__ import annotations

import os
from pathlib import Path

from ...errors import InputError
from ...sessions.files import list_examples

RECOVERY_PREFIX = "."


RECOVERY_SUFFIX = ".recovery.yaml"


def state_dir() -> Path:
    """Where a session without a file keeps its recovery file."""
    base = (
        os.environ.get("AUVTUI_STATE_DIR")
        or os.environ.get("XDG_STATE_HOME")
        or str(Path.home() / ".local" / "state")
    )
    return Path(base) / "auvtui" if not os.environ.get("AUVTUI_STATE_DIR") else Path(base)


def recovery_path(session_path: Path | None, example: str | None = None) -> Path:
    """``dir/mine.yaml`` -> ``dir/.mine.yaml.recovery.yaml``; a bundled example's
    (``example``: its name) and a new session's each have their own file in
    :func:`state_dir`, so one session's edits are never offered to another."""
    if example is not None:
        return state_dir() / f"example-{example}{RECOVERY_SUFFIX}"
    if session_path is None:
        return state_dir() / "new-session.recovery.yaml"
    if not session_path.parent.is_dir():  # never create the session's folder for it
        return state_dir() / (session_path.name + RECOVERY_SUFFIX)
    return session_path.with_name(RECOVERY_PREFIX + session_path.name + RECOVERY_SUFFIX)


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
    try:
        path.unlink()
    except FileNotFoundError:
        pass
    except OSError:
        pass
